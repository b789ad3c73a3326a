// What the hub and the `cam` CLI share about tokens: the hub key and minting.
export { hubKey, keyFilePath, loadOrCreateKeyFile, MIN_SECRET_LENGTH, type HubKey } from './key-file';
export { checkSub, MAX_SUB_LENGTH, MAX_TTL_SECONDS, mintToken, parseTtl, TOKEN_AUDIENCE, TOKEN_ENV, type MintOptions } from './mint';
