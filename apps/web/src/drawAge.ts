// Publish-to-draw, measured in the tab: how old a state is when the first frame that shows it is
// on screen. A state's `t` is its publisher's time on the hub clock (AgentHost stamps it so), and
// the tab knows the hub clock (CamClient.hubNow), so the age needs no clock outside the tab.
//
// A state counts as drawn at the first animation frame after the render call that took it in:
// the browser begins the next animation frame only once the previous one was handed to the
// display (with software WebGL, once SwiftShader drew it), so this includes the draw itself.
// Recording is off unless a profile arms it; while armed it keeps at most MAX_AGES ages and
// MAX_PENDING states in flight, so a long window or a flood cannot grow the tab's memory.

const MAX_PENDING = 1 << 17;
const MAX_AGES = 1 << 20;

export class DrawAges {
  private armed = false;
  /** Publication times (hub clock, ms) of the states taken in since the last render call. */
  private pending = new Float64Array(MAX_PENDING);
  private pendingCount = 0;
  /** Those taken in by the last render call, waiting for it to reach the display. */
  private rendered = new Float64Array(MAX_PENDING);
  private renderedCount = 0;
  private ages = new Float32Array(MAX_AGES);
  private ageCount = 0;
  /** Publish-to-receipt of the same states: tells the hub's and the socket's share from the drawing's. */
  private receiptAges = new Float32Array(MAX_AGES);
  private receiptCount = 0;
  /** States not recorded because a bound was reached (reported, so a truncated sample is visible). */
  dropped = 0;

  /** Starts a fresh sample. */
  arm(): void {
    this.armed = true;
    this.pendingCount = 0;
    this.renderedCount = 0;
    this.ageCount = 0;
    this.receiptCount = 0;
    this.dropped = 0;
  }

  /** Stops recording; returns the ages (ms) recorded since arm(): at draw, and at receipt. */
  disarm(): { drawn: Float32Array; received: Float32Array } {
    this.armed = false;
    return { drawn: this.ages.slice(0, this.ageCount), received: this.receiptAges.slice(0, this.receiptCount) };
  }

  /** A state published at `tSeconds` (hub clock) reached the store at `hubNowMs`. */
  received(tSeconds: number, hubNowMs: number): void {
    if (!this.armed) return;
    if (this.receiptCount < MAX_AGES) this.receiptAges[this.receiptCount++] = hubNowMs - tSeconds * 1000;
    if (this.pendingCount === MAX_PENDING) {
      this.dropped++;
      return;
    }
    this.pending[this.pendingCount++] = tSeconds * 1000;
  }

  /** The render call took in everything received so far. */
  renderCalled(): void {
    if (!this.armed || this.pendingCount === 0) return;
    // Still waiting for an earlier frame to reach the display: those states go with this one.
    const room = MAX_PENDING - this.renderedCount;
    const n = Math.min(room, this.pendingCount);
    this.rendered.set(this.pending.subarray(0, n), this.renderedCount);
    this.renderedCount += n;
    this.dropped += this.pendingCount - n;
    this.pendingCount = 0;
  }

  /** An animation frame began at `hubNowMs`: the last render call's frame is on the display. */
  presented(hubNowMs: number): void {
    if (!this.armed || this.renderedCount === 0) return;
    for (let i = 0; i < this.renderedCount; i++) {
      if (this.ageCount === MAX_AGES) {
        this.dropped += this.renderedCount - i;
        break;
      }
      this.ages[this.ageCount++] = hubNowMs - this.rendered[i];
    }
    this.renderedCount = 0;
  }
}
