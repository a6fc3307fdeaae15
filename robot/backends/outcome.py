"""Pick success as a real robot senses it: from the tool's sensors, never from the simulator's truth.

:func:`read_pick` turns a :class:`~robot.backends.state.ToolState` into a :class:`PickOutcome`: a
gripper holds something when its fingers stopped wider than commanded (the width sensor); a cup holds
something while the vacuum holds (the seal sensor). Failures carry the ``summary.json`` failure key
(``slip`` for grasps, ``seal`` for suction) and a reason naming the reading.
"""

from __future__ import annotations

from dataclasses import dataclass

from robot.backends.state import ToolState


@dataclass(frozen=True)
class PickOutcome:
    """``held``: the sensors say the tool holds an object; ``failure``: None, ``slip`` or ``seal``."""

    held: bool
    failure: str | None
    reason: str
    finger_width_m: float = 0.0
    vacuum: float = 0.0


def read_pick(tool: ToolState) -> PickOutcome:
    """The pick outcome the tool's sensors report now (call after closing / after lifting)."""
    if tool.kind == "gripper":
        w = tool.finger_width_m
        if tool.gripping:
            return PickOutcome(True, None, f"fingers stopped at {w * 1000:.1f} mm (commanded {tool.commanded_width_m * 1000:.1f} mm): holding",
                               finger_width_m=w)
        return PickOutcome(False, "slip", f"fingers at {w * 1000:.1f} mm (commanded {tool.commanded_width_m * 1000:.1f} mm): nothing between them",
                           finger_width_m=w)
    if tool.sealed:
        return PickOutcome(True, None, f"vacuum {tool.vacuum:.2f}: sealed", vacuum=tool.vacuum)
    why = tool.detail or "no seal"
    return PickOutcome(False, "seal", f"vacuum {tool.vacuum:.2f}: {why}", vacuum=tool.vacuum)
