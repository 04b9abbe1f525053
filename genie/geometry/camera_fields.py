"""The ``genie-camera`` file format's name and version, and the typed field reader behind its error messages.

Kept apart from the camera models because :mod:`genie.geometry.mount` reads mount descriptions with the
same reader and errors, and neither needs any optics to do it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

FORMAT_NAME = "genie-camera"
FORMAT_VERSION = 1


class CalibrationError(ValueError):
    """A calibration (or mount) description is missing a field or has a wrong one."""


class FieldReader:
    """Reads typed fields from a mapping; every error names the field and the file it came from."""

    def __init__(self, data: Any, context: str = "camera calibration", prefix: str = "") -> None:
        self.context = context
        self.prefix = prefix
        if not isinstance(data, Mapping):
            where = f"field '{prefix.rstrip('.')}'" if prefix else "the top level"
            raise CalibrationError(f"{context}: {where} must be a mapping, got {type(data).__name__}")
        self.data = data

    def error(self, name: str, problem: str) -> CalibrationError:
        return CalibrationError(f"{self.context}: field '{self.prefix}{name}' {problem}")

    def has(self, name: str) -> bool:
        return name in self.data and self.data[name] is not None

    def _raw(self, name: str) -> Any:
        if not self.has(name):
            raise self.error(name, "is missing")
        return self.data[name]

    def number(self, name: str, default: float | None = None, positive: bool = False) -> float:
        if default is not None and not self.has(name):
            return float(default)
        value = self._raw(name)
        if not _is_number(value):
            raise self.error(name, f"must be a number, got {_describe(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(name, f"must be finite, got {value}")
        if positive and value <= 0:
            raise self.error(name, f"must be > 0, got {value}")
        return value

    def integer(self, name: str, positive: bool = True) -> int:
        value = self._raw(name)
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise self.error(name, f"must be an integer, got {_describe(value)}")
        if positive and value <= 0:
            raise self.error(name, f"must be > 0, got {value}")
        return int(value)

    def numbers(self, name: str, count: int) -> tuple[float, ...]:
        value = self._raw(name)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, str | bytes) or not isinstance(value, Sequence):
            raise self.error(name, f"must be {count} numbers, got {_describe(value)}")
        if len(value) != count:
            raise self.error(name, f"must be {count} numbers, got {len(value)}")
        for item in value:
            if not _is_number(item) or not math.isfinite(float(item)):
                raise self.error(name, f"must be {count} finite numbers, got {_describe(item)} in the list")
        return tuple(float(x) for x in value)

    def string(self, name: str) -> str:
        value = self._raw(name)
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {_describe(value)}")
        return value


def _is_number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float | np.integer | np.floating)


def _describe(value: Any) -> str:
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type(value).__name__} {text}"


def _context(source: str | Path | None) -> str:
    return f"camera calibration '{source}'" if source is not None else "camera calibration"
