"""The real leaves of the mission tree, made for a :class:`~executive.mission.Mission` (or for none:
the tree then renders without a robot)."""

from __future__ import annotations

from py_trees.behaviour import Behaviour

from behaviors.perceive import MissionOver, Perceive, Propose, Retract
from behaviors.pick import Approach, Engage, Lift, Place, RecoverAttempt, Verify
from behaviors.push import ExecutePush
from behaviors.select import GiveUp, SelectPrehensile, SelectPush
from behaviors.tree import LEAF_NAMES

LEAF_CLASSES: dict[str, type] = {
    "Retract": Retract, "Perceive": Perceive, "MissionOver": MissionOver, "Propose": Propose,
    "SelectPrehensile": SelectPrehensile, "Approach": Approach, "Engage": Engage, "Lift": Lift, "Verify": Verify,
    "Place": Place, "RecoverAttempt": RecoverAttempt, "SelectPush": SelectPush, "ExecutePush": ExecutePush, "GiveUp": GiveUp,
}
assert set(LEAF_CLASSES) == set(LEAF_NAMES)


class MissionLeafFactory:
    def __init__(self, mission=None):
        self.mission = mission

    def make(self, name: str) -> Behaviour:
        return LEAF_CLASSES[name](name, self.mission)
