// Identity: who a connection is (principal), from a bearer token or as anonymous, and which browser
// origins may reach the hub. docs/security.md says what the hub promises.
export { createAuthenticate, type Authenticate } from './authenticate';
export { defaultAnonymousRoles, isLoopbackHost, parseAnonymousRoles } from './anonymous';
export { authFromEnv, loadJwks, type AuthFromEnv, type HubAuthOptions } from './config';
export { hubIdentity, type HubIdentity } from './identity';
export { metricsGuard } from './metrics-guard';
export { originPolicy, parseAllowedOrigins, type OriginCheck } from './origins';
export { ANONYMOUS_SUB, anonymousPrincipal, hasRole, isPrincipal, principalFromUser, principalOf, samePrincipal, type Principal } from './principal';
export { ASYMMETRIC_ALGORITHMS, createVerifier, TokenError, type TokenVerifier, type VerifierKeys } from './verify';
export { whoami } from './whoami';
