import type { ClientMethodArg, ClientMethodName } from '@cam/protocol';
import type { ClientProxy, SendOptions } from '../signalr/types';

// The one way the CAM hub calls a client method: the name must be one of CLIENT_METHODS and the
// payload its argument type, so a misspelt name or a wrong payload does not compile.

export function sendClientMethod<M extends ClientMethodName>(
  target: ClientProxy,
  method: M,
  payload: ClientMethodArg<M>,
  options?: SendOptions,
): void {
  target.send(method, [payload], options);
}
