export const REASONS = ['invalid'];
