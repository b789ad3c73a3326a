// Encodes states with the protocol's own encoder, for other languages' decoders to be tested against (the Python SDK's tests run it).
// stdin: {"states": [...], "handles": {"id": handle}, "handleSpace": n, "hubTime": ms, "blocks": [[i, ...], ...]?}
// stdout: the frame as base64.
import { assembleFrame, encodeBlock, type FrameState } from '../src/index';

const chunks: Buffer[] = [];
for await (const chunk of process.stdin) chunks.push(chunk as Buffer);
const input = JSON.parse(Buffer.concat(chunks).toString('utf8')) as {
  states: FrameState[];
  handles: Record<string, number>;
  handleSpace: number;
  hubTime: number;
  blocks?: number[][];
};
const groups = input.blocks ?? [input.states.map((_, i) => i)];
const handleOf = (id: string) => input.handles[id];
const frame = assembleFrame(groups.map((g) => encodeBlock(g.map((i) => input.states[i]), handleOf)), input.handleSpace, input.hubTime);
process.stdout.write(Buffer.from(frame.buffer, frame.byteOffset, frame.byteLength).toString('base64'));
