"""Collision-free joint-space paths for one arm with OMPL (RRTConnect by default).

The state space is the arm's 7 joints within their limits; a state is valid when the
:class:`~planning.collision_world.ArmChecker` accepts it, and a motion is checked as a whole by a
Python ``MotionValidator`` that tests the straight joint segment at ``planning.planner.resolution``
(max over joints), coarse to fine. Before OMPL is called the direct segment start -> goal is tried
(most transit motions over a table are free). The path found is shortened by OMPL's path simplifier
(vertex reduction, then up to ``simplify_rounds`` rounds of shortcuts).

The same seed gives the same path on one machine under any load: OMPL draws from a process-wide seed generator,
which :func:`_seed_ompl` re-seeds before each plan, and the budgets that decide are counts (planner
iterations ``max_iterations``, shortcut rounds), not wall time. ``time_budget_s`` and
``simplify_time_s`` are ceilings only, far above what the counts take; a plan a ceiling cut says so.
Another CPU's floating-point results differ in the last bits, and paths may differ with them.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from executive.config import PlannerConfig
from planning.collision_world import ArmChecker

#: The planners of ``planning.planner.name`` (OMPL geometric planners).
PLANNERS = ("RRTConnect", "RRT", "RRTstar", "PRM", "KPIECE1", "BKPIECE1", "LBKPIECE1", "BITstar")

ou.setLogLevel(ou.LOG_WARN)


class PathStatus(enum.Enum):
    SUCCESS = "success"
    START_INVALID = "start_invalid"
    GOAL_INVALID = "goal_invalid"
    NO_PATH = "no_path"


@dataclass(frozen=True)
class PathResult:
    """A joint path (``waypoints``: M x 7 [rad], start and goal included, straight segments between them)."""

    status: PathStatus
    waypoints: np.ndarray | None = field(repr=False)
    reason: str = ""
    planning_s: float = 0.0  # [s] OMPL (0 when the direct segment was free)
    simplify_s: float = 0.0  # [s]
    direct: bool = False  # the straight segment start -> goal was free
    checks: int = 0  # states checked for collision
    iterations: int = 0  # planner iterations (0 when the direct segment was free)
    ceiling: bool = False  # a wall-time ceiling, not a count, ended planning or shortening (machine-dependent)

    @property
    def success(self) -> bool:
        return self.status is PathStatus.SUCCESS


def _seed_ompl(seed: int) -> None:
    """Re-seed OMPL's seed generator (it logs an error when sampling already started; harmless here)."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    ou.setLogLevel(level)


class _IterationBudget:
    """An OMPL termination condition that is true after ``limit`` evaluations: planners evaluate their
    condition once per iteration, so this is an iteration budget (OMPL's ``IterationTerminationCondition``,
    which the Python bindings do not expose)."""

    def __init__(self, limit: int):
        self.limit, self.calls = int(limit), 0

    def __call__(self) -> bool:
        self.calls += 1
        return self.calls > self.limit

    @property
    def spent(self) -> bool:
        return self.calls > self.limit


class _SegmentValidator(ob.MotionValidator):
    """Checks an OMPL motion as one straight joint segment (one Python call per edge)."""

    def __init__(self, si, planner: "JointPlanner", q_base: np.ndarray):
        super().__init__(si)
        self.planner, self.q_base = planner, q_base

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
        p = self.planner
        return p.checker.segment_valid(self.q_base, p.to_array(s1), p.to_array(s2), p.settings.resolution)


