"""What the mission's leaves share: a handle on the mission, compute jobs, and scripted robot motions.

- :class:`MissionLeaf`: a py_trees leaf holding the :class:`~executive.mission.Mission` it serves (None
  is allowed, so the tree renders without a robot).
- :class:`JobLeaf`: ``compute()`` runs as the mission's compute job (never in ``update()``);
  ``finish(result)`` turns its result into a status.
- :class:`ScriptLeaf`: a JobLeaf whose result is a :class:`Script` of robot steps (move, tool command,
  wait, let go, or several of those at once) that ``update()`` advances without blocking while the backend
  moves the arms.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import py_trees
from py_trees.common import Status

from planning.trajectory import Trajectory
from robot.backends.state import MotionPhase


class MissionLeaf(py_trees.behaviour.Behaviour):
    def __init__(self, name: str, mission=None):
        super().__init__(name)
        self.mission = mission

    def fail(self, stage: str, reason: str, **fields) -> Status:
        """Log a ``failure`` event and return FAILURE."""
        self.feedback_message = f"{stage}: {reason}"
        self.mission.log.emit("failure", stage=stage, reason=reason, leaf=self.name, **fields)
        self.mission.note(last_failure=f"{stage}: {reason}")
        return Status.FAILURE


class JobLeaf(MissionLeaf):
    """Runs :meth:`compute` as a compute job; RUNNING until it is done, then :meth:`finish`.
    ``job_stage`` is the mission stage its time is booked to."""

    job_stage = "planning"

    def initialise(self) -> None:
        self._future = self.mission.submit(self.compute, self.job_stage)

    def update(self) -> Status:
        if not self._future.done():
            return Status.RUNNING
        return self.finish(self._future.result())

    def compute(self):  # pragma: no cover - every job leaf overrides it
        raise NotImplementedError

    def finish(self, result) -> Status:  # pragma: no cover
        raise NotImplementedError


# ------------------------------------------------------------------------------------------------
# Scripts of robot steps
# ------------------------------------------------------------------------------------------------
@dataclass
class Move:
    """Start these trajectories (one per arm, together); done when every arm has stopped. ``watch()``,
    when given, is called at every poll while they run: a non-empty text stops the arms (a braked stop)
    and fails the script with that reason (e.g. the object fell out of the tool on the way).
    ``blocked_ok()``, when given, is asked when supervision stopped an arm because something was in
    the way: True lets the script go on, as if the move were done, once the arms have come to rest
    where they stopped, held there (``ArmBackend.hold_here``); its purpose is reached already (a
    carried object stopped by the pile in its bin, over the bin)."""

    trajectories: list[Trajectory]
    label: str = "move"
    watch: Callable[[], str] | None = None
    blocked_ok: Callable[[], bool] | None = None


@dataclass
class ToolCommand:
    """Call ``command()`` (a backend tool command); done when ``arm``'s tool is idle or after ``timeout_s``."""

    arm: str
    command: Callable[[], None]
    label: str = "tool"
    timeout_s: float = 3.0


@dataclass
class Wait:
    seconds: float
    label: str = "wait"


@dataclass
class LetGo:
    """``arm``'s tool has just let go of an object, which falls clear of it for ``seconds``: the script
    goes on at once, but no later step starts a motion of ``arm`` before then (the next cycle perceives
    meanwhile; the bins lie outside the camera's view)."""

    arm: str
    seconds: float
    label: str = "let go"


@dataclass
class Planned:
    """Plan a motion of ``arm`` when this step is reached (from the state then, once the arm is at
    rest), then follow it. ``plan()`` runs as a compute job and returns a Trajectory, or None (nothing
    to do; with ``required`` that fails the script). ``now``: ``plan()`` is called within the tick
    instead (no job, so also from a carry in the background; a plan that is mostly nothing to do, or
    a short straight line, which books its own wall time)."""

    arm: str
    plan: Callable[[], Trajectory | None]
    label: str = "planned move"
    required: bool = False
    now: bool = False


