import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { TOPICS, type TopicName } from '@cam/protocol';

// The JSON Schema of each topic, as packages/protocol generates it (schema/<Topic>.schema.json): what every
// MCAP channel carries as its schema, so that any reader can validate the messages.

const SCHEMA_DIR = new URL('../schema/', import.meta.resolve('@cam/protocol'));

export const TOPIC_NAMES = Object.keys(TOPICS) as TopicName[];

/** The schema file's text for one topic. */
export function topicSchemaText(topic: TopicName): string {
  return readFileSync(fileURLToPath(new URL(`${topic}.schema.json`, SCHEMA_DIR)), 'utf8');
}
