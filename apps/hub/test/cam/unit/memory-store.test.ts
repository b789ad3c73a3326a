// The memory store alone: the WorldStore contract (support/store-contract.ts).
import { DEFAULT_WORLD } from '@cam/protocol';
import { MemoryWorldStore } from '../../../src/cam/memory-store';
import { worldStoreContract } from './support/store-contract';

worldStoreContract(async (clock) => ({ store: new MemoryWorldStore(DEFAULT_WORLD, clock) }));
