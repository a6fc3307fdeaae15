"""The result every retimer returns."""

from __future__ import annotations

from dataclasses import dataclass, field

from planning.trajectory import Trajectory


@dataclass(frozen=True)
class RetimeResult:
    """A timed trajectory (or why there is none).

    ``duration_planned`` [s] is the continuous duration of the accepted timing (for TOPPRA: its
    time-optimal duration at ``limit_scale`` times the limits), ``trajectory`` its samples at the
    control rate; ``time_s`` [s] the wall time spent, ``attempts`` how many timings were tried;
    ``off_polyline`` marks the samples that left the given polyline (TOPPRA's rounded corners: only
    those need another collision check). Ruckig through rest stays on the polyline.
    """

    success: bool
    trajectory: Trajectory | None = field(repr=False)
    duration_planned: float = 0.0
    limit_scale: float = 1.0
    reason: str = ""
    time_s: float = 0.0
    attempts: int = 1
    path: object | None = field(default=None, repr=False)
    #: (N,) per sample: off the given polyline (on a rounded corner); None: every sample is on it
    off_polyline: object | None = field(default=None, repr=False)
