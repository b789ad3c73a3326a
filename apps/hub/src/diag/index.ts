export { DiagHub } from './diag-hub';
