import { Metrics } from '../metrics';

export const camMetrics = new Metrics();
