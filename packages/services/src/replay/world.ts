import type { AgentAnnouncement, AgentState, ConvoyPlan, NoFlyZone, SarOperation } from '@cam/protocol';
import type { RecordedMessage } from '../record/reader';

// The world a recording describes at one instant, folded from its messages up to then: what a replay that
// starts part-way (--from) announces and publishes first.

export class RecordedWorld {
  readonly agents = new Map<string, { announcement: AgentAnnouncement; state: AgentState }>();
  readonly zones = new Map<string, NoFlyZone>();
  readonly plans = new Map<string, ConvoyPlan>();
  readonly operations = new Map<string, SarOperation>();

  apply(m: RecordedMessage): void {
    switch (m.topic) {
      case 'AgentAnnouncement':
        this.agents.set(m.value.id, { announcement: m.value, state: m.value.state });
        break;
      case 'AgentState': {
        const a = this.agents.get(m.value.id);
        if (a) a.state = m.value;
        break;
      }
      case 'AgentRemoved':
        this.agents.delete(m.value.id);
        break;
      case 'NoFlyZone':
        this.zones.set(m.value.id, m.value);
        break;
      case 'ConvoyPlan':
        this.plans.set(m.value.id, m.value);
        break;
      case 'SarOperation':
        this.operations.set(m.value.id, m.value);
        break;
      default:
        break;
    }
  }
}
