"""The clearing-mission tree, as a factory over its leaves.

::

    Mission (sequence)
    ├── Retract            arms home, out of the camera's view
    ├── Perceive           depth -> cloud -> instances        (blackboard: capture)
    └── Decide (selector)
        ├── MissionOver    table clear / attempt budget spent / only given-up objects left
        └── Work (sequence)
            ├── Propose    grasp / suction / push proposals (blackboard: proposals)
            └── Act (selector)
                ├── Prehensile (sequence)
                │   ├── SelectPrehensile   rank, reachability, IK + plan; next candidate, other arm/tool
                │   └── Attempt (selector)
                │       ├── Pick (sequence): Approach, Engage, Lift, Verify, Place
                │       └── RecoverAttempt  release, back off, log the failure
                ├── PushToReach (sequence): SelectPush, ExecutePush   (at most 2 pushes per object)
                └── GiveUp       nothing can serve the wanted object: give it up

The runner ticks the root until ``MissionOver`` has set ``/mission/done``. Each leaf is made by a
:class:`MissionLeaves` factory, so the real leaves (``behaviors.leaves``) and scripted ones (tests)
build the same tree.
"""

from __future__ import annotations

from typing import Protocol

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.composites import Selector, Sequence

#: Leaf names, in the order the tree holds them (``pgs tick --until NAME`` takes these).
LEAF_NAMES = (
    "Retract", "Perceive", "MissionOver", "Propose", "SelectPrehensile", "Approach", "Engage", "Lift",
    "Verify", "Place", "RecoverAttempt", "SelectPush", "ExecutePush", "GiveUp",
)


class MissionLeaves(Protocol):
    """Makes each leaf of the mission tree; ``name`` is one of :data:`LEAF_NAMES`."""

    def make(self, name: str) -> Behaviour: ...


def create_mission_tree(leaves: MissionLeaves, push: bool = True) -> Behaviour:
    """The mission tree. ``push=False`` (methods without push) leaves out the PushToReach branch."""
    leaf = {name: leaves.make(name) for name in LEAF_NAMES}
    for name, behaviour in leaf.items():
        if behaviour.name != name:
            raise ValueError(f"leaf factory made {behaviour.name!r} for {name!r}")
    pick = Sequence("Pick", memory=True, children=[leaf["Approach"], leaf["Engage"], leaf["Lift"], leaf["Verify"], leaf["Place"]])
    attempt = Selector("Attempt", memory=True, children=[pick, leaf["RecoverAttempt"]])
    prehensile = Sequence("Prehensile", memory=True, children=[leaf["SelectPrehensile"], attempt])
    act_children: list[Behaviour] = [prehensile]
    if push:
        act_children.append(Sequence("PushToReach", memory=True, children=[leaf["SelectPush"], leaf["ExecutePush"]]))
    act_children.append(leaf["GiveUp"])
    act = Selector("Act", memory=True, children=act_children)
    work = Sequence("Work", memory=True, children=[leaf["Propose"], act])
    decide = Selector("Decide", memory=True, children=[leaf["MissionOver"], work])
    return Sequence("Mission", memory=True, children=[leaf["Retract"], leaf["Perceive"], decide])


def tree_names(root: Behaviour) -> list[str]:
    return [b.name for b in root.iterate()]


def status_tree(root: Behaviour, visited: dict | None = None, previously_visited: dict | None = None) -> str:
    """The tree as text with each node's last status (for ``pgs tick``); with ``visited`` (a
    SnapshotVisitor's), nodes not ticked this time are marked as such."""
    return py_trees.display.unicode_tree(root, show_status=True, visited=visited, previously_visited=previously_visited)
