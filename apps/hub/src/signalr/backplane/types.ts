// The seam between a hub endpoint and a backplane that carries its traffic to other processes.
// The endpoint delivers to its own connections first and then hands the backplane one publish per
// send; the backplane hands what other processes published back to the endpoint's `deliver`.
import type { Clock } from '../clock';
import type { Outbound } from '../outbound';

/** Who a send is for, in a form that crosses processes (ids and names only). */
export type Target =
  | { readonly kind: 'all'; readonly except?: ReadonlySet<string> }
  | { readonly kind: 'groups'; readonly names: readonly string[]; readonly except?: ReadonlySet<string> }
  | { readonly kind: 'connections'; readonly ids: readonly string[] }
  | { readonly kind: 'users'; readonly ids: readonly string[] };

/** What an endpoint offers its backplane. */
export interface BackplaneHost {
  /** The hub's path: it names the hub's channels, so hubs mapped at the same path on several processes meet. */
  readonly path: string;
  readonly clock: Clock;
  /** Delivers a message another process published to the matching connections of this process. */
  deliver(target: Target, out: Outbound): void;
  /** Adds or removes a connection of this process; false when the connection is not here. */
  groupLocal(connectionId: string, group: string, add: boolean): Promise<boolean>;
  /** A client result from a connection of this process (rejects when it is not here). */
  invokeLocal(connectionId: string, method: string, args: unknown[], timeoutMs: number): Promise<unknown>;
  log(level: 'debug' | 'warn' | 'error', message: string): void;
}

/** One hub's side of a backplane. Every method returns at once; none throws. */
export interface HubBackplane {
  /**
   * Sends to the other processes: called once per send after the local delivery. For `connections`
   * the ids are those not found on this process.
   */
  publish(target: Target, method: string, args: readonly unknown[], coalesceKey: string | undefined): void;
  /** A group change for a connection that is not on this process. */
  groupRemote(connectionId: string, group: string, add: boolean): Promise<void>;
  /** A client result from a connection that is not on this process. */
  invokeRemote(connectionId: string, method: string, args: readonly unknown[], timeoutMs: number): Promise<unknown>;
  /**
   * A connection of this process sent a valid handshake; resolves once other processes can reach it
   * (the handshake answer waits for it). Never rejects.
   */
  connected(connectionId: string): Promise<void>;
  /** The connection ended (also one that never completed its handshake); idempotent. */
  disconnected(connectionId: string): void;
  /** This process has a first member of the group (resolves once it hears the group's sends), or lost its last. */
  groupJoined(group: string): Promise<void>;
  groupLeft(group: string): void;
  /** The first member of a user on this process arrived, or its last one left. */
  userJoined(userId: string): Promise<void>;
  userLeft(userId: string): void;
  /** The hub stops: pending remote calls fail, its channels are left. */
  close(): void;
}

/** A backplane serving every hub of a process (SignalRServerOptions.backplane or HubOptions.backplane). */
export interface Backplane {
  attach(host: BackplaneHost): HubBackplane;
}
