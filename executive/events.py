"""The mission's event log: ``mission.jsonl``, one JSON event per line, flushed as it happens.

Every event carries ``t_sim`` (simulated time [s]), ``t_wall`` (wall time since the mission started
[s]) and ``event``; the event kinds and their fields are those of INTERFACES.md (``perceive``,
``select``, ``plan``, ``attempt``, ``push``, ``failure``, ``end``), plus ``start``, ``give_up``,
``place`` and ``hand_not_empty`` (the fingers closed in on an object a release left between them),
which extend it.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

import numpy as np

EVENT_KINDS = ("start", "perceive", "select", "plan", "attempt", "push", "place", "give_up", "failure", "end",
               "hand_not_empty")


def _plain(value: Any) -> Any:
    """JSON-friendly copies of numpy scalars and arrays."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float):
        return round(value, 6)
    return value


class EventLog:
    """Appends events to a JSONL file (if given) and keeps them in memory.

    Args:
        path: the ``mission.jsonl`` to write; None keeps events in memory only.
        sim_clock: returns the simulated time [s].
    """

    def __init__(self, path: str | Path | None, sim_clock: Callable[[], float]):
        self.path = Path(path) if path is not None else None
        self._sim_clock = sim_clock
        self._t0 = time.perf_counter()
        self.events: list[dict] = []
        self._file: TextIO | None = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.path.open("w")
        self.listeners: list[Callable[[dict], None]] = []

    def wall_time(self) -> float:
        return time.perf_counter() - self._t0

    def emit(self, event: str, **fields: Any) -> dict:
        if event not in EVENT_KINDS:
            raise ValueError(f"unknown event {event!r} (valid: {', '.join(EVENT_KINDS)})")
        record = {"t_sim": round(float(self._sim_clock()), 4), "t_wall": round(self.wall_time(), 4), "event": event}
        record.update(_plain(fields))
        self.events.append(record)
        if self._file is not None:
            self._file.write(json.dumps(record) + "\n")
            self._file.flush()
        for listener in self.listeners:
            listener(record)
        return record

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def read_events(path: str | Path) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
