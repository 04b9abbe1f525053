"""``python -m backend.bench``: the server bench with its defaults, the figures as JSON on stdout."""

from __future__ import annotations

import json
from pathlib import Path

from backend.bench import run

if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(run(Path("out/bench")), indent=2))