@dataclass
class Check:
    """Call ``test()`` when this step is reached: an empty string passes, any other text fails the
    script with that reason (a sensor reading between motions)."""

    test: Callable[[], str]
    label: str = "check"


@dataclass
class Together:
    """Start these steps (Move, ToolCommand, Wait) at the same moment; done when every one is done
    (a tool that works while the arm moves: the fingers opening on the way to a grasp). A failing
    Move fails the script; the other steps run on."""

    steps: list
    label: str = "together"

    def __post_init__(self):
        bad = [type(s).__name__ for s in self.steps if not isinstance(s, (Move, ToolCommand, Wait))]
        if bad:
            raise TypeError(f"Together runs Move, ToolCommand and Wait steps, not {', '.join(bad)}")


@dataclass
class Script:
    """Robot steps run in order; ``failure`` is (stage, reason) when planning the script failed."""

    steps: list = field(default_factory=list)
    failure: tuple[str, str] | None = None
    data: dict = field(default_factory=dict)


def step_trajectories(step) -> list[Trajectory]:
    """The trajectories a script step starts (a Move's, or those of the Moves in a Together)."""
    if isinstance(step, Move):
        return list(step.trajectories)
    if isinstance(step, Together):
        return [t for sub in step.steps if isinstance(sub, Move) for t in sub.trajectories]
    return []


def step_arms(step) -> list[str]:
    """The arms a script step moves or commands (none for waits and checks)."""
    if isinstance(step, Move):
        return [t.arm for t in step.trajectories]
    if isinstance(step, Together):
        return [a for sub in step.steps for a in step_arms(sub)]
    if isinstance(step, (Planned, ToolCommand)):
        return [step.arm]
    return []


