"""The Pick sequence: Approach, Engage, Lift, Verify, Place; and RecoverAttempt when any of it fails.

An attempt (the paper's prehensile attempt) begins when the approach starts; it is logged once, as an
``attempt`` event: a success by Place when the tool sensors still hold the object over the bin (a pick
that drops the object on the way is no success), a failure by Verify (nothing held after the lift) or
by RecoverAttempt (a failure anywhere else in the sequence, a drop in transit included). The object the
simulator says the tool holds is logged for scoring only.
"""

from __future__ import annotations

import time

import numpy as np
from py_trees.common import Status

from behaviors.base import (Check, LetGo, MissionLeaf, Move, Planned, Script, ScriptLeaf, Together, ToolCommand, Wait,
                            handoff_point)
from behaviors.select import SHORT_LIFT_FRACTION, preopen_width, tool_over_bin
from planning.collision_world import AllowedRegion
from planning.motion import PlanRequest
from robot.backends.outcome import read_pick
from robot.transforms import make_T, rpy_to_matrix

#: [s] vacuum build-up after the valve opens
SUCTION_SETTLE_S = 0.1
#: [0, 1] a vacuum reading at most this after engaging: none built
NO_VACUUM = 0.01
#: [m] the tool within this of its planned pose after the approach: it engaged where it was meant to
ENGAGED_POSE_TOLERANCE = 0.003
#: [m] the fingers are open (to the grasp's pre-opening) before the tool comes this much nearer than
#: the approach line's start to the grasp
FINGER_READY_DISTANCE = 0.03
#: [s] added to the fingers' travel time (their stall detection, a command's start)
FINGER_SLACK_S = 0.1
#: what an approach that found an object still between the fingers fails with
HAND_NOT_EMPTY = "hand not empty"
#: [rad] a carry's tilt limit is at least the tool's tilt after the lift plus this
TILT_SLACK_RAD = 0.05
#: [m] a held object's box clears the bin's walls by this (plus the collision padding) on the way in
CARRY_WALL_CLEARANCE = 0.01
#: [m] how far inside a bin's walls a held object's centre must be for a carry stopped by a contact to
#: let it go where it stopped (what stopped it is the pile in the bin)
BIN_DROP_MARGIN = 0.01
#: [m] a blocked arm backs out the way it came until its tool is this far away, through waypoints this
#: far apart [m], this fast [-, of the joint limits]
BACK_OUT_DISTANCE = 0.06
BACK_OUT_STEP = 0.01
BACK_OUT_SPEED = 0.3
#: [rad] a blocked arm that the contact pushed at most this far off its path (any joint) still backs
#: out along it (its first waypoint is where it is)
BACK_OUT_MAX_GAP = 0.15


def log_attempt(mission, action, success: bool, **fields) -> None:
    if action.logged:
        return
    action.logged = True
    mission.attempts += 1
    mission.successes += int(success)
    held = mission.backend.held_object(action.arm)
    mission.log.emit("attempt", action=action.kind, arm=action.arm, success=success, object=held,
                     instance=action.instance, score=round(action.score, 4), after_push=action.after_push, **fields)
    mission.note(attempts=mission.attempts, successes=mission.successes)


def carry_limits(m, a) -> dict:
    """The :class:`PlanRequest` limits of a motion holding the object of pick action ``a``:
    ``mission.carry_speed`` of the acceleration and jerk limits, ``mission.carry_velocity`` of the
    velocity limits, per ``a.kind``; a grasp whose pads hold the object by less than
    ``mission.shallow_grip.depth_m`` at most ``mission.shallow_grip``'s fractions."""
    cfg = m.cfg.mission
    speed, velocity = getattr(cfg.carry_speed, a.kind), getattr(cfg.carry_velocity, a.kind)
    if a.kind == "grasp" and a.grip_depth_m < cfg.shallow_grip.depth_m:
        speed, velocity = min(speed, cfg.shallow_grip.speed), min(velocity, cfg.shallow_grip.velocity)
    return {"speed": speed, "velocity": velocity}