class JointPlanner:
    """Plans one arm's joint path in a collision world; everything else stays at ``q_base``."""

    def __init__(self, checker: ArmChecker, settings: PlannerConfig):
        if settings.name not in PLANNERS:
            raise ValueError(f"unknown planner {settings.name!r} (valid: {', '.join(PLANNERS)})")
        self.checker, self.settings = checker, settings
        lim = checker.robot.limits(checker.arm)
        self.lower, self.upper = lim.lower, lim.upper

    @staticmethod
    def to_array(state) -> np.ndarray:
        return np.array([state[0], state[1], state[2], state[3], state[4], state[5], state[6]])

    def plan(self, q_base: np.ndarray, q_start: np.ndarray, q_goal: np.ndarray, seed: int = 0,
             max_iterations: int | None = None) -> PathResult:
        """A path from ``q_start`` to ``q_goal`` (arm joints [rad]); ``q_base`` is the full configuration of
        the rest. ``max_iterations`` overrides ``planning.planner.max_iterations``."""
        if max_iterations is not None and max_iterations < 1:
            raise ValueError(f"max_iterations must be at least 1, got {max_iterations}")  # a bug in the caller
        s = self.settings
        checker = self.checker
        q_base = np.array(q_base, dtype=float)
        q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
        checks0 = checker.checks
        if not checker.arm_state_valid(q_base, q_start):
            hits = self._hits(q_base, q_start)
            return PathResult(PathStatus.START_INVALID, None, f"start configuration in collision ({hits})", checks=checker.checks - checks0)
        if not checker.arm_state_valid(q_base, q_goal):
            hits = self._hits(q_base, q_goal)
            return PathResult(PathStatus.GOAL_INVALID, None, f"goal configuration in collision ({hits})", checks=checker.checks - checks0)
        if np.max(np.abs(q_goal - q_start)) < 1e-9:
            return PathResult(PathStatus.SUCCESS, np.vstack([q_start, q_goal]), direct=True, checks=checker.checks - checks0)
        if s.direct_first and checker.segment_valid(q_base, q_start, q_goal, s.resolution):
            return PathResult(PathStatus.SUCCESS, np.vstack([q_start, q_goal]), direct=True, checks=checker.checks - checks0)

        _seed_ompl(seed)
        space = ob.RealVectorStateSpace(7)
        bounds = ob.RealVectorBounds(7)
        for i in range(7):
            bounds.setLow(i, float(self.lower[i]))
            bounds.setHigh(i, float(self.upper[i]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        q = q_base.copy()
        idx = checker.q_idx
        to_array = self.to_array

        def valid(state) -> bool:
            q[idx] = to_array(state)
            return checker.is_valid(q)

        si.setStateValidityChecker(valid)
        validator = _SegmentValidator(si, self, q_base)
        si.setMotionValidator(validator)
        si.setup()
        start, goal = si.allocState(), si.allocState()
        for i in range(7):
            start[i], goal[i] = float(q_start[i]), float(q_goal[i])
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(start, goal)
        planner = getattr(og, s.name)(si)
        if s.range > 0 and hasattr(planner, "setRange"):
            planner.setRange(s.range)
        planner.setProblemDefinition(pdef)
        planner.setup()
        t0 = time.perf_counter()
        budget = _IterationBudget(s.max_iterations if max_iterations is None else max_iterations)
        ptc = ob.plannerOrTerminationCondition(ob.PlannerTerminationCondition(budget),
                                               ob.timedPlannerTerminationCondition(s.time_budget_s))
        status = planner.solve(ptc)
        planning_s = time.perf_counter() - t0
        iterations = min(budget.calls, budget.limit)
        if not pdef.hasExactSolution():
            if budget.spent:
                why = f"{s.name} found no path in {budget.limit} iterations ({planning_s:.2f} s)"
            else:
                why = f"{s.name} found no path within its {s.time_budget_s:.2f} s ceiling ({iterations} iterations; {status})"
            return PathResult(PathStatus.NO_PATH, None, why, planning_s, checks=checker.checks - checks0,
                              iterations=iterations, ceiling=not budget.spent)
        path = pdef.getSolutionPath()
        t1 = time.perf_counter()
        cut = self._simplify(si, path, s.simplify_rounds, t1 + s.simplify_time_s)
        simplify_s = time.perf_counter() - t1
        waypoints = np.array([to_array(st) for st in path.getStates()])
        waypoints[0], waypoints[-1] = q_start, q_goal
        return PathResult(PathStatus.SUCCESS, waypoints, "", planning_s, simplify_s, checks=checker.checks - checks0,
                          iterations=iterations, ceiling=cut)

    @staticmethod
    def _simplify(si, path, rounds: int, deadline: float) -> bool:
        """Shorten ``path`` in place: vertex reduction, then up to ``rounds`` rounds of shortcuts and
        reduction while they change it. Returns whether the wall-time ``deadline`` cut it short."""
        ps = og.PathSimplifier(si)
        ps.reduceVertices(path)
        ps.collapseCloseVertices(path)
        for _ in range(rounds):
            if time.perf_counter() > deadline:
                return True
            changed = ps.partialShortcutPath(path)
            changed |= ps.reduceVertices(path)
            if not changed:
                break
        return False

    def _hits(self, q_base: np.ndarray, q_arm: np.ndarray) -> str:
        q = np.array(q_base, dtype=float)
        q[self.checker.q_idx] = q_arm
        hits = self.checker.collisions(q)
        return ", ".join(f"{a}-{b}" for a, b in hits[:3]) or "broad phase only"