class ScriptRunner:
    """Advances a :class:`Script` on a backend, one non-blocking call at a time.

    A step for an arm whose carry goes on in the background (``Mission.background``) waits until that
    is over; a motion of another arm starts alongside it only when the two never meet on the way
    (``Mission.clear_of_background``), else it waits too. ``background``: this runner is such a carry
    (it waits for nothing but its own steps)."""

    def __init__(self, mission, script: Script, background: bool = False):
        self.mission, self.script = mission, script
        self.background = background
        self.index = 0
        self._started = False
        self.step_t0 = 0.0  # [s] sim time the current step started
        self._cleared: set[int] = set()  # steps cleared to start alongside the background carries, by id(step)
        self._t_end: dict[int, float] = {}  # [s] a ToolCommand's timeout / a Wait's end, by id(step)
        self._finished: set[int] = set()  # steps of a Together that are done, by id(step)
        self._job = None  # a Planned step's planning job
        self._move = None  # a Planned step's trajectory
        self._checked = ""  # a Check step's verdict
        self._stopped_at: dict[int, float] = {}  # [s] when a Move that goes on after a block stopped, by id(step)
        self.reason = ""

    def _start(self, step) -> None:
        b = self.mission.backend
        if isinstance(step, Move):
            self.step_t0 = b.time_s
            for traj in step.trajectories:
                b.start(traj)
        elif isinstance(step, ToolCommand):
            step.command()
            self._t_end[id(step)] = b.time_s + step.timeout_s
        elif isinstance(step, Wait):
            self._t_end[id(step)] = self.mission.wait_sim(step.seconds)
        elif isinstance(step, Together):
            self._finished.clear()
            for sub in step.steps:
                self._start(sub)
        elif isinstance(step, Planned):
            self._job = None
            self._move = None
        elif isinstance(step, Check):
            self._checked = step.test()
        elif isinstance(step, LetGo):
            self.mission.hold_arm(step.arm, step.seconds)

    def _behind_background(self, step) -> bool:
        """Whether ``step`` waits for a carry going on in the background: one of its own arm, or one of
        another arm that its motion could meet; the runner is asked to let that carry go on."""
        m = self.mission
        if self.background or not m.background:
            return False
        arms = step_arms(step)
        for arm in arms:
            if arm in m.background:
                m.await_background(arm)
                return True
        if id(step) in self._cleared:
            return False
        for traj in step_trajectories(step):
            for other in list(m.background):
                if not m.clear_of_background(traj, other):
                    m.await_background(other)
                    return True
        self._cleared.add(id(step))
        return False

    def _start_gap(self, step) -> str:
        """Why a motion of ``step`` cannot start where its arm is: a carry in the background that failed
        ended elsewhere than the motion was planned from (``Mission.off_plan``); empty when it can."""
        m = self.mission
        if not m.off_plan:
            return ""
        b, tol = m.backend, m.cfg.control.tracking.start_tolerance_rad
        for traj in (t for t in step_trajectories(step) if t.arm in m.off_plan):
            gap = float(np.max(np.abs(np.asarray(traj.q[0], float) - b.q(traj.arm))))
            if gap > tol:
                return f"the {traj.arm} arm is {gap:.3f} rad from where this motion was planned to start"
        return ""

    def _arm_moving(self, step) -> bool:
        """Whether ``step`` would start a motion of an arm whose last motion is not over yet: one that a
        carry in the background was stopping (its watch saw the object slip) when that carry failed and
        handed the arm back. The step waits for it to come to rest."""
        b = self.mission.backend
        return any(b.motion(t.arm).busy for t in step_trajectories(step))

    def _held(self, step) -> bool:
        """Whether ``step`` would start a motion of an arm that must stay still for now (:class:`LetGo`);
        the runner is asked to let that time pass."""
        if isinstance(step, (Move, Together)):
            arms = [t.arm for t in step_trajectories(step)]
        elif isinstance(step, Planned):
            arms = [step.arm]
        else:
            return False
        m = self.mission
        until = max((m.arm_still_until[a] for a in arms), default=0.0)
        if m.backend.time_s >= until - 1e-9:
            return False
        m.wait_sim(until - m.backend.time_s)
        return True

    def _done(self, step) -> tuple[bool, str]:
        b = self.mission.backend
        if isinstance(step, Move):
            return self._move_done(step)
        if isinstance(step, ToolCommand):
            return (not b.tool(step.arm).busy) or b.time_s >= self._t_end[id(step)] - 1e-9, ""
        if isinstance(step, Together):
            for sub in step.steps:
                if id(sub) in self._finished:
                    continue
                done, why = self._done(sub)
                if why:
                    return True, f"{sub.label}: {why}"
                if done:
                    self._finished.add(id(sub))
            return len(self._finished) == len(step.steps), ""
        if isinstance(step, Check):
            return True, self._checked
        if isinstance(step, LetGo):
            return True, ""
        if isinstance(step, Planned):
            if self._move is not None:
                return self._moved([self._move])
            if step.now:
                if b.motion(step.arm).busy:
                    return False, ""
                traj = step.plan()
            else:
                if self._job is None:
                    if b.motion(step.arm).busy:
                        return False, ""
                    self._job = self.mission.submit(step.plan, "planning")
                    return False, ""
                if not self._job.done():
                    return False, ""
                traj = self._job.result()
            if traj is None:
                return True, "no motion could be planned" if step.required else ""
            self._move = traj
            b.start(traj)
            return self._moved([traj])
        return b.time_s >= self._t_end[id(step)] - 1e-9, ""

    def _moved(self, trajectories) -> tuple[bool, str]:
        b = self.mission.backend
        status = [b.motion(t.arm) for t in trajectories]
        if any(s.busy for s in status):
            return False, ""
        bad = [s for s in status if not s.succeeded]
        for traj, s in zip(trajectories, status):
            if s.phase is MotionPhase.FAILED:
                self.mission.motion_blocked(traj, s)
        return True, "; ".join(f"{s.arm}: {s.phase.value} ({s.reason})" for s in bad)

    def _move_done(self, step: Move) -> tuple[bool, str]:
        b = self.mission.backend
        if id(step) not in self._stopped_at:
            done, why = self._moved(step.trajectories)
            if not done and step.watch is not None:
                why = step.watch()
                if why:
                    for traj in step.trajectories:
                        b.stop(traj.arm)
                    return True, why
            if not (done and why and step.blocked_ok is not None and self._all_blocked(step.trajectories) and step.blocked_ok()):
                return done, why
            self._stopped_at[id(step)] = b.time_s  # blocked, but it may go on from there
        if not self._still(step):
            return False, ""
        for traj in step.trajectories:
            b.hold_here(traj.arm)
        return True, ""

    def _still(self, step: Move) -> bool:
        """Whether the arms of a move that went on after a block have come to rest where supervision
        left them (backed off a little, perhaps still pressed against what stopped them): every joint
        slower than ``control.tracking.settle_speed_rad_s``, or ``settle_timeout_s`` after the block.
        What the script plans next starts from there."""
        b = self.mission.backend
        tol = b.cfg.control.tracking
        if b.time_s >= self._stopped_at[id(step)] + tol.settle_timeout_s - 1e-9:
            return True
        if all(np.max(np.abs(b.qd(t.arm))) < tol.settle_speed_rad_s for t in step.trajectories):
            return True
        self.mission.wait_sim(b.control_period_s)  # the world goes on meanwhile
        return False

    def _all_blocked(self, trajectories) -> bool:
        """Whether every arm of these finished trajectories that did not succeed was stopped by a contact."""
        bad = [s for s in (self.mission.backend.motion(t.arm) for t in trajectories) if not s.succeeded]
        return bool(bad) and all(s.blocked for s in bad)

    def move_elapsed(self, t_s: float) -> float | None:
        """[s] into the current step at sim time ``t_s`` when it is a Move under way; None otherwise."""
        if not self._started or self.index >= len(self.script.steps) or not isinstance(self.script.steps[self.index], Move):
            return None
        return t_s - self.step_t0

    def advance(self) -> Status:
        """Start or poll the current step; SUCCESS when all are done, FAILURE when a motion failed."""
        steps = self.script.steps
        while self.index < len(steps):
            step = steps[self.index]
            if not self._started:
                # (A step held for its own arm's let-go is tested against the carries when it can start.)
                if self._held(step) or self._behind_background(step) or self._arm_moving(step):
                    return Status.RUNNING
                gap = self._start_gap(step)
                if gap:
                    self.reason = f"{step.label}: {gap}"
                    return Status.FAILURE
                self._start(step)
                self._started = True
            done, why = self._done(step)
            if not done:
                return Status.RUNNING
            if why:
                self.reason = f"{step.label}: {why}"
                return Status.FAILURE
            self.index += 1
            self._started = False
        return Status.SUCCESS