class Approach(ScriptLeaf):
    """Follow the planned approach; with the gripper, the fingers open a little wider than the grasp
    on the way. They go there before the arm moves when they would have to close in (the approach
    is checked with them at the grasp's opening, which they must never exceed) or could not be open
    before the tool nears the grasp."""

    stage = "approach"

    def compute(self) -> Script:
        m, a = self.mission, self.mission.action
        move = Move([a.approach], label="approach")
        if a.kind != "grasp":
            return Script([move])
        width = preopen_width(m, a.arm, a.width)
        open_ = ToolCommand(a.arm, lambda: m.backend.open_gripper(a.arm, width), label="open", timeout_s=2.0)
        now = m.backend.tool(a.arm).finger_width_m
        speed = 2.0 * m.tools[a.arm].finger_velocity  # [m/s] of the gap
        travel_s = abs(width - now) / speed if speed > 0 else np.inf
        # The approach was checked with the fingers at ``width``: on the way they may be narrower than that
        # (opening), never wider (closing in first, where the arm is).
        # (With the arm's last carry still going on in the background the fingers are yet to let go:
        # they open where the arm is, once that is over.)
        if a.arm not in m.background and width >= now and travel_s + FINGER_SLACK_S <= self._time_to_near(m.q_full()):
            return Script([Together([open_, move], label="open on the way")])
        return Script([open_, *self._hand_empty(width), move])

    def _hand_empty(self, width: float) -> list:
        """Steps after the fingers moved to ``width`` [m] where the arm is: when they closed in and
        stopped on something, the object of the last release is still between them (it came to rest
        on the pile in the bin, which the camera does not see, before it fell clear of the pads, or it
        is wedged across them). Carried along, it would be dropped on the table or knock the pile out
        of the bin. They open all the way there (the arm is over its bin after a place) and close in
        again, the arm still for ``mission.release_wait_s`` while the object falls; stopped again, the
        approach fails (RecoverAttempt opens them and backs off straight up, off the object)."""
        m, arm = self.mission, self.mission.action.arm
        freed = []  # the fingers opened to let go of what they held

        def free() -> None:
            tool = m.backend.tool(arm)
            if tool.gripping:
                freed.append(True)
                m.log.emit("hand_not_empty", arm=arm, finger_width_m=round(tool.finger_width_m, 4),
                           commanded_width_m=round(tool.commanded_width_m, 4), over_bin=tool_over_bin(m, arm))
                m.backend.open_gripper(arm, m.tools[arm].max_opening)

        def close_in() -> None:
            if freed:
                m.hold_arm(arm, m.cfg.mission.release_wait_s)
                m.backend.open_gripper(arm, width)

        def empty() -> str:
            tool = m.backend.tool(arm)
            if not tool.gripping:
                return ""
            return f"{HAND_NOT_EMPTY}: the fingers stopped at {tool.finger_width_m * 1000:.1f} mm closing to {width * 1000:.1f} mm"

        return [ToolCommand(arm, free, label="free the hand", timeout_s=2.0),
                ToolCommand(arm, close_in, label="close in", timeout_s=2.0), Check(empty, label="hand empty")]

    def _time_to_near(self, q: np.ndarray) -> float:
        """[s] into the approach when the tool comes within the approach line plus
        :data:`FINGER_READY_DISTANCE` of the grasp (the fingers must be open by then)."""
        m, a = self.mission, self.mission.action
        traj, frame, idx = a.approach, m.robot.tcp_frame(a.arm), m.robot.q_indices(a.arm)
        reach = m.cfg.mission.approach_distance + FINGER_READY_DISTANCE
        q = np.array(q, dtype=float)
        for i in range(len(traj)):
            q[idx] = traj.q[i]
            if np.linalg.norm(m.robot.fk(q, frame)[:3, 3] - a.T_world_tcp[:3, 3]) <= reach:
                return float(traj.t[i] - traj.t[0])
        return 0.0

    def initialise(self) -> None:
        super().initialise()
        self.mission.action.attempted = True

    def done(self, script) -> Status:
        self.mission.hand_not_empty[self.mission.action.arm] = 0
        return Status.SUCCESS

    def failed(self, script, reason: str) -> Status:
        m, a = self.mission, self.mission.action
        a.failure = ("approach", reason)
        if HAND_NOT_EMPTY in reason:
            # The arm never set off for the object: the first such failure of an arm in a row is no
            # attempt (RecoverAttempt still opens the fingers and backs off, off what they held).
            m.hand_not_empty[a.arm] += 1
            a.attempted = m.hand_not_empty[a.arm] > 1
        return self.fail("approach", reason)


