// A websocket that reconnects by itself (backoff 0.5 s → 5 s) and reports its state, for
// WS /api/runs/{id}/live (JSON messages + binary frames: first byte = kind) and /control.

import { wsProtocols, wsUrl } from "./api.js";

export const FRAME_CAMERA = 1;
export const FRAME_BEV = 2;

export class ReconnectingSocket {
  /**
   * @param {string} path  e.g. "/api/runs/3/live" (the token goes as a subprotocol)
   * @param {object} h  {onJson(msg), onBinary(kind, blob), onState(state, info), shouldReconnect()}
   */
  constructor(path, h = {}) {
    this.path = path;
    this.h = h;
    this.ws = null;
    this.state = "idle"; // connecting | open | reconnecting | closed
    this.attempt = 0;
    this.everOpened = false;
    this.closedByUs = false;
    this.timer = 0;
    this.lastMessageAt = 0;
  }

  open() {
    this.closedByUs = false;
    this._connect();
    return this;
  }

  _setState(state, info = {}) {
    this.state = state;
    if (this.h.onState) this.h.onState(state, { attempt: this.attempt, everOpened: this.everOpened, ...info });
  }

  _connect() {
    clearTimeout(this.timer);
    let ws;
    try {
      ws = new WebSocket(wsUrl(this.path), wsProtocols());
    } catch (err) {
      this._scheduleReconnect(String(err));
      return;
    }
    ws.binaryType = "arraybuffer";
    this.ws = ws;
    this._setState(this.everOpened ? "reconnecting" : "connecting");
    ws.onopen = () => {
      if (ws !== this.ws) return;
      const wasReconnect = this.everOpened;
      this.everOpened = true;
      this.attempt = 0;
      this._setState("open", { reconnected: wasReconnect });
    };
    ws.onmessage = (ev) => {
      if (ws !== this.ws) return;
      this.lastMessageAt = performance.now();
      if (typeof ev.data === "string") {
        let msg;
        try {
          msg = JSON.parse(ev.data);
        } catch {
          return;
        }
        if (this.h.onJson) this.h.onJson(msg);
      } else if (ev.data instanceof ArrayBuffer && ev.data.byteLength > 1) {
        const kind = new Uint8Array(ev.data, 0, 1)[0];
        const blob = new Blob([new Uint8Array(ev.data, 1)], { type: "image/jpeg" });
        if (this.h.onBinary) this.h.onBinary(kind, blob);
      }
    };
    ws.onclose = (ev) => {
      if (ws !== this.ws) return;
      this.ws = null;
      if (this.closedByUs) {
        this._setState("closed", { code: ev.code });
        return;
      }
      const again = this.h.shouldReconnect ? this.h.shouldReconnect(ev) : true;
      if (!again) {
        this._setState("closed", { code: ev.code, reason: ev.reason });
        return;
      }
      this._scheduleReconnect(ev.reason || `code ${ev.code}`);
    };
    ws.onerror = () => {
      /* onclose follows */
    };
  }

  _scheduleReconnect(why) {
    this.attempt += 1;
    const delay = Math.min(5000, 500 * 2 ** Math.min(this.attempt - 1, 4));
    this._setState("reconnecting", { why, delayMs: delay });
    this.timer = setTimeout(() => {
      if (!this.closedByUs) this._connect();
    }, delay);
  }

  send(obj) {
    if (this.ws && this.ws.readyState === WebSocket.OPEN) {
      this.ws.send(JSON.stringify(obj));
      return true;
    }
    return false;
  }

  get isOpen() {
    return !!this.ws && this.ws.readyState === WebSocket.OPEN;
  }

  close() {
    this.closedByUs = true;
    clearTimeout(this.timer);
    if (this.ws) {
      const ws = this.ws;
      this.ws = null;
      try {
        ws.close(1000, "page left");
      } catch {
        /* already closed */
      }
    }
    this._setState("closed");
  }
}
