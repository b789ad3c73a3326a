# Two temporary airspace closures on a convoy's route east along the waterfront. The first (a crane, over
# Oracle Park) is lifted at t = 40 s, before the convoy gets there, so the convoy goes back to its nominal
# route; the second (a polygon 1.5 km further east) stays, and the convoy flies around it.
name: Convoy around temporary closures
seed: 11
duration: 200
world:
  name: San Francisco waterfront
  origin: { lat: 37.7786, lon: -122.3893, alt: 0 }
agents:
  - { id: cx-1, type: vtol, position: [-3000, 0, 300], velocity: [40, 0, 0], mode: hold }
  - { id: cx-2, type: vtol, position: [-3080, -40, 300], velocity: [40, 0, 0], mode: hold }
  - { id: cx-3, type: vtol, position: [-3080, 40, 300], velocity: [40, 0, 0], mode: hold }
  - { id: cx-4, type: vtol, position: [-3160, 0, 300], velocity: [40, 0, 0], mode: hold }
convoys:
  - id: waterfront
    leader: cx-1
    members: [cx-1, cx-2, cx-3, cx-4]
    route: [[-3000, 0, 300], [3500, 0, 300]]
    speed: 40
    params: { coupling: mean }   # the default, named: eq. (1) divided by n_i (packages/sim/README.md)
services:
  convoy: { buffer: 180 }
events:
  - at: 5
    zone:
      id: crane
      area: { kind: circle, center: { lat: 37.7786, lon: -122.3893 }, radius: 150 }
      floor: 0
      ceiling: 500
      active: true
      reason: crane lift
  - at: 5
    zone:
      id: closure-east
      area:
        kind: polygon
        points:
          - { lat: 37.77725, lon: -122.37395 }
          - { lat: 37.77725, lon: -122.37055 }
          - { lat: 37.77995, lon: -122.37055 }
          - { lat: 37.77995, lon: -122.37395 }
      floor: 0
      ceiling: 600
      active: true
      reason: event
  - at: 40
    liftZone: crane
report: { sampleHz: 10, separation: 10 }