class Engage(ScriptLeaf):
    """Close the fingers with the force limit, or open the vacuum."""

    stage = "engage"

    def compute(self) -> Script:
        m, a = self.mission, self.mission.action
        if a.kind == "grasp":
            return Script([ToolCommand(a.arm, lambda: m.backend.close_gripper(a.arm, 0.0), label="close",
                                       timeout_s=m.cfg.mission.engage_timeout_s)])
        return Script([ToolCommand(a.arm, lambda: m.backend.suction_on(a.arm), label="suction on", timeout_s=0.0),
                       Wait(SUCTION_SETTLE_S, label="vacuum")])

    def done(self, script) -> Status:
        m, a = self.mission, self.mission.action
        tool = m.backend.tool(a.arm)
        a.engaged = read_pick(tool).reason
        a.engaged_vacuum = float(tool.vacuum)
        T = m.backend.T_world_tcp(a.arm)
        a.engaged_error_m = float(np.linalg.norm(T[:3, 3] - a.T_world_tcp[:3, 3]))
        self.feedback_message = a.engaged
        return Status.SUCCESS


def carry_height(m, a, T_world_tcp: np.ndarray) -> float:
    """[m] TCP height of the carry to the bin for the action ``a`` holding its object with the tool at
    ``T_world_tcp``: the release height, or higher when the held object's box hangs so far below the
    tool that it would sweep the bin's walls (a box filled down to the table under a stacked object)."""
    d = m.cfg.world.dropoff
    hang = float(T_world_tcp[2, 3]) - a.attached.lowest_z(T_world_tcp)
    return max(d.release_height, d.bin_size[2] + max(hang, 0.0) + m.cfg.planning.collision.padding + CARRY_WALL_CLEARANCE)


class Lift(ScriptLeaf):
    """Lift straight up with the object (its own points are no obstacle, its box moves with the tool):
    with ``mission.lift_to_carry_height`` to the carry's height when that line is free (one motion,
    where a lift, a stop and the carry's climb were three), else ``mission.lift_height``."""

    stage = "lift"

    def compute(self) -> Script:
        m, a = self.mission, self.mission.action
        q = m.q_full()
        cloud = m.perception.capture.cloud
        T = m.robot.fk(q, m.robot.tcp_frame(a.arm))
        near = AllowedRegion(T[:3, 3], 0.08)
        h = m.cfg.mission.lift_height
        heights = [h, SHORT_LIFT_FRACTION * h]
        if m.cfg.mission.lift_to_carry_height:
            up = carry_height(m, a, T) - float(T[2, 3])  # [m] to the carry's height
            if up > h:
                heights.insert(0, up)
        # Most careful first: the perceived scene and the held object's box; then the object's
        # neighbourhood allowed; then the table only (a short vertical lift rarely hits anything the
        # stale cloud still shows where the object was).
        tries = [dict(cloud=cloud, attached=a.attached), dict(cloud=cloud, attached=a.attached, allow=near),
                 dict(cloud=None, attached=a.attached), dict(cloud=None, attached=None)]
        res = None
        for kw in tries:
            for height in heights:
                res = m.plan(PlanRequest(a.arm, q, stroke=np.array([0.0, 0.0, height]), exclude=a.exclude if kw["cloud"] is not None else None,
                                         **carry_limits(m, a), seed=m.seed, **kw), "lift")
                if res.success:
                    return Script([Move([res.trajectory], label="lift")])
        return Script(failure=("plan", f"lift: {res.reason}"))

    def plan_failed(self, script, stage, reason) -> Status:
        self.mission.action.failure = (stage, reason)
        return self.fail(stage, reason)

    def failed(self, script, reason) -> Status:
        self.mission.action.failure = ("lift", reason)
        return self.fail("lift", reason)


