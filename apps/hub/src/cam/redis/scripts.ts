// The Lua scripts of the Redis store: one per check-and-change, so each runs atomically in Redis and
// two hub processes can never both own an agent or both grant one epoch. Every script gets the key
// prefix as ARGV[1] and builds its key names from it (keys.ts has the layout); the store needs one
// Redis server (not a Redis Cluster), which is what the cluster recipe runs.
//
// An agent is one hash `<p>agent:<id>`: a = announcement JSON (as announced; the owner fields are
// stamped on read), s = last state JSON, t = stateAt, c = active command JSON, o = ownerId,
// k = ownerKind, n = connectionId, e = epoch, h = home (the owner an adopted agent goes back to).
// `<p>agents` is the set of ids, `<p>conn:<connectionId>` the ids a connection holds.

// Every script that changes an agent's owner fields (claim, transfer, removal) numbers the change and
// publishes it on `<p>owners` in the same atomic call (OWNER_CHANGED below): every hub process keeps a
// cache of owner fields from them (redis-owner-cache.ts) and checks states against it.

export interface ScriptSource {
  readonly name: string;
  readonly lua: string;
}

/**
 * Numbers an owner change (INCR `<p>owner-seq`) and publishes it on `<p>owners`: {s, i, o, n, e} for a
 * new owner, {s, i, r = 1} for a removal. Returns the change number. Prepended to the scripts below.
 */
const OWNER_CHANGED = `
local function ownerChanged(p, id, o, n, e)
  local s = redis.call('INCR', p .. 'owner-seq')
  local m
  if o then m = cjson.encode({s = s, i = id, o = o, n = n, e = tonumber(e)}) else m = cjson.encode({s = s, i = id, r = 1}) end
  redis.call('PUBLISH', p .. 'owners', m)
  return s
end
`;

/**
 * claimAgent. ARGV: p, id, ownerId, ownerKind, conn, announcement, state, stateAt.
 * Returns {0, prev} | {1, prev, epoch, change number (0: the owner fields did not change)}.
 */
export const CLAIM_AGENT: ScriptSource = {
  name: 'claimAgent',
  lua: `${OWNER_CHANGED}
local p, id = ARGV[1], ARGV[2]
local key = p .. 'agent:' .. id
local prev = redis.call('HGETALL', key)
local cur = redis.call('HMGET', key, 'o', 'n', 'e')
if cur[1] and cur[1] ~= ARGV[3] then return {0, prev} end
local epoch = 1
local change = true
if cur[1] then
  epoch = tonumber(cur[3])
  change = cur[2] ~= ARGV[5]
  if change then
    epoch = epoch + 1
    redis.call('SREM', p .. 'conn:' .. cur[2], id)
  end
end
redis.call('HSET', key, 'a', ARGV[6], 's', ARGV[7], 't', ARGV[8], 'o', ARGV[3], 'k', ARGV[4], 'n', ARGV[5], 'e', epoch)
redis.call('SADD', p .. 'agents', id)
redis.call('SADD', p .. 'conn:' .. ARGV[5], id)
local s = 0
if change then s = ownerChanged(p, id, ARGV[3], ARGV[5], epoch) end
return {1, prev, epoch, s}
`,
};

/**
 * The owner fields of some agents, for the state check. ARGV: p, id... Returns the change number it
 * read at (`<p>owner-seq`), then o, n, e per id ('' when absent).
 */
export const OWNERS_OF: ScriptSource = {
  name: 'ownersOf',
  lua: `
local p = ARGV[1]
local out = {redis.call('GET', p .. 'owner-seq') or '0'}
for i = 2, #ARGV do
  local cur = redis.call('HMGET', p .. 'agent:' .. ARGV[i], 'o', 'n', 'e')
  out[#out + 1] = cur[1] or ''
  out[#out + 1] = cur[2] or ''
  out[#out + 1] = cur[3] or ''
end
return out
`,
};

/**
 * Writes coalesced states, each only while the connection and epoch it was accepted under still hold
 * the agent (a state of a former owner never lands). ARGV: p, then (id, conn, epoch, state, stateAt)*.
 * Returns how many were written.
 */
