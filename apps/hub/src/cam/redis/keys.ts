// The key layout of the Redis store under one prefix (default `cam:`), so several worlds can share a
// server. docs/world-in-redis.md shows it as a table.

export interface Keys {
  readonly prefix: string;
  agent(id: string): string;
  /** Set of every agent id. */
  readonly agents: string;
  /** Set of the agent ids one connection holds. */
  conn(connectionId: string): string;
  readonly zones: string;
  readonly zoneIssuedBy: string;
  readonly zoneIssuerKind: string;
  readonly operations: string;
  readonly operationIssuedBy: string;
  readonly operationIssuerKind: string;
  readonly convoys: string;
  /** Hash ownerId -> {token, sub} JSON. */
  readonly owners: string;
  /** Hash connectionId -> session JSON (with the process holding the connection). */
  readonly sessions: string;
  /** Hash agentId -> hub time since which the hub holds it (no worker had room). */
  readonly held: string;
  /** Key with a TTL, renewed while the hub process runs. */
  process(processId: string): string;
  /** A service lease (SAR operation, convoy). */
  lease(kind: string, id: string): string;
  /** Counter of owner changes (the scripts number each one). */
  readonly ownerSeq: string;
  /** Pub/sub channels. */
  readonly eventsChannel: string;
  readonly statesChannel: string;
  toProcessChannel(processId: string): string;
  /** Each owner change, numbered, published by the script that makes it (and the probes). */
  readonly ownersChannel: string;
}

export function keysFor(prefix = 'cam:'): Keys {
  return {
    prefix,
    agent: (id) => `${prefix}agent:${id}`,
    agents: `${prefix}agents`,
    conn: (connectionId) => `${prefix}conn:${connectionId}`,
    zones: `${prefix}zones`,
    zoneIssuedBy: `${prefix}zones:issued-by`,
    zoneIssuerKind: `${prefix}zones:issuer-kind`,
    operations: `${prefix}operations`,
    operationIssuedBy: `${prefix}operations:issued-by`,
    operationIssuerKind: `${prefix}operations:issuer-kind`,
    convoys: `${prefix}convoys`,
    owners: `${prefix}owners`,
    sessions: `${prefix}sessions`,
    held: `${prefix}held`,
    process: (processId) => `${prefix}process:${processId}`,
    lease: (kind, id) => `${prefix}lease:${kind}:${id}`,
    ownerSeq: `${prefix}owner-seq`,
    eventsChannel: `${prefix}events`,
    statesChannel: `${prefix}states`,
    toProcessChannel: (processId) => `${prefix}to:${processId}`,
    ownersChannel: `${prefix}owners`,
  };
}
