"""Live WebSockets: the run's stream to browsers (JSON + binary JPEG frames) and the operator's control socket."""

from __future__ import annotations

import asyncio
import contextlib
import json

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from sqlmodel import Session
from starlette.concurrency import run_in_threadpool

from backend.api.deps import websocket_allowed, websocket_origin_ok, websocket_subprotocol
from backend.api.views import mission_out, run_out
from backend.live_messages import HelloMsg
from backend.models import Mission, Run
from backend.services.run import RunStateError

router = APIRouter(tags=["live"])
MAX_ID = 2**63  #: ids are the database's signed 64-bit integers
MAX_CONTROL_MESSAGE = 1024  #: a teleop or e-stop message is a few dozen characters


def _hello(ws: WebSocket, run_id: int) -> dict | None:
    with Session(ws.app.state.engine) as s:
        run = s.get(Run, run_id)
        if run is None:
            return None
        mission = s.get(Mission, run.mission_id)
        return HelloMsg(
            run=run_out(s, run, ws.app.state.manager), mission=mission_out(s, mission) if mission else None
        ).dump()


@router.websocket("/api/runs/{run_id}/live")
async def live(ws: WebSocket, run_id: int) -> None:
    """Telemetry, plans, events, state and score as JSON; camera (kind 1) and BEV (kind 2) JPEGs as binary
    messages whose first byte is the kind. Only the newest frame of each kind waits for a slow client."""
    await ws.accept(subprotocol=websocket_subprotocol(ws))  # first, so the client sees why it is closed
    if not websocket_origin_ok(ws):
        await ws.close(code=4403, reason="origin not allowed")
        return
    if not websocket_allowed(ws, write=False):
        await ws.close(code=4401, reason="token required")
        return
    if not 1 <= run_id < MAX_ID:
        await ws.close(code=4404, reason=f"run {run_id} not found")
        return
    hello = await run_in_threadpool(_hello, ws, run_id)
    if hello is None:
        await ws.close(code=4404, reason=f"run {run_id} not found")
        return
    hub = ws.app.state.manager.hub
    client = hub.subscribe(run_id)
    try:
        await ws.send_text(json.dumps(hello))

        async def drain() -> None:  # the browser sends nothing we need; notice when it goes
            with contextlib.suppress(Exception):
                while True:
                    await ws.receive_text()
            client.closed = True
            client.wake.set()

        reader = asyncio.create_task(drain())
        try:
            while not client.closed:
                msgs, frames = await client.next_batch()
                for m in msgs:
                    await ws.send_text(json.dumps(m, default=str))
                for kind, data in frames:
                    await ws.send_bytes(bytes([kind]) + data)
        finally:
            reader.cancel()
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        hub.unsubscribe(run_id, client)


@router.websocket("/api/runs/{run_id}/control")
async def control(ws: WebSocket, run_id: int) -> None:
    """Operator socket: ``{"linear", "angular"}`` teleop (during an intervention) or ``{"estop": true}``."""
    await ws.accept(subprotocol=websocket_subprotocol(ws))
    if not websocket_origin_ok(ws):
        await ws.close(code=4403, reason="origin not allowed")
        return
    if not websocket_allowed(ws, write=True):
        await ws.close(code=4401, reason="token required")
        return
    manager = ws.app.state.manager
    try:
        while True:
            raw = await ws.receive_text()
            try:
                if len(raw) > MAX_CONTROL_MESSAGE:
                    raise ValueError(f"message too long: {len(raw)} characters (at most {MAX_CONTROL_MESSAGE})")
                msg = json.loads(raw)
                if not isinstance(msg, dict):
                    raise ValueError("a JSON object is expected")
                if msg.get("estop") is True:
                    sup = manager.get(run_id)
                    rover = sup.rover.id if sup is not None else None
                    if rover is None:
                        raise ValueError(f"run {run_id} is not active")
                    await manager.estop(rover)
                    await ws.send_text(json.dumps({"ok": True, "estop": True}))
                    continue
                lin, ang = msg.get("linear"), msg.get("angular")
                if not all(isinstance(v, int | float) and not isinstance(v, bool) and -1 <= v <= 1 for v in (lin, ang)):
                    raise ValueError("linear and angular must be numbers in [-1, 1]")
                sup = manager.get(run_id)
                if sup is None:
                    raise ValueError(f"run {run_id} is not active")
                sup.set_teleop(float(lin), float(ang))
                await ws.send_text(json.dumps({"ok": True}))
            except RecursionError:
                await ws.send_text(json.dumps({"error": "JSON nested too deeply"}))
            except (ValueError, RunStateError) as exc:
                await ws.send_text(json.dumps({"error": str(exc)}))
    except WebSocketDisconnect:
        pass
