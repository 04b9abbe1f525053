"""The SDK's checkpoints JSON (``GET /checkpoints-list``'s reply): ``{"checkpoints_list": [...]}``.

Carries per checkpoint: order (``sequence``), latitude, longitude, ``id`` (when the checkpoint has one) and
``name`` (not an SDK field, but the reader takes it and the SDK ignores extra fields). It cannot carry a radius
(the competition backend decides when a checkpoint counts as reached), nor the mission's name, rules, points,
time limit or scenario: the reader then gives every checkpoint the mission default radius (15 m), names the
mission after the file and uses the ERC rules.
"""

from __future__ import annotations

import json

from missions.model import Mission


def write_sdk_json(mission: Mission) -> str:
    items = []
    for i, cp in enumerate(mission.checkpoints, start=1):
        item: dict = {"sequence": i, "latitude": cp.latitude, "longitude": cp.longitude}
        if cp.id is not None:
            item = {"id": cp.id, **item}
        if cp.name:
            item["name"] = cp.name
        items.append(item)
    # json.dumps writes floats with repr (exact); ensure_ascii=False keeps names readable, still valid JSON
    return json.dumps({"checkpoints_list": items, "latest_scanned_checkpoint": 0}, indent=2, ensure_ascii=False) + "\n"
