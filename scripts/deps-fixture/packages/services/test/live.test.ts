import { startHub } from '../../../apps/hub/src/server';

export const hub = startHub();