@dataclass
class Background:
    """What is left of one arm's script (a carry to its bin that has left the camera's view for good),
    going on while the tree moves on: the mission advances ``runner`` after every tick and calls
    ``on_done(succeeded, reason)`` when it ends. ``attached``: the object the arm carries (for the
    test against the other arm's motions); ``attempt_open()``: whether the attempt it finishes is still
    to be logged (it counts against the budget meanwhile). ``in_view_until_s`` [s]: the sim time until
    which the arm may still show in the camera's view (a carry handed over at its start, with
    ``mission.pick_overlap``; from then on its way keeps out of it); ``instance``: the instance id (of
    the latest capture) of the object it carries, None when it carries nothing."""

    arm: str
    runner: ScriptRunner
    on_done: Callable[[bool, str], None]
    attached: object = None
    attempt_open: Callable[[], bool] = lambda: False
    in_view_until_s: float = 0.0
    instance: int | None = None
    planned_end_q: np.ndarray | None = None  # [rad] where its moves ended as planned when it was handed over

    def _moves_left(self) -> list[Trajectory]:
        r = self.runner
        steps = r.script.steps[r.index:]
        return [t for s in steps if isinstance(s, Move) for t in s.trajectories if t.arm == self.arm]

    def _into_moves(self, t_s: float) -> float:
        """[s] into the remaining moves at sim time ``t_s`` (counted from now when none is under way)."""
        elapsed = self.runner.move_elapsed(t_s)
        return elapsed if elapsed is not None else t_s - self.runner.mission.backend.time_s

    def q_at(self, t_s: float) -> np.ndarray:
        """[rad] the arm's 7 joints at sim time ``t_s`` as its remaining moves plan them (one after the
        other from the current one's start; at the last one's end after that)."""
        moves = self._moves_left()
        if not moves:
            return self.runner.mission.backend.q(self.arm)
        t = self._into_moves(t_s)
        for traj in moves:
            if t <= traj.duration:
                return traj.sample(traj.t[0] + max(t, 0.0))[0]
            t -= traj.duration
        return np.asarray(moves[-1].q[-1], float).copy()

    def remaining_s(self, t_s: float) -> float:
        """[s] of its planned motion left after sim time ``t_s``."""
        moves = self._moves_left()
        return max(0.0, sum(t.duration for t in moves) - self._into_moves(t_s)) if moves else 0.0

    def final_q(self) -> np.ndarray:
        """[rad] the arm's 7 joints where its remaining moves end."""
        moves = self._moves_left()
        return np.asarray(moves[-1].q[-1], float).copy() if moves else self.runner.mission.backend.q(self.arm)


