// @cam/testing: what every test of the repository may share (bounded waits, a seeded generator).
// It depends on nothing, so a test of any package or app can use it without a wrong-way import;
// only tests import it (the dependency check refuses it in src/).
export { until, within, type UntilOptions } from './wait';
export { rng } from './rng';
export { startRedis, freePort, type RedisOptions, type TestRedis } from './redis';