export const WRITE_STATES: ScriptSource = {
  name: 'writeStates',
  lua: `
local p = ARGV[1]
local written = 0
for i = 2, #ARGV, 5 do
  local key = p .. 'agent:' .. ARGV[i]
  local cur = redis.call('HMGET', key, 'n', 'e')
  if cur[1] == ARGV[i + 1] and cur[2] == ARGV[i + 2] then
    redis.call('HSET', key, 's', ARGV[i + 3], 't', ARGV[i + 4])
    written = written + 1
  end
end
return written
`,
};

/**
 * A probe of the owners channel: publishes {s = the current change number, probe = token} on
 * `<p>owners`, in order with the changes. ARGV: p, token.
 */
export const PROBE_OWNERS: ScriptSource = {
  name: 'probeOwners',
  lua: `
local p = ARGV[1]
local s = tonumber(redis.call('GET', p .. 'owner-seq') or '0')
redis.call('PUBLISH', p .. 'owners', cjson.encode({s = s, probe = ARGV[2]}))
return s
`,
};

/** The owner kind of some agents (for /metrics). ARGV: p, id... Returns k per id ('' when absent). */
export const KINDS_OF: ScriptSource = {
  name: 'kindsOf',
  lua: `
local p = ARGV[1]
local out = {}
for i = 2, #ARGV do out[#out + 1] = redis.call('HGET', p .. 'agent:' .. ARGV[i], 'k') or '' end
return out
`,
};

/** setCommand. ARGV: p, id, command. Returns the record after the change, or nil for an unknown agent. */
export const SET_COMMAND: ScriptSource = {
  name: 'setCommand',
  lua: `
local key = ARGV[1] .. 'agent:' .. ARGV[2]
if redis.call('EXISTS', key) == 0 then return false end
redis.call('HSET', key, 'c', ARGV[3])
return redis.call('HGETALL', key)
`,
};

/** removeAgent. ARGV: p, id, ownerId ('' = the hub removes it), conn. Returns {0} | {2, rec} (not the owner) | {1, rec, change number}. */
export const REMOVE_AGENT: ScriptSource = {
  name: 'removeAgent',
  lua: `${OWNER_CHANGED}
local p, id = ARGV[1], ARGV[2]
local key = p .. 'agent:' .. id
local rec = redis.call('HGETALL', key)
if #rec == 0 then return {0} end
local cur = redis.call('HMGET', key, 'o', 'n')
if ARGV[3] ~= '' and (cur[1] ~= ARGV[3] or cur[2] ~= ARGV[4]) then return {2, rec} end
redis.call('DEL', key)
redis.call('SREM', p .. 'agents', id)
redis.call('SREM', p .. 'conn:' .. cur[2], id)
redis.call('HDEL', p .. 'held', id)
return {1, rec, ownerChanged(p, id)}
`,
};

/**
 * transferAgent. ARGV: p, id, ownerId, ownerKind, conn, expected conn, expected epoch ('' '' = any).
 * Returns {0} (unknown) | {2, rec} (no longer as expected) | {1, prev, epoch, change number}.
 */
export const TRANSFER_AGENT: ScriptSource = {
  name: 'transferAgent',
  lua: `${OWNER_CHANGED}
local p, id = ARGV[1], ARGV[2]
local key = p .. 'agent:' .. id
local rec = redis.call('HGETALL', key)
if #rec == 0 then return {0} end
local cur = redis.call('HMGET', key, 'n', 'e')
if ARGV[6] ~= '' and (cur[1] ~= ARGV[6] or cur[2] ~= ARGV[7]) then return {2, rec} end
local epoch = tonumber(cur[2]) + 1
redis.call('HSET', key, 'o', ARGV[3], 'k', ARGV[4], 'n', ARGV[5], 'e', epoch)
redis.call('SREM', p .. 'conn:' .. cur[1], id)
redis.call('SADD', p .. 'conn:' .. ARGV[5], id)
return {1, rec, epoch, ownerChanged(p, id, ARGV[3], ARGV[5], epoch)}
`,
};

