import { REASONS } from './cam/errors';

export class Metrics {
  readonly reasons = REASONS;
}
