import { clientVersion } from '../../client/src/index';

export const protocolVersion = clientVersion;
