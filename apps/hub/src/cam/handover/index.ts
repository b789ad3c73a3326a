import type { AdoptAgents } from '@cam/protocol';
import type { CamHub } from '../index';
import { WorkerHandover, type HandoverOptions } from './policy';

// Plugs the worker hand-over into a mounted CAM hub: AdoptAgents goes to the chosen worker's connection.

export * from './placement';
export * from './policy';

export function installHandover(cam: CamHub, options: HandoverOptions = {}): WorkerHandover {
  const handover = new WorkerHandover(
    cam.store,
    (connectionId: string, adoption: AdoptAgents) => {
      cam.fanout.sendTo(connectionId, 'AdoptAgents', adoption);
    },
    options,
  );
  cam.ownership.setPolicy(handover);
  cam.metrics.countHeldFrom(handover);
  return handover;
}