class Verify(MissionLeaf):
    """Read the tool's sensors: holding (finger width / vacuum) or not (slip / seal)."""

    def update(self) -> Status:
        m, a = self.mission, self.mission.action
        outcome = read_pick(m.backend.tool(a.arm))
        a.lifted = outcome.reason
        if outcome.held:  # the attempt succeeds once the object is over the bin (Place)
            self.feedback_message = outcome.reason
            return Status.SUCCESS
        log_attempt(m, a, False, sensor=outcome.reason, engaged=a.engaged, tcp_error_m=round(a.engaged_error_m, 4))
        a.failure = ("verify", f"{outcome.failure}: {outcome.reason}")
        return self.fail("verify", f"{outcome.failure}: {outcome.reason}")


def centre_inside_bin(m, arm: str, attached, T_world_tcp: np.ndarray) -> bool:
    """Whether the centre of the held object's box (``attached``, the tool at ``T_world_tcp``) lies
    above ``arm``'s bin at least ``BIN_DROP_MARGIN`` inside its walls, seen from above: dropped there,
    the object falls into the bin (onto a wall's top at worst, from which it tips inward)."""
    d = m.cfg.world.dropoff
    T = np.asarray(T_world_tcp, float) @ np.asarray(attached.T_tcp_object, float)
    half = 0.5 * np.asarray(d.bin_size[:2], float) - BIN_DROP_MARGIN
    return bool(np.all(np.abs(T[:2, 3] - np.asarray(getattr(d, arm), float)) <= half))


class CarryWatch:
    """The tool sensors during one carry to the bin (of ``action``), also once it goes on in the
    background: the attempt's outcome is logged from here."""

    def __init__(self, mission, action):
        self.mission, self.action = mission, action
        self.held_over_bin = False  # the last look during the carry saw the object held above the bin
        self.background = False
        self.stopped_over_bin = False  # a contact stopped the carry with the object over the bin: released there

    def _over_bin(self) -> bool:
        return tool_over_bin(self.mission, self.action.arm)

    def watch(self) -> str:
        """Polled while carrying: the tool sensors. Lost over the bin, the object fell into it (the
        attempt succeeded); lost before, it fell on the way: stop and fail the attempt."""
        m, a = self.mission, self.action
        if a.logged:
            return ""
        outcome = read_pick(m.backend.tool(a.arm))
        if outcome.held:
            self.held_over_bin = self._over_bin()
            return ""
        if self._over_bin():
            self._delivered(f"released over the bin early ({outcome.reason})")
            return ""
        return self._dropped(outcome)

    def release_where_stopped(self) -> bool:
        """Asked when a contact stopped the carry: whether to release the object where the arm came to
        rest. So when the held object's centre is over the bin, inside its walls: what stopped it is
        what the bin holds already (the camera does not see into the bins, and their piles grow during
        a mission), and the object drops in from there as from the release pose."""
        m, a = self.mission, self.action
        self.stopped_over_bin = centre_inside_bin(m, a.arm, a.attached, m.backend.T_world_tcp(a.arm))
        return self.stopped_over_bin

    def clear_of_pile(self):
        """After letting go where the pile in the bin stopped the carry: straight up by
        ``mission.retreat_height`` (the object rests on the pile, between the fingers or against the
        cup: a move sideways would drag it along). None otherwise, or when that line does not plan.
        Planned within the tick (:class:`Planned` ``now``); its wall time is booked as planning."""
        if not self.stopped_over_bin:
            return None
        m, a = self.mission, self.action
        t0 = time.perf_counter()
        res = m.plan(PlanRequest(a.arm, m.q_full(), stroke=np.array([0.0, 0.0, m.cfg.mission.retreat_height]), seed=m.seed),
                     "place-clear")
        m.book_compute(time.perf_counter() - t0, "planning")
        return res.trajectory if res.success else None

    def still_holding(self) -> str:
        """The tool sensors over the bin, before the release: the attempt's outcome."""
        m, a = self.mission, self.action
        if a.logged:
            return ""
        outcome = read_pick(m.backend.tool(a.arm))
        # Lost since the last look, which saw it held over the bin: it fell into the bin.
        if outcome.held or self.held_over_bin:
            self._delivered(outcome.reason)
            return ""
        return self._dropped(outcome)

    def _delivered(self, sensor: str) -> None:
        m, a = self.mission, self.action
        log_attempt(m, a, True, sensor=sensor, engaged=a.engaged, lifted=a.lifted, tcp_error_m=round(a.engaged_error_m, 4),
                    **({"background": True} if self.background else {}),
                    **({"stopped_over_bin": True} if self.stopped_over_bin else {}))

    def _dropped(self, outcome) -> str:
        """Fail the attempt as a drop in transit; the reason stops the carry."""
        a = self.action
        a.failure = ("carry", f"{outcome.failure}: dropped on the way to the bin ({outcome.reason})")
        return a.failure[1]