#: [s] a motion's path is tested for the camera's view this often (back from its end) to find where the
#: rest of it can go on in the background
HANDOFF_STEP_S = 0.15


def handoff_point(mission, arm: str, moves: list[Trajectory], attached=None) -> tuple[int, float] | None:
    """Where a script of ``moves`` (its first steps, one after the other, all of ``arm``) can go on in
    the background: (index of the move, [s] into it) from which on the arm, with ``attached`` (the
    object it holds, or None), stays out of the camera's view of the table volume to the end of the
    last move (checked every :data:`HANDOFF_STEP_S` back from there); None when the end itself is in
    view."""
    samples = [(k, float(t)) for k, traj in enumerate(moves)
               for t in np.append(np.arange(0.0, traj.duration, HANDOFF_STEP_S), traj.duration)]
    out = None
    for k, t in reversed(samples):
        traj = moves[k]
        if mission.arm_in_view(arm, q_arm=traj.sample(traj.t[0] + t)[0], attached=attached):
            break
        out = (k, t)
    return out


class ScriptLeaf(JobLeaf):
    """Plans a :class:`Script` in :meth:`compute`, then runs it; :meth:`done` / :meth:`failed` are the
    hooks for what the leaf logs and returns."""

    stage = "execute"

    def initialise(self) -> None:
        super().initialise()
        self._runner: ScriptRunner | None = None

    def update(self) -> Status:
        if self._runner is None:
            if not self._future.done():
                return Status.RUNNING
            script = self._future.result()
            if script.failure is not None:
                return self.plan_failed(script, *script.failure)
            self._runner = ScriptRunner(self.mission, script)
        status = self._runner.advance()
        if status is Status.RUNNING:
            return status
        if status is Status.SUCCESS:
            return self.done(self._runner.script)
        return self.failed(self._runner.script, self._runner.reason)

    def handoff_due(self, status: Status) -> bool:
        """Whether the script, still running (``status``), has got to the point its ``data["handoff"]``
        names (see :func:`handoff_point`; None or absent: it never goes on in the background)."""
        r = self._runner
        handoff = r.script.data.get("handoff") if r is not None else None
        if status is not Status.RUNNING or handoff is None:
            return False
        k, t = handoff
        elapsed = r.move_elapsed(self.mission.backend.time_s)
        return r.index > k or (r.index == k and elapsed is not None and elapsed >= t - 1e-9)

    def to_background(self, arm: str, on_done: Callable[[bool, str], None], **kw) -> Status:
        """Hand the rest of the script (``arm``'s) to the background (:class:`Background`, with ``kw``):
        the mission advances it from now on and calls ``on_done``; the leaf succeeds."""
        self._runner.background = True
        self.mission.run_in_background(Background(arm, self._runner, on_done, **kw))
        return Status.SUCCESS

    def plan_failed(self, script: Script, stage: str, reason: str) -> Status:
        return self.fail(stage, reason)

    def done(self, script: Script) -> Status:
        return Status.SUCCESS

    def failed(self, script: Script, reason: str) -> Status:
        return self.fail(self.stage, reason)