/**
 * putZone / putOperation with the issuer rule of the memory store (see Issuer in store.ts).
 * ARGV: data hash, issued-by hash, issuer-kind hash, id, json ('' = delete), has issuer (0/1),
 * issuer ownerId, issuer ownerKind, override (0/1), the record's issuedBy ('' = none),
 * operation (0/1: an operation whose stored status is 'announced' may be taken over by any service,
 * as in the memory store). Returns {1} | {0, issuedBy}.
 */
export const PUT_ISSUED: ScriptSource = {
  name: 'putIssued',
  lua: `
local data, by, kinds, id = ARGV[1], ARGV[2], ARGV[3], ARGV[4]
if ARGV[6] == '1' and ARGV[9] ~= '1' and redis.call('HEXISTS', data, id) == 1 then
  local issued = redis.call('HGET', by, id)
  if issued and issued ~= ARGV[7] then
    local kind = redis.call('HGET', kinds, id)
    local takeover = ARGV[11] == '1' and ARGV[8] == 'service'
      and cjson.decode(redis.call('HGET', data, id)).status == 'announced'
    if not takeover and not (ARGV[8] == 'service' and kind ~= 'service') then return {0, issued} end
  end
end
if ARGV[5] == '' then
  redis.call('HDEL', data, id)
  redis.call('HDEL', by, id)
  redis.call('HDEL', kinds, id)
else
  redis.call('HSET', data, id, ARGV[5])
  if ARGV[10] ~= '' then redis.call('HSET', by, id, ARGV[10]) else redis.call('HDEL', by, id) end
  if ARGV[6] == '1' then redis.call('HSET', kinds, id, ARGV[8]) end
end
return {1}
`,
};

/** setHome. ARGV: p, id, ownerId ('' = clear). Nothing for an unknown agent. */
export const SET_HOME: ScriptSource = {
  name: 'setHome',
  lua: `
local key = ARGV[1] .. 'agent:' .. ARGV[2]
if redis.call('EXISTS', key) == 0 then return 0 end
if ARGV[3] == '' then redis.call('HDEL', key, 'h') else redis.call('HSET', key, 'h', ARGV[3]) end
return 1
`,
};

/** claimOwner: the record is created only when the id is unknown. ARGV: owners hash, id, fresh record JSON. Returns {1, json} (created) | {0, json}. */
export const CLAIM_OWNER: ScriptSource = {
  name: 'claimOwner',
  lua: `
local cur = redis.call('HGET', ARGV[1], ARGV[2])
if cur then return {0, cur} end
redis.call('HSET', ARGV[1], ARGV[2], ARGV[3])
return {1, ARGV[3]}
`,
};

/**
 * A lease: taken when free, expired, or already the holder's; renewed only by its holder.
 * ARGV: key, holder, ttl ms. Returns {1, holder, ttl} when the caller holds it, {0, holder, pttl} otherwise.
 */
export const ACQUIRE_LEASE: ScriptSource = {
  name: 'acquireLease',
  lua: `
local cur = redis.call('GET', ARGV[1])
if cur and cur ~= ARGV[2] then return {0, cur, redis.call('PTTL', ARGV[1])} end
redis.call('SET', ARGV[1], ARGV[2], 'PX', ARGV[3])
return {1, ARGV[2], tonumber(ARGV[3])}
`,
};

/** Releases a lease only when the caller holds it. ARGV: key, holder. Returns 1 when released. */
export const RELEASE_LEASE: ScriptSource = {
  name: 'releaseLease',
  lua: `
if redis.call('GET', ARGV[1]) == ARGV[2] then return redis.call('DEL', ARGV[1]) end
return 0
`,
};

export const SCRIPTS = [SET_HOME, CLAIM_AGENT, OWNERS_OF, PROBE_OWNERS, KINDS_OF, WRITE_STATES, SET_COMMAND, REMOVE_AGENT, TRANSFER_AGENT, PUT_ISSUED, CLAIM_OWNER, ACQUIRE_LEASE, RELEASE_LEASE];
