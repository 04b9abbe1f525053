"""The native YAML mission (``missions/examples/README.md``): the one format that carries everything — name,
description, default radius, difficulty points, rules, time limit, scenario and, per checkpoint, name, id and
radius (written only where the checkpoint has its own, so the default stays the default)."""

from __future__ import annotations

from typing import Any

import yaml

from missions.model import Mission


def write_yaml(mission: Mission) -> str:
    data: dict[str, Any] = {"name": mission.name}
    if mission.description:
        data["description"] = mission.description
    if mission.scenario:
        data["scenario"] = mission.scenario
    data["points"] = mission.points
    data["radius_m"] = mission.radius_m
    data["rules"] = mission.rules
    if mission.time_limit_s is not None:
        data["time_limit_s"] = mission.time_limit_s
    cps = []
    for cp in mission.checkpoints:
        item: dict[str, Any] = {}
        if cp.name:
            item["name"] = cp.name
        if cp.id is not None:
            item["id"] = cp.id
        item["lat"] = cp.latitude
        item["lon"] = cp.longitude
        if cp.radius_m is not None:
            item["radius_m"] = cp.radius_m
        cps.append(item)
    data["checkpoints"] = cps
    # safe_dump quotes any string that would read back as another type, and writes floats with repr. Written
    # raw, the characters YAML counts as line breaks (NEL, LS, PS) fold to spaces when read back: with any of
    # them in a name, every non-ASCII character is written as an escape instead
    raw_ok = not any(ch in str(v) for v in _strings(data) for ch in "\x85\u2028\u2029")
    body = yaml.safe_dump(data, sort_keys=False, allow_unicode=raw_ok, default_flow_style=None, width=1000)
    return "# GeNIE mission (native YAML, missions/examples/README.md)\n" + body


def _strings(value: object) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for k, v in value.items() for s in (*_strings(k), *_strings(v))]
    if isinstance(value, list | tuple):
        return [s for v in value for s in _strings(v)]
    return []
