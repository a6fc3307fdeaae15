"""ExecutePush: the planned push (down onto the start, the stroke, the retreat), counted per object."""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from behaviors.base import Move, Script, ScriptLeaf, ToolCommand


def moved_most(before: dict[str, np.ndarray], after: dict[str, np.ndarray], names: set[str]) -> tuple[str | None, float]:
    """Of the objects ``names``, the one whose pose (world 4x4) moved farthest on the table plane from
    ``before`` to ``after``, and that distance [m]; (None, 0) when there is none."""
    moved = {n: float(np.linalg.norm(after[n][:2, 3] - before[n][:2, 3])) for n in before if n in names and n in after}
    if not moved:
        return None, 0.0
    obj = max(moved, key=moved.get)
    return obj, moved[obj]


class ExecutePush(ScriptLeaf):
    """Close the fingers (the gripper pushes with its fingertips), run the push, remember where the
    object should now be. A blocked push still counts as one of the object's pushes."""

    stage = "push"

    def compute(self) -> Script:
        m, p = self.mission, self.mission.push_action
        self._before = m.backend.object_poses()
        # Only what lies on the table can be what was pushed: not what an arm holds (a carry to the bin
        # in the background moves too), lies in a bin, or is falling beside the table.
        self._on_table = set(self._before) - set(m.removed_objects())
        steps = []
        if m.tools[p.arm].kind == "gripper":
            steps.append(ToolCommand(p.arm, lambda: m.backend.close_gripper(p.arm, 0.0), label="close", timeout_s=2.0))
        for k, traj in enumerate(p.trajectories):
            steps.append(Move([traj], label=("down", "stroke", "retreat")[min(k, 2)]))
        return Script(steps)

    def _count(self, ok: bool, reason: str = "") -> Status:
        m, p = self.mission, self.mission.push_action
        prop = p.proposal
        p.tracked.pushes += 1
        m.tracker.expect_moved(p.tracked, np.asarray(prop.direction, float)[:2] * prop.stroke)
        m.pushes += 1
        m.note(pushes=m.pushes)
        obj, moved_m = moved_most(self._before, m.backend.object_poses(), self._on_table)
        x1, y1, x2, y2 = prop.world
        m.log.emit("push", arm=p.arm, object=obj, start=[x1, y1], end=[x2, y2], moved_m=round(moved_m, 4),
                   instance=p.instance, target_arm=prop.target_arm, ok=ok, reason=reason, pushes_of_object=p.tracked.pushes)
        return Status.SUCCESS

    def done(self, script) -> Status:
        return self._count(True)

    def failed(self, script, reason: str) -> Status:
        self.fail("push", reason)
        return self._count(False, reason)