def close_failed_attempt(m, a) -> None:
    """Log a failed attempt of ``a`` (when it began) and count it against its object: a suction that
    built no vacuum with the cup in place; the object given up after too many failures."""
    if not a.attempted:
        return
    stage, _ = a.failure or ("execute", "unknown")
    log_attempt(m, a, False, failed_stage=stage)
    if a.tracked is None:
        return
    a.tracked.failed_attempts += 1
    a.tracked.failed_kinds[a.kind] = a.tracked.failed_kinds.get(a.kind, 0) + 1
    if a.kind == "suction" and a.engaged and a.engaged_vacuum <= NO_VACUUM and a.engaged_error_m <= ENGAGED_POSE_TOLERANCE:
        a.tracked.unsealed += 1
    if a.tracked.failed_attempts >= m.cfg.mission.max_failed_attempts_per_object:
        m.tracker.give_up(a.tracked, "failures")
        m.log.emit("give_up", instance=int(a.instance), centroid=a.tracked.xy.tolist(), pushes=a.tracked.pushes,
                   reason=f"{a.tracked.failed_attempts} failed attempts")


class Place(ScriptLeaf):
    """Carry the object to the arm's drop-off bin and release it there."""

    stage = "place"

    def compute(self) -> Script:
        m, a = self.mission, self.mission.action
        d = m.cfg.world.dropoff
        x, y = getattr(d, a.arm)
        q = m.q_full()
        cloud = m.perception.capture.cloud
        yaw_now = float(np.arctan2(a.T_world_tcp[1, 0], a.T_world_tcp[0, 0]))
        limits = carry_limits(m, a)
        release = self._finger_release(a.arm) if a.kind == "grasp" else (lambda: m.backend.suction_off(a.arm))
        watch = CarryWatch(m, a)

        def script(moves) -> Script:
            return Script([Move([t], label="to bin", watch=watch.watch, blocked_ok=watch.release_where_stopped) for t in moves]
                          + [Check(watch.still_holding, label="over the bin"),
                             ToolCommand(a.arm, release, label="release", timeout_s=2.0),
                             Planned(a.arm, watch.clear_of_pile, label="up from the pile", now=True),
                             LetGo(a.arm, m.cfg.mission.release_wait_s, label="drop")],
                          data={**self._handoffs(moves), "watch": watch})

        T_now = m.robot.fk(q, m.robot.tcp_frame(a.arm))
        exclude = self._stale_points(cloud, T_now)
        # Joint paths keep the tool about as upright as it is now (it was lifted along its approach).
        tilt_now = float(np.arccos(np.clip(-T_now[2, 2], -1.0, 1.0)))
        max_tilt = min(np.pi, max(np.radians(m.cfg.mission.carry_max_tilt_deg), tilt_now + TILT_SLACK_RAD))
        # First straight tool lines, the tool's orientation kept (the object is carried as it was lifted,
        # the arm stays on its branch): up to the carry height, then across to above the bin, straight
        # or (when the straight line passes too near the robot's body) out along y first at
        # ``mission.carry_via_x`` or farther from the body.
        z_carry = carry_height(m, a, T_now)
        lines, ends = self._carry_lines(q, T_now, z_carry, cloud, exclude, limits)
        if lines:
            return script(lines)
        # Then a free path: to the joints where a line the arm could follow but not sweep free ended over
        # the bin (the same branch), to the drop-off configuration on the home branch, then to tool poses
        # over the bin at a few yaws; each with the held object as an obstacle, then without it.
        last = None
        q_drop = m.drop_configuration(a.arm) if z_carry <= d.release_height else None
        goals = [("q", qe) for qe in ends] + ([("q", q_drop)] if q_drop is not None else []) + [("yaw", yaw) for yaw in (yaw_now, 0.0, np.pi / 2)]
        for (kind, goal), attached in [(goal, attached) for attached in (a.attached, None) for goal in goals]:
            where = ({"q_goal": goal} if kind == "q"
                     else {"target": make_T(rpy_to_matrix([np.pi, 0.0, goal]), [x, y, z_carry])})
            last = m.plan(PlanRequest(a.arm, q, cloud=cloud, exclude=exclude, attached=attached, **limits, seed=m.seed,
                                      max_tilt_rad=max_tilt, **where), "place")
            if last.success:
                return script([last.trajectory])
        return Script(failure=("plan", f"place: {last.reason}"))

    def _handoffs(self, moves) -> dict:
        """Where the carry ``moves`` goes on in the background (``handoff``, see :func:`handoff_point`;
        None: it does not) and from where on it keeps out of the camera's view (``out_of_view``).
        With ``mission.pick_overlap`` at its start (the next cycle goes on with what the carrying arm
        does not hide from the camera), when its end is out of the view; else with
        ``mission.place_overlap`` once it has left the view for good."""
        m, a = self.mission, self.mission.action
        cfg = m.cfg.mission
        if not (cfg.pick_overlap or cfg.place_overlap):
            return {"handoff": None, "out_of_view": None}
        out = handoff_point(m, a.arm, moves, a.attached)
        if cfg.pick_overlap and out is not None:
            return {"handoff": (0, 0.0), "out_of_view": out, "moves": list(moves)}
        return {"handoff": out if cfg.place_overlap else None, "out_of_view": out}

    def _finger_release(self, arm: str):
        """The gripper's release command: the fingers open ``mission.release_opening`` [m] wider than the
        held object, not all the way. The object falls clear, and the fingers stay no wider than the
        approach to the next grasp is checked with (it opens them on the way if that grasp is wider)."""
        m = self.mission

        def release() -> None:
            width = m.backend.tool(arm).finger_width_m + m.cfg.mission.release_opening
            m.backend.open_gripper(arm, min(m.tools[arm].max_opening, width))

        return release

    def _carry_lines(self, q: np.ndarray, T_now: np.ndarray, z_carry: float, cloud, exclude, limits: dict) -> tuple[list | None, list]:
        """Trajectories along straight tool lines to above the bin (None when no line set is free), and the
        arm joints over the bin where a line the arm could follow was blocked (goals for a free path);
        ``limits``: the :func:`carry_limits`."""
        m, a = self.mission, self.mission.action
        x, y = getattr(m.cfg.world.dropoff, a.arm)
        ends = []

        def line(q_from, stroke, purpose):
            if np.linalg.norm(stroke) < 0.005:
                return None, q_from
            res = m.plan(PlanRequest(a.arm, q_from, stroke=stroke, cloud=cloud, exclude=exclude, attached=a.attached,
                                     **limits, seed=m.seed), purpose)
            if not res.success:
                if res.q_goal is not None and purpose == "place" and np.allclose(res.T_world_tcp[:2, 3], (x, y), atol=1e-6):
                    ends.append(np.asarray(res.q_goal, float))
                return False, q_from
            return res.trajectory, m.robot.compose({a.arm: res.trajectory.q[-1]}, q_from)

        up, q_up = line(q, np.array([0.0, 0.0, max(0.0, z_carry - T_now[2, 3])]), "place-up")
        if up is False:
            return None, ends
        p_up = np.array([T_now[0, 3], T_now[1, 3], max(z_carry, T_now[2, 3])])
        via_x = max(float(p_up[0]), m.cfg.mission.carry_via_x)
        for corners in ([(x, y)], [(via_x, y), (x, y)]):
            out, q_line, p = [up] if up is not None else [], q_up, p_up
            for cx, cy in corners:
                traj, q_line = line(q_line, np.array([cx - p[0], cy - p[1], 0.0]), "place")
                if traj is False:
                    out = None
                    break
                if traj is not None:
                    out.append(traj)
                p = np.array([cx, cy, p[2]])
            if out:
                return out, ends
        return None, ends

    def _stale_points(self, cloud: np.ndarray, T_world_tcp: np.ndarray) -> np.ndarray:
        """The points the planner ignores: the held object's own, and those its box overlaps where it
        is now (within the octree's leaf and the padding). Those are stale (what the object was lifted
        off) or the box over-fills the object's unseen underside; where the tool is, nothing can be."""
        m, a = self.mission, self.mission.action
        col = m.cfg.planning.collision
        inside = a.attached.contains(cloud, T_world_tcp, col.octree_resolution + col.padding)
        return a.exclude | inside

    def update(self) -> Status:
        status = super().update()
        if not self.handoff_due(status):
            return status
        # Out of the camera's view for good: the rest of the carry goes on while the tree moves on.
        m, a = self.mission, self.mission.action
        t_handoff = m.backend.time_s

        def on_done(ok: bool, reason: str) -> None:
            self._background_done(a, ok, reason, m.backend.time_s - t_handoff)

        self._runner.script.data["watch"].background = True
        self.feedback_message = "the rest of the carry goes on in the background"
        in_view_until = t_handoff
        data = self._runner.script.data
        if data.get("moves"):  # handed over at its start: in the view until its way leaves it for good
            k, t = data["out_of_view"]
            in_view_until = t_handoff + sum(traj.duration for traj in data["moves"][:k]) + t
        return self.to_background(a.arm, on_done, attached=a.attached, attempt_open=lambda: not a.logged,
                                  in_view_until_s=in_view_until, instance=a.instance)

    def _background_done(self, a, ok: bool, reason: str, background_s: float) -> None:
        """A carry handed to the background has ended, ``background_s`` [s] after: log the place, or fail
        the attempt as Place and RecoverAttempt would (the tool lets go; the arm stays where it stopped,
        out of the camera's view, and the next Retract moves it when it is not)."""
        m = self.mission
        if ok:
            m.deliver(a.arm, a.attached)
            m.log.emit("place", arm=a.arm, object_removed=len(m.removed_objects()), background_s=round(background_s, 3))
            return
        if a.failure is None or a.failure[0] != "carry":
            a.failure = ("place", reason)
        m.log.emit("failure", stage=a.failure[0], reason=a.failure[1], leaf=self.name, background_s=round(background_s, 3))
        if a.kind == "grasp":
            m.backend.open_gripper(a.arm)
        else:
            m.backend.suction_off(a.arm)
        close_failed_attempt(m, a)

    def done(self, script) -> Status:
        m, a = self.mission, self.mission.action
        m.deliver(a.arm, a.attached)
        m.log.emit("place", arm=a.arm, object_removed=len(m.removed_objects()))
        return Status.SUCCESS

    def plan_failed(self, script, stage, reason) -> Status:
        self.mission.action.failure = (stage, reason)
        return self.fail(stage, reason)

    def failed(self, script, reason) -> Status:
        a = self.mission.action
        if a.failure is None or a.failure[0] != "carry":
            a.failure = ("place", reason)
        return self.fail(a.failure[0], a.failure[1])


