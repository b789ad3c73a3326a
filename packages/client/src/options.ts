import type { OwnerKind } from '@cam/protocol';

export type CamProtocol = 'json' | 'messagepack';
export type CamTransport = 'WebSockets' | 'ServerSentEvents' | 'LongPolling';
export type CamStatus = 'connected' | 'reconnecting' | 'disconnected';
export type CamLogLevel = 'none' | 'error' | 'warning' | 'information' | 'debug';

export interface CamClientOptions {
  /** The hub's URL, e.g. http://localhost:8080/hub */
  url: string;
  /** Stable identity: a tab keeps it across reloads, so it can reclaim its agents. */
  ownerId: string;
  ownerKind: OwnerKind;
  /**
   * The secret the hub gave this ownerId in an earlier Welcome (kept by the app beside the id). The
   * hub refuses a Hello for an ownerId it knows without it. The client keeps the newest one itself
   * and presents it on every reconnect.
   */
  ownerToken?: string;
  /** Called with the ownerToken of every Welcome, so the app can persist it beside the ownerId. */
  onOwnerToken?: (ownerToken: string) => void;
  name?: string;
  /** Hub protocol; default 'json'. */
  protocol?: CamProtocol;
  /** Workers: how many agents they will adopt. */
  capacity?: number;
  /** Reconnect automatically after a lost connection (re-Hello, re-subscribe, new snapshot); default true. */
  reconnect?: boolean;
  /** Resume the same connection after a short socket loss, without losing messages; default true. */
  statefulReconnect?: boolean;
  /** Force one transport; default: the best the hub offers. */
  transport?: CamTransport;
  /** Bearer token for hubs that authenticate. */
  accessToken?: () => string | Promise<string>;
  /** Log level of the underlying SignalR connection; default 'warning'. */
  logLevel?: CamLogLevel;
  /** Round trips used to estimate the hub clock; default 5. */
  clockSamples?: number;
  /** Delays between reconnect attempts, ms; the last repeats forever. Default [0, 250, 1000, 2000, 5000]. */
  retryDelaysMs?: number[];
  /**
   * Live publishers: at most this many PublishStates batches unconfirmed by the hub (a Time call
   * after them is the fence); while that many are in flight, newer states replace waiting ones, so
   * a hub that falls behind gets the newest states rather than a backlog. Default 0: no limit, every
   * state published is sent (a replay wants every one).
   */
  statesInFlight?: number;
}
