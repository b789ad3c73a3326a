// The repository's shared seeded generator (mulberry32).
export { rng } from '@cam/testing';
