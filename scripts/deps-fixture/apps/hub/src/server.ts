import { camMetrics } from './cam/hub';

export const startHub = () => camMetrics;
