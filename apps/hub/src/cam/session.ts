import type { HubCallerContext } from '../signalr/types';
import type { OwnerKind } from '@cam/protocol';
import { CamError } from './errors';

// Who is on a connection: set by Hello, read by every other method.

export interface Session {
  readonly connectionId: string;
  readonly ownerId: string;
  readonly ownerKind: OwnerKind;
  readonly name?: string;
  /** Workers: how many agents they will adopt. */
  readonly capacity?: number;
  /** Hub protocol of the connection ('json' or 'messagepack'). */
  readonly protocol: string;
  /** Hub time of the Hello. */
  readonly since: number;
  /** The hub process holding the connection (set by a shared store; absent in one process). */
  readonly process?: string;
}

const SESSION_KEY = 'cam.session';

export function setSession(context: HubCallerContext, session: Session): void {
  context.items.set(SESSION_KEY, session);
}

export function peekSession(context: HubCallerContext): Session | undefined {
  return context.items.get(SESSION_KEY) as Session | undefined;
}

/** The caller's session, or a refusal naming the method that came before Hello. */
export function requireSession(context: HubCallerContext, method: string): Session {
  const session = peekSession(context);
  if (!session) {
    throw new CamError('no-hello', `${method}: call Hello({ protocolVersion, ownerId, ownerKind }) first`);
  }
  return session;
}
