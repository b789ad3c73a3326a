// Who this tab is. Identities live in localStorage so a reloaded tab comes back as the same
// owner (and the hub can hand its agents back). Two tabs of one browser must not share an
// identity, so each tab holds a Web Lock on the identity it uses: a second tab finds the first
// identity locked and takes (or creates) the next one.

const IDS_KEY = 'cam.ownerIds';
const NAME_KEY = (id: string) => `cam.name.${id}`;
const SEQ_KEY = (id: string) => `cam.agentSeq.${id}`;
/** The hub's secret for the id (Welcome.ownerToken): kept beside it, so a reload can reclaim its agents. */
const TOKEN_KEY = (id: string) => `cam.ownerToken.${id}`;

export interface Identity {
  ownerId: string;
  name: string;
  setName(name: string): void;
  /** The ownerToken the hub gave this id, if it gave one yet. */
  ownerToken(): string | undefined;
  setOwnerToken(token: string): void;
  /** A fresh agent id, unique for this owner across reloads. */
  nextAgentId(prefix: string): string;
}

/** The ownerToken the hub gave `ownerId` in this browser, if any. */
export function readOwnerToken(ownerId: string): string | undefined {
  try {
    return localStorage.getItem(TOKEN_KEY(ownerId)) ?? undefined;
  } catch {
    return undefined;
  }
}

/** Keeps the ownerToken beside the id (a later reload presents it in Hello). */
export function keepOwnerToken(ownerId: string, token: string): void {
  try {
    localStorage.setItem(TOKEN_KEY(ownerId), token);
  } catch {
    // Storage full or disabled: this tab keeps the token in memory (the client has it) until it closes.
  }
}

function randomId(): string {
  const bytes = new Uint8Array(4);
  crypto.getRandomValues(bytes);
  return `tab-${[...bytes].map((b) => b.toString(16).padStart(2, '0')).join('')}`;
}

function readIds(): string[] {
  try {
    const parsed: unknown = JSON.parse(localStorage.getItem(IDS_KEY) ?? '[]');
    return Array.isArray(parsed) ? parsed.filter((x): x is string => typeof x === 'string' && /^tab-[0-9a-f]{8}$/.test(x)) : [];
  } catch {
    return [];
  }
}

/** Holds the lock until the tab goes away: the promise given to the lock never settles. */
function tryLock(id: string): Promise<boolean> {
  const locks = (navigator as Navigator & { locks?: LockManager }).locks;
  if (!locks) return Promise.resolve(true);
  return new Promise((resolve) => {
    void locks.request(`cam-owner-${id}`, { ifAvailable: true }, (lock) => {
      if (!lock) {
        resolve(false);
        return undefined;
      }
      resolve(true);
      return new Promise<void>(() => {});
    });
  });
}

export async function claimIdentity(): Promise<Identity> {
  const ids = readIds();
  let ownerId: string | undefined;
  for (const id of ids) {
    if (await tryLock(id)) {
      ownerId = id;
      break;
    }
  }
  if (!ownerId) {
    ownerId = randomId();
    await tryLock(ownerId);
    localStorage.setItem(IDS_KEY, JSON.stringify([...ids, ownerId].slice(-16)));
  }
  const id = ownerId;
  const identity: Identity = {
    ownerId: id,
    name: localStorage.getItem(NAME_KEY(id)) ?? `Tab ${id.slice(-4)}`,
    setName(name: string) {
      identity.name = name.trim().slice(0, 80) || identity.name;
      localStorage.setItem(NAME_KEY(id), identity.name);
    },
    ownerToken: () => readOwnerToken(id),
    setOwnerToken: (token: string) => keepOwnerToken(id, token),
    nextAgentId(prefix: string) {
      const n = Number(localStorage.getItem(SEQ_KEY(id)) ?? '0') + 1;
      localStorage.setItem(SEQ_KEY(id), String(n));
      return `${id}.${prefix}${n}`;
    },
  };
  return identity;
}
