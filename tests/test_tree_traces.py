"""Tick traces of the mission tree with scripted leaves (as py_trees' own tests write them down).

Each trace lists, per tick, the leaves visited with their status: S success, F failure, R running.
"""

import py_trees
import pytest
from py_trees.common import Status

from behaviors.tree import LEAF_NAMES, create_mission_tree

S, F, R = Status.SUCCESS, Status.FAILURE, Status.RUNNING
CODE = {S: "S", F: "F", R: "R"}


class Scripted(py_trees.behaviour.Behaviour):
    """A leaf that returns the next status of its script on each tick (the last one repeats)."""

    def __init__(self, name, script, world):
        super().__init__(name)
        self.script = list(script)
        self.world = world

    def update(self):
        status = self.script.pop(0) if len(self.script) > 1 else self.script[0]
        if callable(status):
            status = status(self.world)
        self.world.setdefault("calls", []).append(self.name)
        return status


class Leaves:
    def __init__(self, scripts, world=None):
        self.scripts, self.world = scripts, world if world is not None else {}

    def make(self, name):
        return Scripted(name, self.scripts.get(name, [S]), self.world)




def run_ticks(root, ticks):
    """Tick ``ticks`` times; per tick, the leaves that were ticked, in order, with their status."""
    lines = []
    for _ in range(ticks):
        ticked = []
        for node in root.tick():
            if node.name in LEAF_NAMES:
                ticked.append(f"{node.name}:{CODE[node.status]}")
        lines.append(" ".join(ticked) + f" -> {CODE[root.status]}")
    return lines


def test_select_falls_back_to_push():
    root = create_mission_tree(Leaves({"MissionOver": [F], "SelectPrehensile": [F], "ExecutePush": [R, S]}))
    assert run_ticks(root, 2) == [
        # 1. nothing reachable to pick: push instead; the push is under way
        "Retract:S Perceive:S MissionOver:F Propose:S SelectPrehensile:F SelectPush:S ExecutePush:R -> R",
        # 2. the push ends; the cycle succeeds (the next tick re-perceives)
        "ExecutePush:S -> S",
    ]


def test_push_limit_reached_gives_up_the_object():
    root = create_mission_tree(Leaves({"MissionOver": [F], "SelectPrehensile": [F], "SelectPush": [F]}))
    assert run_ticks(root, 1) == [
        "Retract:S Perceive:S MissionOver:F Propose:S SelectPrehensile:F SelectPush:F GiveUp:S -> S",
    ]


def test_failed_attempt_recovers_without_pushing():
    root = create_mission_tree(Leaves({"MissionOver": [F], "Verify": [F], "Approach": [R, S]}))
    assert run_ticks(root, 2) == [
        "Retract:S Perceive:S MissionOver:F Propose:S SelectPrehensile:S Approach:R -> R",
        # the grasp slipped: recover (release, back off); the push branch is not tried
        "Approach:S Engage:S Lift:S Verify:F RecoverAttempt:S -> S",
    ]


def test_successful_pick_places_the_object():
    root = create_mission_tree(Leaves({"MissionOver": [F]}))
    assert run_ticks(root, 1) == [
        "Retract:S Perceive:S MissionOver:F Propose:S SelectPrehensile:S Approach:S Engage:S Lift:S Verify:S Place:S -> S",
    ]


def test_attempt_budget_ends_the_mission():
    budget = 2
    world = {"attempts": 0, "done": False}

    def verify(w):
        w["attempts"] += 1
        return S

    def over(w):
        if w["attempts"] >= budget:
            w["done"] = True
            return S
        return F

    root = create_mission_tree(Leaves({"MissionOver": [over], "Verify": [verify]}, world))
    lines = []
    while not world["done"]:
        lines += run_ticks(root, 1)
        assert len(lines) < 10
    assert lines == [
        "Retract:S Perceive:S MissionOver:F Propose:S SelectPrehensile:S Approach:S Engage:S Lift:S Verify:S Place:S -> S",
        "Retract:S Perceive:S MissionOver:F Propose:S SelectPrehensile:S Approach:S Engage:S Lift:S Verify:S Place:S -> S",
        # 3. two attempts made: the budget is spent, the mission is over
        "Retract:S Perceive:S MissionOver:S -> S",
    ]


def test_methods_without_push_have_no_push_branch():
    root = create_mission_tree(Leaves({"MissionOver": [F], "SelectPrehensile": [F]}), push=False)
    assert "SelectPush" not in [n.name for n in root.iterate()]
    assert run_ticks(root, 1) == ["Retract:S Perceive:S MissionOver:F Propose:S SelectPrehensile:F GiveUp:S -> S"]


def test_leaf_factory_must_name_leaves_right():
    class Wrong:
        def make(self, name):
            return py_trees.behaviours.Success(name="Oops")

    with pytest.raises(ValueError, match="made 'Oops' for 'Retract'"):
        create_mission_tree(Wrong())


def test_script_check_step_fails_the_script_with_its_reason():
    """A Check between robot steps (Place reads the tool sensors over the bin before releasing): an
    empty verdict lets the script go on, any other text fails it with that reason."""
    from types import SimpleNamespace

    from behaviors.base import Check, Script, ScriptRunner

    calls = []
    ok = ScriptRunner(SimpleNamespace(backend=None, background={}, off_plan=set()), Script([Check(lambda: calls.append(1) or "", label="a"),
                                                            Check(lambda: calls.append(2) or "", label="b")]))
    assert ok.advance() is Status.SUCCESS and calls == [1, 2]
    bad = ScriptRunner(SimpleNamespace(backend=None, background={}, off_plan=set()), Script([Check(lambda: "slip: dropped on the way", label="over the bin"),
                                                             Check(lambda: calls.append(3) or "", label="never")]))
    assert bad.advance() is Status.FAILURE
    assert bad.reason == "over the bin: slip: dropped on the way" and 3 not in calls


def test_tracker_revives_given_up_objects_by_reason():
    """Once nothing else is left: objects given up for lack of an action come back up to
    ``max_revivals`` times, those given up after failed attempts once, those out of pushes never."""
    import numpy as np

    from executive.tracking import ObjectTracker

    tracker = ObjectTracker(0.04)
    objs = tracker.update({0: np.array([0.3, 0.0, 0.02]), 1: np.array([0.4, 0.2, 0.02]), 2: np.array([0.4, -0.2, 0.02])})
    reasons = {0: "no_action", 1: "failures", 2: "push_limit"}
    revived = []
    for _ in range(3):
        for i, why in reasons.items():
            if not objs[i].given_up:
                tracker.give_up(objs[i], why)
        revived.append(sorted(next(k for k, o in objs.items() if o is r) for r in tracker.revive(2)))
    assert revived == [[0, 1], [0], []]
