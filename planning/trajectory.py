"""A joint trajectory of one arm sampled at the control rate, and its ``trajectory.json`` form.

``trajectory.json`` (INTERFACES.md): ``{"arm", "joint_names", "dt", "t": [...], "q": [[...]],
"qd": [[...]], "qdd": [[...]], "planning_ms": {...}}``; extra optional fields may be added.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """Samples of one arm's 7 joints: ``t`` [s] (N), ``q`` [rad], ``qd`` [rad/s], ``qdd`` [rad/s^2] (N x 7)."""

    arm: str
    joint_names: tuple[str, ...]
    dt: float  # [s] sample period (1 / control rate)
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    planning_ms: dict = field(default_factory=dict)

    def __post_init__(self):
        n = len(self.t)
        for name in ("q", "qd", "qdd"):
            a = getattr(self, name)
            if a.shape != (n, len(self.joint_names)):
                raise ValueError(f"trajectory {name} has shape {a.shape}, expected {(n, len(self.joint_names))}")
        if n < 1:
            raise ValueError("a trajectory needs at least one sample")

    @property
    def duration(self) -> float:
        """[s]"""
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return len(self.t)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` at time ``t`` [s] by linear interpolation (held at the ends)."""
        if t <= self.t[0]:
            return self.q[0].copy(), np.zeros_like(self.q[0]) if len(self) == 1 else self.qd[0].copy()
        if t >= self.t[-1]:
            return self.q[-1].copy(), self.qd[-1].copy()
        i = int(np.searchsorted(self.t, t)) - 1
        a = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        return (1 - a) * self.q[i] + a * self.q[i + 1], (1 - a) * self.qd[i] + a * self.qd[i + 1]

    # -------------------------------------------------------------- files
    def to_json_dict(self) -> dict:
        return {
            "arm": self.arm,
            "joint_names": list(self.joint_names),
            "dt": self.dt,
            "t": np.round(self.t, 9).tolist(),
            "q": np.round(self.q, 9).tolist(),
            "qd": np.round(self.qd, 9).tolist(),
            "qdd": np.round(self.qdd, 9).tolist(),
            "planning_ms": self.planning_ms,
        }

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_json_dict()))
        return path

    @classmethod
    def from_json_dict(cls, d: dict) -> "Trajectory":
        missing = [k for k in ("arm", "joint_names", "dt", "t", "q", "qd", "qdd") if k not in d]
        if missing:
            raise ValueError(f"trajectory file is missing {', '.join(missing)}")
        return cls(
            arm=d["arm"],
            joint_names=tuple(d["joint_names"]),
            dt=float(d["dt"]),
            t=np.asarray(d["t"], dtype=float),
            q=np.asarray(d["q"], dtype=float),
            qd=np.asarray(d["qd"], dtype=float),
            qdd=np.asarray(d["qdd"], dtype=float),
            planning_ms=dict(d.get("planning_ms", {})),
        )

    @classmethod
    def load(cls, path: str | Path) -> "Trajectory":
        return cls.from_json_dict(json.loads(Path(path).read_text()))
