export * from './primitives';
export * from './agents';
export * from './world';
export * from './conflicts';
export * from './hub';
export * from './validate';
export * from './fast-state';
export * from './roles';
