// Every `cam` command, one line each; `cam help` lists them by name. A new command is a file in this
// folder that exports a `defineCommand(...)` and one more line here.
export { run } from './run';
export { record } from './record';
export { replayCommand as replay } from './replay';
export { services } from './services';
export { sar } from './sar';
export { sweep } from './sweep';
export { worker } from './worker';
export { detect } from './detect';
export { conflicts } from './conflicts';
export { weather } from './weather';
export { vertiports } from './vertiports';
export { token } from './token';
export { cluster } from './cluster';

// Kept for src/worker/main.ts, which imports it from here.
export { hubUrl } from './hub';
