"""The clearing mission: one world, one arm backend, the sensor, a scorer, the motion planner, the tree.

:class:`Mission` builds everything a run needs from the config and a scene, owns the behavior tree
(``behaviors.tree.create_mission_tree`` over the real leaves of ``behaviors``) and runs it:

- :meth:`Mission.tick` ticks the tree once, then lets the world catch up: a compute job a leaf started
  (perception, proposals, selection, planning) is waited for here, outside the leaf, and the backend is
  stepped while an arm or tool is busy: one control period per tick in lockstep mode (``pgs tick``),
  until idle otherwise (``pgs clear``).
- :meth:`Mission.run` ticks until the tree's ``MissionOver`` leaf ends the mission, then logs ``end``
  and writes ``summary.json``.
- A carry to the bin that has left the camera's view for good goes on in the background
  (:attr:`Mission.background`, handed over by Place): it advances after every tick and while the
  backend steps, the tree moves on meanwhile, and the mission ends only once it has.

The simulator's ground truth (which object moved where) is read for the event log and the score only
(``attempt.object``, ``removed``); every decision uses the sensor and the tool sensors.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import py_trees

from executive.config import PgsConfig
from executive.events import EventLog
from executive.metrics import footprint_overlaps, mpph, summarize, write_summary
from executive.tracking import ObjectTracker
from planning.collision_world import BIN_WALL
from robot.objects import body_hull_points

#: [m] a bin's pile is taken to reach at most this far under the release height (the arm releases there)
PILE_TOP_BELOW_RELEASE = 0.04

#: Name prefix of the one thread compute jobs (and the sensor's GL context) run on.
_JOB_THREAD = "pgs-job"

#: Compute stages whose wall time the mission books (``pgs bench --profile``).
STAGES = ("sensing", "proposals", "selection", "planning", "other")
#: failed cycles in a row, without simulated time passing, after which a mission is stuck
MAX_STALLED_TICKS = 20
#: failed cycles in a row that end before perceiving (Retract failing) before a mission is stuck
MAX_UNSEEN_FAILURES = 100
#: [s] longest stretch of simulated time between two ticks of a free-running mission
RUN_SLICE_S = 0.25
#: Blackboard keys the mission shows (``pgs tick`` prints the ones that change).
SHOWN_KEYS = ("/mission/cycle", "/mission/objects_left", "/mission/attempts", "/mission/successes", "/mission/pushes",
              "/mission/action", "/mission/target", "/mission/last_failure", "/mission/background", "/mission/done",
              "/mission/end_reason")
#: [px] the pixels a carrying arm covers grow by this much before the scene is compared around them
CARRY_MASK_MARGIN_PX = 6
#: [s] time step of the test of a motion against a carry going on in the background
OVERLAP_CHECK_STEP_S = 0.04
#: a configuration the arm will reach is tested for the camera's view on a render this many times
#: coarser on each side than the sensor's
VIEW_TEST_COARSENING = 4


class ComputeOverlap:
    """How much of the compute the simulator waited for a real robot would not have waited for.

    The simulator stands still while a compute job runs. A real robot goes on meanwhile with the
    motions, tool commands and waits it was given before the job. Jobs one after the other with no
    sim time between them are one block; the sim time that passes after the block before the robot
    is given anything new (:meth:`decided`: a decision that may rest on the block) is such going-on,
    and that much of the block, at most all of it, is hidden behind it (``hidden_s`` [s])."""

    def __init__(self) -> None:
        self.hidden_s = 0.0
        self._block_s = 0.0  # [s] of jobs since the last decision, at one sim time
        self._block_end_s: float | None = None  # [s] the sim time they ended at (None: no such jobs)

    def job(self, duration_s: float, now_s: float) -> None:
        """A job of ``duration_s`` [s] of wall time ended at sim time ``now_s`` [s]."""
        if self._block_end_s is not None and now_s > self._block_end_s + 1e-12:
            self.decided(now_s)  # sim time passed since the last job with nothing new given
        self._block_s += duration_s
        self._block_end_s = now_s

    def decided(self, now_s: float) -> None:
        """The robot was given something new at sim time ``now_s`` [s] (or compute outside a job ran,
        which is never hidden): the block before it ends."""
        if self._block_end_s is None:
            return
        self.hidden_s += min(self._block_s, max(now_s - self._block_end_s, 0.0))
        self._block_s, self._block_end_s = 0.0, None


@dataclass(frozen=True)
class Method:
    """Which actions a method may use (the paper's Table IV rows)."""

    name: str
    grasp: bool
    suction: bool
    push: bool

    def allows(self, tool_kind: str) -> bool:
        return self.grasp if tool_kind == "gripper" else self.suction


METHODS: dict[str, Method] = {
    "pgs": Method("pgs", True, True, True),
    "grasp-suction": Method("grasp-suction", True, True, False),
    "grasp-only": Method("grasp-only", True, False, False),
    "suction-only": Method("suction-only", False, True, False),
}
SCORERS = ("analytic", "learned")


class MissionError(ValueError):
    """A mission that cannot be set up as asked (unknown method, missing model); one line."""


class Mission:
    """A clearing mission on ``scene`` (see the module docstring).

    Args:
        cfg: settings (``robot.backend`` picks the arm backend).
        scene: a :class:`robot.scene.Scene`.
        seed: randomness of the scene build, the sensor noise, the proposals and the planner.
        method: a key of :data:`METHODS`.
        scorer: ``analytic`` | ``learned``.
        max_attempts: prehensile-attempt budget (default: the paper's protocol for the object count).
        out_dir: where ``mission.jsonl``, ``summary.json`` and the pictures go (None: nothing written).
        video: an ``.mp4`` path to record the mission from the viewing camera.
        model_dir: the learned scorer's weights (default: the shipped ones).
    """

    def __init__(self, cfg: PgsConfig, scene, seed: int = 0, method: str = "pgs", scorer: str = "analytic",
                 max_attempts: int | None = None, out_dir: str | Path | None = None, video: str | Path | None = None,
                 model_dir: str | Path | None = None):
        from behaviors.leaves import MissionLeafFactory
        from behaviors.tree import create_mission_tree
        from perception.sensor import DepthSensor
        from planning.motion import MotionPlanner
        from planning.reachability import Reachability
        from planning.robot_geometry import ShapeSet
        from robot.backends.registry import make_backend
        from robot.model import RobotModel
        from robot.scene import build_scene_world, config_for_scene

        if method not in METHODS:
            raise MissionError(f"method {method!r} is not valid (valid: {', '.join(METHODS)})")
        if scorer not in SCORERS:
            raise MissionError(f"scorer {scorer!r} is not valid (valid: {', '.join(SCORERS)})")
        self.cfg = cfg = config_for_scene(cfg, scene)
        self.scene = scene
        self.seed = int(seed)
        self.method = METHODS[method]
        self.rng = np.random.default_rng(seed)
        self.out_dir = Path(out_dir) if out_dir is not None else None
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        self.world = build_scene_world(cfg, scene, self.rng)
        self._hull_points = {name: body_hull_points(self.world.model, rec.body) for name, rec in self.world.objects.items()}
        self.backend = make_backend(cfg.robot.backend, self.world, cfg)
        self.robot = RobotModel(self.world.desc)
        self.shape_set = ShapeSet(self.robot)  # the robot's collision shapes, for numpy queries (behaviors.select.bin_lid)
        # The mission's IK may take longer than the planning benchmark's budget: a decision should not
        # fail because the computer was busy.
        ik = dataclasses.replace(cfg.planning.ik, time_budget_ms=max(cfg.planning.ik.time_budget_ms, cfg.mission.ik_time_budget_ms),
                                 max_starts=cfg.mission.ik_max_starts or cfg.planning.ik.max_starts)
        self.planner = MotionPlanner(dataclasses.replace(cfg, planning=dataclasses.replace(cfg.planning, ik=ik)), self.robot)
        self.reach = Reachability.load_or_build(self.robot, cfg)
        self.scorer = make_scorer(scorer, cfg, model_dir)
        self.scorer_name = scorer
        self.home = {arm: np.asarray(getattr(cfg.robot.home, arm), float) for arm in ("left", "right")}
        self.tools = {arm: self.world.desc.tools[arm] for arm in ("left", "right")}
        self.budget = int(max_attempts) if max_attempts is not None else cfg.mission.attempt_budget(len(scene.objects))
        if self.budget < 1:
            raise MissionError(f"max attempts must be at least 1, got {self.budget}")
        self.tracker = ObjectTracker(cfg.mission.track_radius)
        self.log = EventLog(self.out_dir / "mission.jsonl" if self.out_dir else None, lambda: self.backend.time_s)
        self.compute_s = 0.0  # [s] wall time of compute jobs (perception, proposals, selection, planning)
        self.stage_s = {k: 0.0 for k in STAGES}  # [s] of it per stage
        # How much of compute_s a real robot would not have waited for (the arms going on meanwhile).
        self.overlap = ComputeOverlap()
        self._in_tree_tick = False
        # A cycle on a capture taken up with a carrying arm in the view could not go on (no push or
        # give-up is decided on one): the next perception waits for the whole view.
        self.need_full_view = False
        self._tree_waits_anew = False  # the tree asked for a wait or a still arm in this tick
        self.pictures_s = 0.0  # [s] wall time of drawing pictures for people inside jobs (not compute)
        self._job_pictures_s = 0.0  # [s] of it in the job now running
        self.done = False
        self.end_reason = ""
        # What the leaves of the current cycle pass on to each other (see behaviors/).
        self.perception = None  # behaviors.perceive.Perception of the latest step
        self.proposals = None  # perception.scorer.Proposals of the latest step
        self.action = None  # behaviors.select.PickAction being executed
        self.push_action = None  # behaviors.select.PushAction being executed
        self.wanted: int | None = None  # instance id the selection wanted but could not pick
        self.out_of_reach: list = []  # (arm, T_world_tcp) candidates exact IK could not reach or approach this cycle (plan stage "ik")
        self.attempts = 0
        self.successes = 0
        self.pushes = 0
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix=_JOB_THREAD)
        self._released = False
        # The sensor renders in the job thread (an OpenGL context is current in one thread only).
        self.sensor = self._executor.submit(DepthSensor, self.world, cfg).result()
        self._pending: Future | None = None
        self._pending_t0 = 0.0
        self._pending_stage = "other"
        self._wait_until = 0.0
        # [s] sim time before which an arm starts no motion (its tool let go of an object still falling clear)
        self.arm_still_until = {"left": 0.0, "right": 0.0}
        # An arm's last motion that something blocked after it had got under way, and the time along it
        # [s] the arm backed off to (what RecoverAttempt backs out along when there is no way straight up)
        self.blocked_motion: dict[str, tuple] = {}
        # Approaches of each arm since its last one that got through that found an object still between
        # the fingers (behaviors.pick Approach): the first is no attempt, a second in a row is.
        self.hand_not_empty: dict[str, int] = {"left": 0, "right": 0}
        # Full extents [m] of the held-object boxes each arm delivered to its bin (what the unseen pile is made of)
        self.delivered: dict[str, list[np.ndarray]] = {"left": [], "right": []}
        self._recorder = None
        self._view = None
        # Carries to the bins going on in the background (behaviors.base.Background), by arm; the arms
        # whose background carry failed (their next motion may not start where it was planned from,
        # until the next perception); those the tree waits for this tick.
        self.background: dict = {}
        self.off_plan: set[str] = set()
        self.carries_failed: set[str] = set()  # arms whose carry in the background failed since the last perception
        self._awaited: set[str] = set()
        self._arm_world = None  # the robot alone, for tests of one arm's motion against the other's
        self._scratch = None  # a MuJoCo state to render the robot in configurations it will reach
        self._coarse_seen = None  # (key, (h, w) bool): coarse pixels that see the table volume, per capture
        self._drop_q: dict[str, np.ndarray | None] = {}
        self.blackboard = py_trees.blackboard.Client(name="Mission")
        for key in SHOWN_KEYS:
            self.blackboard.register_key(key, access=py_trees.common.Access.WRITE)
        self._bb_set(cycle=0, objects_left=len(scene.objects), attempts=0, successes=0, pushes=0, action="", target="",
                     last_failure="", background="", done=False, end_reason="")
        self.tree = create_mission_tree(MissionLeafFactory(self), push=self.method.push)
        self.behaviour_tree = py_trees.trees.BehaviourTree(self.tree)
        self.snapshot = py_trees.visitors.SnapshotVisitor()
        self.behaviour_tree.visitors.append(self.snapshot)
        self.behaviour_tree.setup()
        if video is not None:
            from robot.backends.recorder import VideoRecorder

            self._recorder = VideoRecorder(self.backend, video)
        self.log.emit("start", method=self.method.name, seed=self.seed, objects=len(scene.objects), budget=self.budget,
                      backend=self.backend.name, scorer=scorer, tools={a: t.kind for a, t in self.tools.items()})

    # ------------------------------------------------------------------ services for the leaves
    def _bb_set(self, **values) -> None:
        for k, v in values.items():
            self.blackboard.set(f"/mission/{k}", v)

    def note(self, **values) -> None:
        """Update shown mission keys on the blackboard."""
        self._bb_set(**values)

    def submit(self, fn: Callable[[], object], stage: str = "other") -> Future:
        """Run ``fn`` as the tree's compute job (one at a time); the runner waits for it after the tick.
        ``stage`` (one of :data:`STAGES`) is what its wall time is booked to."""
        if self._pending is not None and not self._pending.done():
            raise RuntimeError("a compute job is already running")  # a bug in a leaf
        if stage not in STAGES:
            raise ValueError(f"unknown stage {stage!r} (valid: {', '.join(STAGES)})")
        self._pending_t0 = time.perf_counter()
        self._pending_stage = stage
        self._pending = self._executor.submit(fn)
        return self._pending

    def book_compute(self, duration_s: float, stage: str) -> None:
        """Book ``duration_s`` [s] of wall time spent outside a compute job (planning within a tick) to
        ``stage``. What it decides may start at once: it is never hidden (:class:`ComputeOverlap`)."""
        self.overlap.decided(self.backend.time_s)
        self.compute_s += duration_s
        self.stage_s[stage] += duration_s

    def book_picture(self, duration_s: float) -> None:
        """Book ``duration_s`` [s] of the running job as drawing a picture for people: not compute."""
        self._job_pictures_s += duration_s

    def wait_sim(self, duration_s: float) -> float:
        """Ask the runner to let ``duration_s`` [s] of simulated time pass; returns the time it ends [s]."""
        self._wait_until = max(self._wait_until, self.backend.time_s + duration_s)
        self._tree_waits_anew |= self._in_tree_tick
        return self._wait_until

    # ------------------------------------------------------------------ carries in the background
    def run_in_background(self, background) -> None:
        """Let ``background`` (a :class:`behaviors.base.Background`) go on while the tree moves on."""
        if background.arm in self.background:
            raise RuntimeError(f"the {background.arm} arm already has a carry in the background")  # a bug in a leaf
        background.planned_end_q = background.final_q()
        self.background[background.arm] = background
        self._bb_set(background=", ".join(sorted(self.background)))

    def await_background(self, arm: str) -> None:
        """The tree waits for ``arm``'s carry in the background this tick: the runner lets it go on."""
        self._awaited.add(arm)

    def attempts_open(self) -> int:
        """Attempts begun whose carry goes on in the background, not logged yet."""
        return sum(1 for bg in self.background.values() if bg.attempt_open())

    def _advance_background(self) -> None:
        for arm, bg in list(self.background.items()):
            status = bg.runner.advance()
            if status is py_trees.common.Status.RUNNING:
                continue
            del self.background[arm]
            ok = status is py_trees.common.Status.SUCCESS
            gap = float(np.max(np.abs(self.backend.q(arm) - bg.planned_end_q)))
            if not ok:
                self.carries_failed.add(arm)
            if not ok or gap > self.cfg.control.tracking.start_tolerance_rad:
                # Failed, or ended elsewhere than planned (stopped on the pile over its bin and lifted
                # from there): what was planned from the carry's end may not start where the arm is.
                self.off_plan.add(arm)
            self._bb_set(background=", ".join(sorted(self.background)))
            bg.on_done(ok, bg.runner.reason)

    def q_plan(self) -> np.ndarray:
        """The full configuration to plan the next motion from: now, with each arm whose carry goes on in
        the background where that carry ends (its next motion starts there, once it is over)."""
        q = self.q_full()
        if self.background:
            ends = {}
            for arm, bg in self.background.items():
                lim = self.robot.limits(arm)
                ends[arm] = np.clip(bg.final_q(), lim.lower, lim.upper)  # a trajectory may end a hair past them
            q = self.robot.compose(ends, base=q)
        return q

    def clear_of_background(self, trajectory, other: str) -> bool:
        """Whether ``trajectory`` (of another arm), started now, keeps clear of ``other``'s carry in the
        background (its arm and held object, where its remaining moves have it at each moment); the
        test's wall time is booked as planning."""
        t0 = time.perf_counter()
        bg = self.background[other]
        if self._arm_world is None:
            from planning.collision_world import CollisionWorld

            self._arm_world = CollisionWorld(self.robot, self.cfg)
        checker = self._arm_world.checker(other, attached=bg.attached)
        now, q = self.backend.time_s, self.q_full()
        horizon = min(float(trajectory.duration), bg.remaining_s(now))
        ok = True
        for t in np.append(np.arange(0.0, horizon, OVERLAP_CHECK_STEP_S), horizon):
            qt = self.robot.compose({trajectory.arm: trajectory.sample(trajectory.t[0] + t)[0], other: bg.q_at(now + t)}, base=q)
            if checker.touches_other_arm(qt):
                ok = False
                break
        self.book_compute(time.perf_counter() - t0, "planning")
        return ok

    def hold_arm(self, arm: str, duration_s: float) -> None:
        """Keep ``arm`` still for ``duration_s`` [s] of simulated time from now (scripts wait before
        starting its next motion; everything else goes on)."""
        self.arm_still_until[arm] = max(self.arm_still_until[arm], self.backend.time_s + duration_s)
        self._tree_waits_anew |= self._in_tree_tick

    def motion_blocked(self, trajectory, status) -> None:
        """Note a motion that failed (``status``: its ``robot.backends.state.MotionStatus``). A blocked
        one that had got under way is kept, with the time along it the arm backed off to; one that
        stopped before leaving where it started keeps what was noted before."""
        if not status.blocked:
            return
        t_back = status.elapsed_s - self.cfg.control.tracking.backoff_s
        if t_back > 0.0:
            self.blocked_motion[trajectory.arm] = (trajectory, min(t_back, trajectory.duration))

    def q_full(self) -> np.ndarray:
        """The robot's full configuration now (Pinocchio order), fingers from the width sensor; joints a
        contact pushed a hair past their limits are read at the limit."""
        arms = {}
        for arm in ("left", "right"):
            lim = self.robot.limits(arm)
            arms[arm] = np.clip(self.backend.q(arm), lim.lower, lim.upper)
        q = self.robot.compose(arms)
        for arm, tool in self.tools.items():
            if tool.kind == "gripper":
                q = self.with_fingers(q, arm, self.backend.tool(arm).finger_width_m)
        return q

    def with_fingers(self, q: np.ndarray, arm: str, width_m: float) -> np.ndarray:
        """A copy of the full configuration ``q`` with ``arm``'s fingers ``width_m`` [m] apart (read at
        their limits beyond them: shut fingers read -1 mm)."""
        q = np.array(q, dtype=float)
        model = self.robot.model
        for name in self.tools[arm].finger_joints:
            i = model.idx_qs[model.getJointId(name)]
            q[i] = min(max(0.5 * width_m, model.lowerPositionLimit[i]), model.upperPositionLimit[i])
        return q

    def plan(self, request, purpose: str):
        """Plan a :class:`planning.motion.PlanRequest` and log a ``plan`` event; returns the PlanResult."""
        result = self.planner.plan(request)
        self.log_plan(request.arm, purpose, result.success, float(result.timings_ms.get("total", sum(result.timings_ms.values()))),
                      result.trajectory, result.reason, result.stage)
        return result

    def log_plan(self, arm: str, purpose: str, ok: bool, ms: float, trajectory=None, reason: str = "", stage: str = "") -> None:
        """Log a ``plan`` event: whether it planned, ``ms`` [ms] of planning, the ``trajectory`` (its
        duration is logged), and where (``stage``) and why (``reason``) it failed."""
        self.log.emit("plan", ok=ok, ms=round(ms, 2), reason=reason, stage=stage, arm=arm,
                      purpose=purpose, duration_s=round(float(trajectory.duration), 3) if trajectory is not None else None)

    def _view_tables(self):
        """(per arm: its Pinocchio collision geometry ids and their bounding radii [m], a geometry data,
        per arm: its MuJoCo geom ids), made on first use."""
        if self._view is None:
            gm = self.robot.geom_model
            radii, ids = {"left": [], "right": []}, {"left": [], "right": []}
            for k, g in enumerate(gm.geometryObjects):
                link = self.robot.model.frames[g.parentFrame].name
                side = next((a for a in ("left", "right") if link.endswith(f"_{a[0]}") or f"_{a[0]}_" in link), None)
                if side is None:
                    continue
                geo = g.geometry
                if hasattr(geo, "halfSide"):
                    rad = float(np.linalg.norm(geo.halfSide))
                elif hasattr(geo, "halfLength"):
                    rad = float(np.hypot(geo.radius, geo.halfLength))
                else:
                    rad = float(geo.radius)
                radii[side].append(rad)
                ids[side].append(k)
            self._view = ({a: (np.array(ids[a]), np.array(radii[a])) for a in ids}, self.robot.geom_model.createData(),
                          {a: self._mujoco_arm_geoms(a) for a in ("left", "right")})
        return self._view

    def arm_in_view(self, arm: str, q_arm: np.ndarray | None = None, attached=None) -> bool:
        """Whether ``arm`` (links and tool) shows in the scene cloud or hides part of it from the overhead
        camera: a quick test of its bounding spheres against the camera's view of the table volume (the
        sensor's crop box) first; where a sphere reaches into it, the arm's pixels in an ideal render of
        the robot (geom ids) against the pixels that see the table volume: the table top, the latest
        capture's points in the volume, and the rendered points in it (the arm's own). An arm over its
        drop-off bin whose elbow only passes over the table's back edge, above everything, may stay.

        ``q_arm`` (7 joints [rad]): the arm in that configuration instead (the rest as now), e.g. one a
        carry will pass through; ``attached``: with the object it holds (a
        :class:`planning.collision_world.AttachedObject`; its box's bounding sphere and image footprint)."""
        import pinocchio as pin

        parts, gdata, mj_geoms = self._view_tables()
        ids, radii = parts[arm]
        q = self.q_full() if q_arm is None else self.robot.compose({arm: np.asarray(q_arm, float)}, base=self.q_full())
        model, data = self.robot.model, self.robot.model.createData()
        pin.updateGeometryPlacements(model, data, self.robot.geom_model, gdata, q)
        centres = np.array([gdata.oMg[int(k)].translation for k in ids])
        box_corners = None
        if attached is not None:
            T_tcp = self.robot.fk(q, self.robot.tcp_frame(arm))
            box_corners = attached.corners(T_tcp)
            centres = np.vstack([centres, (T_tcp @ np.asarray(attached.T_tcp_object, float))[:3, 3]])
            radii = np.append(radii, float(np.linalg.norm(attached.half_extents)))
        table, sensor = self.cfg.world.table, self.cfg.sensor
        (x0, x1), (y0, y1), g = table.x_range, table.y_range, sensor.crop_margin
        lo, hi = (x0 - g, y0 - g, sensor.crop_z[0]), (x1 + g, y1 + g, sensor.crop_z[1])
        if not np.any(self.sensor.camera.spheres_in_view_of_box(centres, radii, lo, hi)):
            return False
        from perception.cloud import table_volume_mask

        # The sensor's GL context lives on the job thread: render there (this runs in a job, or waits for one).
        on_job_thread = threading.current_thread().name.startswith(_JOB_THREAD)
        if q_arm is not None:
            state = self._state_with(arm, q_arm)
            render = lambda: self.sensor.coarse_geoms(state, VIEW_TEST_COARSENING)  # noqa: E731
            depth, geom_ids, xyz = render() if on_job_thread else self._executor.submit(render).result()
            return self._coarse_view_hit(np.isin(geom_ids, mj_geoms[arm]), xyz, box_corners)
        depth, geom_ids = self.sensor.render_geoms() if on_job_thread else self._executor.submit(self.sensor.render_geoms).result()
        arm_px = np.isin(geom_ids, mj_geoms[arm])
        if box_corners is not None:
            self._cover_box(arm_px, box_corners, 1)
        rows, cols = np.nonzero(arm_px)
        if len(rows) == 0:
            return False
        # Only the arm's pixels matter: does one of them see the table top, a point of the latest
        # capture in the volume, or a rendered point (the arm's own) in it?
        seen = self.sensor.table_top_pixels()[rows, cols]
        seen |= table_volume_mask(self.sensor.world_points_at(depth, rows, cols), table, sensor.crop_z, g)
        if self.perception is not None:
            seen |= table_volume_mask(self.perception.capture.xyz_world[rows, cols], table, sensor.crop_z, g)
        return bool(np.any(seen))

    def carries_in_view(self) -> list[str]:
        """The arms whose carry in the background may still show in the camera's view now (handed over
        at its start, with ``mission.pick_overlap``)."""
        now = self.backend.time_s
        return sorted(a for a, bg in self.background.items() if bg.in_view_until_s > now + 1e-9)

    def carry_pixels(self, arms: list[str]) -> np.ndarray:
        """(H, W) bool: the sensor's pixels the carrying ``arms`` cover now: their links (a render
        :data:`VIEW_TEST_COARSENING` times coarser, each coarse pixel its full ones) and the box of what
        each holds where its tool is, grown by :data:`CARRY_MASK_MARGIN_PX` (what lies there is not
        seen). Runs on the job thread (the sensor's GL context)."""
        from scipy.ndimage import binary_dilation

        f = VIEW_TEST_COARSENING
        _, geoms, _ = self.sensor.coarse_geoms(self.world.data, f)
        coarse = np.isin(geoms, np.concatenate([self._view_tables()[2][a] for a in arms]))
        h, w = self.sensor.height, self.sensor.width
        mask = np.zeros((h, w), dtype=bool)
        full = np.repeat(np.repeat(coarse, f, axis=0), f, axis=1)
        mask[: full.shape[0], : full.shape[1]] = full
        q = self.q_full()
        for arm in arms:
            attached = self.background[arm].attached
            if attached is not None:
                self._cover_box(mask, attached.corners(self.robot.fk(q, self.robot.tcp_frame(arm))), 1)
        return binary_dilation(mask, iterations=CARRY_MASK_MARGIN_PX)

    def _cover_box(self, pixels: np.ndarray, box_corners: np.ndarray, factor: int) -> None:
        """Mark in ``pixels`` (an image ``factor`` times coarser than the sensor's) the rectangle that
        holds the box's corners (8, 3) [m] seen from the camera."""
        rows, cols = self.sensor.camera.pixel_of(box_corners)
        h, w = pixels.shape
        r0, r1 = np.clip([rows.min() // factor, rows.max() // factor + 1], 0, h)
        c0, c1 = np.clip([cols.min() // factor, cols.max() // factor + 1], 0, w)
        pixels[r0:r1, c0:c1] = True

    def _coarse_view_hit(self, arm_px: np.ndarray, xyz: np.ndarray, box_corners: np.ndarray | None) -> bool:
        """The pixel test of :meth:`arm_in_view` on a coarse render (``arm_px`` (h, w): the arm's pixels;
        ``xyz`` (h, w, 3) [m]: the rendered points; ``box_corners``: a held box's, or None): a coarse
        pixel sees the volume when one of its full pixels does, and the arm's pixels grow by one."""
        from perception.cloud import table_volume_mask
        from scipy.ndimage import binary_dilation

        f = VIEW_TEST_COARSENING
        h, w = arm_px.shape
        if box_corners is not None:
            self._cover_box(arm_px, box_corners, f)
        if not arm_px.any():
            return False
        table, sensor = self.cfg.world.table, self.cfg.sensor
        capture = self.perception.capture if self.perception is not None else None
        key = (id(capture), f)
        if self._coarse_seen is None or self._coarse_seen[0] != key:
            full = self.sensor.table_top_pixels().copy()
            if capture is not None:
                full |= table_volume_mask(capture.xyz_world, table, sensor.crop_z, sensor.crop_margin)
            self._coarse_seen = (key, full[: h * f, : w * f].reshape(h, f, w, f).any(axis=(1, 3)))
        seen = self._coarse_seen[1] | table_volume_mask(xyz, table, sensor.crop_z, sensor.crop_margin)
        return bool(np.any(binary_dilation(arm_px) & seen))

    def _state_with(self, arm: str, q_arm: np.ndarray):
        """A copy of the world's MuJoCo state with ``arm``'s joints at ``q_arm`` [rad] (positions only)."""
        import mujoco

        m = self.world.model
        if self._scratch is None:
            self._scratch = (mujoco.MjData(m), {a: np.array([m.jnt_qposadr[m.joint(n).id] for n in self.robot.joint_names(a)])
                                                for a in ("left", "right")})
        d, adr = self._scratch
        d.qpos[:] = self.world.data.qpos
        d.qpos[adr[arm]] = np.asarray(q_arm, float)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        return d

    def _mujoco_arm_geoms(self, arm: str) -> np.ndarray:
        """Ids of the MuJoCo geoms on ``arm``'s bodies (its first joint's body and every body below it)."""
        m = self.world.model
        root = int(m.jnt_bodyid[m.joint(self.robot.joint_names(arm)[0]).id])
        bodies = []
        for b in range(m.nbody):
            k = b
            while k > 0 and k != root:
                k = int(m.body_parentid[k])
            if k == root:
                bodies.append(b)
        return np.flatnonzero(np.isin(m.geom_bodyid, bodies))

    def drop_configuration(self, arm: str) -> np.ndarray | None:
        """The arm's 7 joints [rad] with the tool over its drop-off bin at ``world.dropoff.release_height``,
        pointing down, on the home configuration's branch (one local IK descent from home): carrying an
        object there swings the arm no wider than going home does. None when the descent does not
        converge (the caller plans to the bin's tool pose instead)."""
        if arm not in self._drop_q:
            from robot.transforms import make_T, rpy_to_matrix

            d = self.cfg.world.dropoff
            x, y = getattr(d, arm)
            ik = self.planner.ik_solver(arm)
            q_full = self.robot.compose(self.home)
            T_home = ik.tcp_pose(self.home[arm], q_full)
            yaw = float(np.arctan2(T_home[1, 0], T_home[0, 0]))
            T = make_T(rpy_to_matrix([np.pi, 0.0, yaw]), [x, y, d.release_height])
            q, ok = ik.track(T, self.home[arm], q_full, time_budget_s=0.2)
            lim = self.robot.limits(arm)
            ok = ok and bool(np.all(q >= lim.lower) and np.all(q <= lim.upper))
            self._drop_q[arm] = np.array(q) if ok else None
        return self._drop_q[arm]

    def deliver(self, arm: str, attached) -> None:
        """Note that ``arm`` released the object it held (its box, a
        :class:`planning.collision_world.AttachedObject`) over its bin."""
        self.delivered[arm].append(2.0 * np.asarray(attached.half_extents, float))

    def pile_top(self, arm: str) -> float:
        """[m] world height the pile in ``arm``'s bin may reach (0: nothing delivered): the objects
        stacked flat (their boxes' shortest extents added) or the longest leaning up on a wall (its
        longest extent), whichever is higher, at most ``PILE_TOP_BELOW_RELEASE`` under the release
        height. From the held-object boxes only: the camera does not see into the bins."""
        boxes = self.delivered[arm]
        if not boxes:
            return 0.0
        d = self.cfg.world.dropoff
        stacked = sum(float(np.min(b)) for b in boxes)
        leaning = max(float(np.max(b)) for b in boxes)
        return min(BIN_WALL + max(stacked, leaning), d.release_height - PILE_TOP_BELOW_RELEASE)

    def at_home(self, arm: str, tol: float = 0.02) -> bool:
        return bool(np.max(np.abs(self.backend.q(arm) - self.home[arm])) <= tol)

    def removed_objects(self) -> list[str]:
        """Objects that have left the table (simulator truth, for the score only): held, fallen below
        the table top, or with no part of their footprint (the top view of their geoms' hull) over the
        clearing area. An object lying at the area's edge with its centre outside it is still on the
        table; one in a bin is not (a 19 cm bottle leaning out of a bin ends 4 cm short of the area)."""
        t = self.cfg.world.table
        out = []
        for name, T in self.backend.object_poses().items():
            held = any(self.backend.held_object(a) == name for a in ("left", "right"))
            if held or T[2, 3] < -0.02:
                out.append(name)
                continue
            p_world = self._hull_points[name] @ T[:3, :3].T + T[:3, 3]
            if not footprint_overlaps(p_world[:, :2], t.x_range, t.y_range):
                out.append(name)
        return out

    def picture_path(self, kind: str) -> Path | None:
        if self.out_dir is None or not self.cfg.mission.pictures:
            return None
        d = self.out_dir / "perception"
        d.mkdir(exist_ok=True)
        return d / f"{kind}_{self.tracker.step:03d}.png"

    # ------------------------------------------------------------------ running
    def tick(self, lockstep: bool = False) -> py_trees.common.Status:
        """One tick of the tree, then the world catches up (see the module docstring). Carries going on
        in the background advance after it."""
        self._awaited.clear()
        commands = self.backend.commands
        self._in_tree_tick = True
        try:
            self.behaviour_tree.tick()
        finally:
            self._in_tree_tick = False
        if self.backend.commands != commands or self._tree_waits_anew:
            # Commands of the tick whose job is waited for below came before that job: they end only
            # the jobs before it.
            self.overlap.decided(self.backend.time_s)
        self._tree_waits_anew = False
        if self._pending is not None:
            self._pending.result()  # a bug in a job raises here
            dt = time.perf_counter() - self._pending_t0 - self._job_pictures_s
            self.pictures_s += self._job_pictures_s
            self._job_pictures_s = 0.0
            self.compute_s += dt
            self.stage_s[self._pending_stage] += dt
            self.overlap.job(dt, self.backend.time_s)
            self._pending = None
        elif lockstep:
            if not self.backend.idle or self.backend.time_s < self._wait_until - 1e-9:
                self.backend.step()
        else:
            # Free-running: step until what the tree waits for is over (its arms' motions and tool
            # commands, a wait, a carry in the background it waits for), in slices so the tree sees a
            # tool command's timeout or a blocked motion as soon as it happens. A carry in the
            # background moves meanwhile; when one of its motions ends, its next step starts at once.
            t_end = self.backend.time_s + RUN_SLICE_S
            while self.backend.time_s < t_end - 1e-9 and self._tree_waits():
                self.backend.step()
                if self.background and any(not self.backend.motion(a).busy and not self.backend.tool(a).busy for a in self.background):
                    self._advance_background()
        self._advance_background()
        return self.tree.status

    def _tree_waits(self) -> bool:
        """Whether the tree waits for the world: a motion or tool command of an arm that carries nothing
        in the background, a wait not over, or a background carry it waits for."""
        b = self.backend
        if b.time_s < self._wait_until - 1e-9 or any(a in self.background for a in self._awaited):
            return True
        return any(b.motion(a).busy or b.tool(a).busy for a in ("left", "right") if a not in self.background)

    def drain_background(self, max_s: float = 30.0) -> None:
        """Let the carries in the background end (the mission is over): step until they have, at most
        ``max_s`` [s] of simulated time."""
        t_end = self.backend.time_s + max_s
        self._advance_background()
        while self.background and self.backend.time_s < t_end:
            self.backend.step()
            self._advance_background()

    def finish(self, reason: str) -> None:
        """Called by the MissionOver leaf."""
        self.done = True
        self.end_reason = reason
        self._bb_set(done=True, end_reason=reason)

    def run(self, max_ticks: int = 1_000_000) -> dict:
        """Tick until the mission is over; returns the summary. A tree that keeps failing without the
        world moving on (the same failure over and over) ends the mission as stuck."""
        ticks = stalled = unseen = 0
        t_progress, seen = self.backend.time_s, self.tracker.step
        while not self.done and ticks < max_ticks:
            status = self.tick()
            ticks += 1
            # A failing leaf whose plan is a job fails every second tick (RUNNING while it plans): the
            # failures count until sim time moves on, whatever the ticks in between returned. Every
            # cycle perceives unless Retract fails: failures without a perception count too.
            if self.backend.time_s != t_progress:
                t_progress, stalled = self.backend.time_s, 0
            elif status is py_trees.common.Status.FAILURE:
                stalled += 1
            if self.tracker.step != seen:
                seen, unseen = self.tracker.step, 0
            elif status is py_trees.common.Status.FAILURE:
                unseen += 1
            if stalled >= MAX_STALLED_TICKS:
                self.finish(f"stuck: {MAX_STALLED_TICKS} failed cycles in a row without progress "
                            f"(last: {self.blackboard.get('/mission/last_failure')})")
            elif unseen >= MAX_UNSEEN_FAILURES:
                self.finish(f"stuck: {MAX_UNSEEN_FAILURES} failed cycles in a row without a perception "
                            f"(last: {self.blackboard.get('/mission/last_failure')})")
        if not self.done:
            self.finish(f"stopped after {ticks} ticks")
        return self.close()

    def close(self) -> dict:
        """Let the carries in the background end, log ``end``, write ``summary.json``, release the
        renderer and the video."""
        self.drain_background()
        self.overlap.decided(self.backend.time_s)
        removed = self.removed_objects()
        self.log.emit("end", reason=self.end_reason, removed=len(removed), removed_objects=sorted(removed),
                      compute_s=round(self.compute_s, 3), stage_s={k: round(v, 3) for k, v in self.stage_s.items()},
                      compute_hidden_s=round(self.overlap.hidden_s, 3))
        self.log.close()
        summary = summarize(self.log.events)
        summary["compute_time_s"] = round(self.compute_s, 2)
        summary["compute_by_stage_s"] = {k: round(v, 2) for k, v in self.stage_s.items()}
        summary["pictures_time_s"] = round(self.pictures_s, 2)
        total = summary["sim_time_s"] + self.compute_s
        summary["mpph_with_compute"] = mpph(summary["successes"], total)
        summary["compute_hidden_s"] = round(self.overlap.hidden_s, 2)
        summary["mpph_pipelined"] = mpph(summary["successes"], total - self.overlap.hidden_s)
        summary["backend"] = self.backend.name
        summary["scorer"] = self.scorer_name
        if self.out_dir is not None:
            write_summary(summary, self.out_dir / "summary.json")
        self.release()
        return summary

    def release(self) -> None:
        """Close the video and the sensor's renderers (on the job thread, whose GL contexts they are)
        and stop that thread; also after a mission that raised: a renderer the garbage collector
        closed later, on another thread, would disturb the contexts of the next mission in the
        process (a sweep's worker runs many)."""
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None
        if not self._released:
            self._released = True
            self._executor.submit(self.sensor.close).result()
            self._executor.shutdown(wait=True)


def make_scorer(name: str, cfg: PgsConfig, model_dir: str | Path | None = None):
    """The proposal scorer ``analytic`` or ``learned`` (the shipped PGS network, or ``model_dir``)."""
    if name == "analytic":
        from perception.scorer import AnalyticScorer

        return AnalyticScorer(cfg)
    from perception.pgsnet.scorer import LearnedScorer, ModelLoadError

    try:
        return LearnedScorer.load(cfg, model_dir)
    except ModelLoadError as e:
        raise MissionError(f"--model: {e}") from None
