// Keyboard / pad teleop with a dead-man rule: commands stream at ~10 Hz while a key is held;
// releasing every key, leaving the window or disabling teleop sends zeros at once.
// +linear = forward, +angular = turn left (the SDK's convention).

const KEYMAP = {
  KeyW: "fwd",
  ArrowUp: "fwd",
  KeyS: "back",
  ArrowDown: "back",
  KeyA: "left",
  ArrowLeft: "left",
  KeyD: "right",
  ArrowRight: "right",
};

export const TELEOP_PERIOD_MS = 100;

export class Teleop {
  /** @param {{send: (linear: number, angular: number) => void, onChange?: (cmd, teleop) => void}} opts */
  constructor({ send, onChange = null }) {
    this.sendFn = send;
    this.onChange = onChange;
    this.enabled = false;
    this.speed = 0.5;
    this.held = new Set(); // "fwd" | "back" | "left" | "right"
    this.timer = 0;
    this.moving = false;
    this.sent = 0;
    this.cmd = { linear: 0, angular: 0 };
    this._onBlur = () => this.releaseAll();
    this._onVisibility = () => {
      if (document.hidden) this.releaseAll();
    };
    window.addEventListener("blur", this._onBlur);
    document.addEventListener("visibilitychange", this._onVisibility);
  }

  /** The page that drove with this is gone: disable it (a stop goes out if it was moving) and stop
   * listening to the window. */
  dispose() {
    this.setEnabled(false);
    window.removeEventListener("blur", this._onBlur);
    document.removeEventListener("visibilitychange", this._onVisibility);
  }

  static isTeleopKey(code) {
    return code in KEYMAP;
  }

  setEnabled(on) {
    on = !!on;
    if (on === this.enabled) return;
    this.enabled = on;
    if (!on) this.releaseAll();
    this._changed();
  }

  setSpeed(v) {
    this.speed = Math.max(0.05, Math.min(1, Number(v) || 0.5));
    if (this.held.size) this._tick();
  }

  /** Returns true when the key is a teleop key (the caller then prevents its default). */
  keyDown(code) {
    const dir = KEYMAP[code];
    if (!dir) return false;
    if (!this.enabled) return true;
    if (!this.held.has(dir)) {
      this.held.add(dir);
      this._update();
    }
    return true;
  }

  keyUp(code) {
    const dir = KEYMAP[code];
    if (!dir) return false;
    if (this.held.delete(dir)) this._update();
    return true;
  }

  press(dir) {
    if (!this.enabled) return;
    this.held.add(dir);
    this._update();
  }

  release(dir) {
    if (this.held.delete(dir)) this._update();
  }

  releaseAll() {
    const had = this.held.size > 0 || this.moving;
    this.held.clear();
    if (had) this._update();
  }

  command() {
    const f = (this.held.has("fwd") ? 1 : 0) - (this.held.has("back") ? 1 : 0);
    const t = (this.held.has("left") ? 1 : 0) - (this.held.has("right") ? 1 : 0);
    const round = (v) => Math.round(v * 100) / 100;
    return { linear: round(f * this.speed), angular: round(t * Math.max(this.speed, 0.3)) };
  }

  _update() {
    const active = this.enabled && this.held.size > 0;
    if (active) {
      this._tick();
      if (!this.timer) this.timer = setInterval(() => this._tick(), TELEOP_PERIOD_MS);
    } else {
      clearInterval(this.timer);
      this.timer = 0;
      if (this.moving) {
        // dead-man: release = stop, sent at once (and once more shortly after, in case one is lost)
        this._send(0, 0);
        setTimeout(() => {
          if (!this.held.size) this._send(0, 0);
        }, TELEOP_PERIOD_MS);
      }
      this.moving = false;
      this.cmd = { linear: 0, angular: 0 };
    }
    this._changed();
  }

  _tick() {
    if (!this.enabled || !this.held.size) return;
    const c = this.command();
    this.cmd = c;
    this.moving = true;
    this._send(c.linear, c.angular);
  }

  _send(linear, angular) {
    this.sent += 1;
    try {
      this.sendFn(linear, angular);
    } catch (err) {
      console.error("teleop send failed", err);
    }
  }

  _changed() {
    if (this.onChange) this.onChange(this.cmd, this);
  }
}
