import type { Vec3 } from '@cam/protocol';
import type { App } from '../app';
import type { FormConvoyRequest } from './convoyForm';
import { disbandConvoy, formConvoy, rerouteConvoy } from './convoyActions';

// The convoy members of window.__cam (see README.md).

export interface ConvoyHook {
  /** Forms a convoy (default members: the selection) and starts it; resolves to its id. */
  formConvoy(req: FormConvoyRequest): Promise<string>;
  disbandConvoy(id: string): Promise<void>;
  rerouteConvoy(id: string, waypoints: Vec3[]): Promise<void>;
}

export function convoyHook(app: App, selected: () => string[]): ConvoyHook {
  return {
    formConvoy: (req) => formConvoy(app, { ...req, members: req.members ?? selected() }),
    disbandConvoy: (id) => disbandConvoy(app, id),
    rerouteConvoy: (id, waypoints) => rerouteConvoy(app, id, waypoints),
  };
}