def back_out(m, arm: str, q: np.ndarray):
    """A slow move back along the path of ``arm``'s last blocked motion (``Mission.blocked_motion``),
    from where it backed off to until the tool is ``BACK_OUT_DISTANCE`` away (or at the path's start):
    the way the arm came is free of what it ran into. None when the arm (full configuration ``q``) no
    longer stands on that path."""
    noted = m.blocked_motion.get(arm)
    if noted is None:
        return None
    traj, t_back = noted
    idx = m.robot.q_indices(arm)
    qa = q[idx]
    if np.max(np.abs(traj.sample(t_back)[0] - qa)) > BACK_OUT_MAX_GAP:
        return None  # it moved on since
    t0 = time.perf_counter()
    tcp = m.robot.tcp_frame(arm)
    p0 = m.robot.fk(q, tcp)[:3, 3]
    waypoints, qt = [qa], q.copy()
    for k in range(int(np.searchsorted(traj.t, t_back)) - 1, -1, -1):
        qt[idx] = traj.q[k]
        gone = float(np.linalg.norm(m.robot.fk(qt, tcp)[:3, 3] - p0))
        if gone >= min(BACK_OUT_STEP * len(waypoints), BACK_OUT_DISTANCE) or k == 0:
            waypoints.append(traj.q[k].copy())
        if gone >= BACK_OUT_DISTANCE:
            break
    if len(waypoints) < 2:
        return None
    res = m.planner.retimer(arm, None, BACK_OUT_SPEED).retime(np.vstack(waypoints))
    ms = (time.perf_counter() - t0) * 1000.0
    if not res.success:
        m.log_plan(arm, "back-out", False, ms, reason=res.reason, stage="timing")
        return None
    m.log_plan(arm, "back-out", True, ms, res.trajectory)
    return res.trajectory


class RecoverAttempt(ScriptLeaf):
    """After a failed attempt: release the tool, back off upward, log the attempt; always SUCCESS (the
    next cycle re-perceives)."""

    stage = "recover"

    def compute(self) -> Script:
        m, a = self.mission, self.mission.action
        release = (lambda: m.backend.open_gripper(a.arm)) if a.kind == "grasp" else (lambda: m.backend.suction_off(a.arm))

        def back_off():
            q = m.q_full()
            T = m.robot.fk(q, m.robot.tcp_frame(a.arm))
            res = m.plan(PlanRequest(a.arm, q, stroke=np.array([0.0, 0.0, m.cfg.mission.retreat_height]),
                                     cloud=m.perception.capture.cloud, allow=AllowedRegion(T[:3, 3], 0.08), seed=m.seed), "recover")
            if res.success:
                return res.trajectory
            # No way straight up from where something stopped the arm (e.g. a carried object caught on
            # the robot's body): back out the way it came.
            return back_out(m, a.arm, q)

        return Script([ToolCommand(a.arm, release, label="release", timeout_s=2.0), Planned(a.arm, back_off, label="back off")])

    def _close(self) -> Status:
        close_failed_attempt(self.mission, self.mission.action)
        return Status.SUCCESS

    def done(self, script) -> Status:
        return self._close()

    def failed(self, script, reason) -> Status:
        self.mission.log.emit("failure", stage="recover", reason=reason, leaf=self.name)
        return self._close()
