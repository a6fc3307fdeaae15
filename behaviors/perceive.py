"""The cycle's first leaves: Retract (arms home, out of view), Perceive, MissionOver, Propose."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from py_trees.common import Status

from behaviors.base import JobLeaf, MissionLeaf, Move, Script, ScriptLeaf, handoff_point
from behaviors.select import with_bin_piles
from planning.collision_world import AllowedRegion
from planning.motion import PlanRequest, PlanStatus

#: [m] an arm whose TCP is lower than this first lifts straight up before going home
SAFE_HEIGHT = 0.12
#: A joint move out of a touch of the table: steps of the way to its goal [-], at most this far [-],
#: this fast [-, of the joint limits]; the goal raises the tool this much [m] (or is home).
ESCAPE_STEP = 0.02
ESCAPE_MAX = 0.3
ESCAPE_SPEED = 0.2
ESCAPE_RISE = 0.05
#: The planner's iteration budget for a way home through the scene seen before the last motion: the
#: bare table is tried next. Ways home take a few tens of iterations when there is one (at most 22 in
#: 36 on seeds 1-8); where the stale scene boxes the arm in (its points where the arm now touches an
#: object it moved) the full budget ran 9-10 s of wall time to no avail.
RETRACT_SEEN_ITERATIONS = 2000


@dataclass
class Perception:
    """One perception step: the sensor capture, the observation, its instances, and which tracked
    object each instance is (instance id -> ``executive.tracking.TrackedObject``); ``captured_at_s``
    [s] the sim time the scene was seen (the capture, or the frame that carried it over); ``reused``:
    this step took up the capture of the one before.

    ``reference_depth`` (H, W) [m]: the ideal depth frame the capture was taken on (None when the
    scene had not settled); ``proposals``: the proposals for this step, once made. A step carried
    over from a capture (the scene is that capture's less the objects taken away since, see
    :mod:`perception.scene_change`) holds the capture's step as ``full`` and the instance ids it
    leaves out as ``removed``. ``partial``: carried over while a carrying arm showed in the view
    (``mission.pick_overlap``); ``hidden``: the instances it covered, not to be picked from this step."""

    capture: object
    observation: object
    segmentation: object
    tracked: dict
    captured_at_s: float
    reused: bool = False
    reference_depth: np.ndarray | None = None
    proposals: object = None
    full: "Perception | None" = None
    removed: tuple[int, ...] = ()
    partial: bool = False
    hidden: tuple[int, ...] = ()


class Retract(ScriptLeaf):
    """Arms in the camera's view go home (out of it) before perceiving; a low arm first lifts
    straight up. An arm already out of the view (e.g. over its drop-off bin) stays where it is."""

    stage = "retract"

    def compute(self) -> Script:
        m = self.mission
        cloud = m.perception.capture.cloud if m.perception is not None else None
        moves = []
        q = m.q_full()

        def plan_home(arm, q_start, seen=True):
            scene = with_bin_piles(m, arm, cloud if seen else None, q_start)
            budget = RETRACT_SEEN_ITERATIONS if seen else None
            return m.plan(PlanRequest(arm, q_start, q_goal=m.home[arm], cloud=scene, seed=m.seed, max_iterations=budget),
                          "retract")

        for arm in ("left", "right"):
            # An arm outside the camera's view may stay; one whose carry goes on in the background is
            # out of it for good.
            if arm in m.background or m.at_home(arm) or not m.arm_in_view(arm):
                continue
            q_arm_start = q
            steps = []
            T = m.robot.fk(q, m.robot.tcp_frame(arm))
            if T[2, 3] < SAFE_HEIGHT:
                up = np.array([0.0, 0.0, SAFE_HEIGHT - T[2, 3]])
                lift = m.plan(PlanRequest(arm, q, stroke=up, cloud=cloud, seed=m.seed,
                                          allow=AllowedRegion(T[:3, 3], 0.08)), "retract-lift")
                if lift.success:
                    steps.append(lift.trajectory)
                    q_arm_start = m.robot.compose({arm: lift.trajectory.q[-1]}, base=q)
            home = plan_home(arm, q_arm_start)
            if not home.success and home.status is PlanStatus.START_IN_COLLISION and not steps:
                # Left touching the table (a motion stopped short, e.g. when a held object slipped) where
                # no straight lift can follow: a short joint move toward home first gets it clear.
                escape = self._escape(arm, q_arm_start, cloud)
                if escape is not None:
                    steps.append(escape)
                    q_arm_start = m.robot.compose({arm: escape.q[-1]}, base=q)
                    home = plan_home(arm, q_arm_start)
            if not home.success:  # the scene seen before the last motion may be stale: try the bare table
                home = plan_home(arm, q_arm_start, seen=False)
            if not home.success:
                return Script(failure=("retract", f"{arm} arm: {home.reason}"))
            steps.append(home.trajectory)
            moves.append(steps)
        # Arms move together, lift first.
        script = Script()
        for k in range(max((len(s) for s in moves), default=0)):
            trajs = [s[k] if k < len(s) else None for s in moves]
            trajs = [t for t in trajs if t is not None]
            script.steps.append(Move(trajs, label="retract"))
        if m.cfg.mission.retract_overlap and len(moves) == 1:
            # One arm going home: once the rest of its way keeps out of the camera's view, it goes on
            # in the background and the cycle perceives meanwhile.
            arm = moves[0][0].arm
            script.data.update(arm=arm, handoff=handoff_point(m, arm, moves[0]))
        return script

    def update(self) -> Status:
        status = super().update()
        if not self.handoff_due(status):
            return status
        m, arm = self.mission, self._runner.script.data["arm"]
        t_handoff = m.backend.time_s

        def on_done(ok: bool, reason: str) -> None:
            # Stopped on the way (out of view): the arm stays there; the next Retract moves it if the
            # cycle needs it out of the way, and the next plan of it starts where it is.
            if not ok:
                m.log.emit("failure", stage=self.stage, reason=f"{arm} arm: {reason}", leaf=self.name,
                           background_s=round(m.backend.time_s - t_handoff, 3))

        self.feedback_message = f"the {arm} arm goes on home in the background"
        return self.to_background(arm, on_done)

    def _escape(self, arm: str, q: np.ndarray, cloud):
        """A slow joint move from ``q`` (full configuration) to the first configuration clear of
        everything, toward home or toward an IK solution with the tool ``ESCAPE_RISE`` higher (whichever
        gets the tool higher), when on the way only the table or the robot's body is touched (a carried
        object caught on the body left the arm against it); None when there is none."""
        m = self.mission
        t0 = time.perf_counter()
        idx = m.robot.q_indices(arm)
        checker = m.planner.world(cloud, q).checker(arm)

        def only_table(q_full) -> bool:
            return all("table" in pair or any(name.startswith("yumi_body") for name in pair) for pair in checker.collisions(q_full))

        if not only_table(q):
            return None  # touching something else than the table: not for a blind move
        qa = q[idx]
        goals = [m.home[arm]]
        T = m.robot.fk(q, m.robot.tcp_frame(arm))
        T_up = T.copy()
        T_up[2, 3] += ESCAPE_RISE
        up = m.planner.ik_solver(arm).solve(T_up, q, np.random.default_rng(m.seed))
        if up.success:
            goals.append(np.asarray(up.q, float))
        best = None  # (tool height [m], arm joints)
        qt = q.copy()
        for goal in goals:
            for t in np.arange(ESCAPE_STEP, ESCAPE_MAX + 1e-9, ESCAPE_STEP):
                qt[idx] = qa + t * (goal - qa)
                if checker.is_valid(qt):
                    z = float(m.robot.fk(qt, m.robot.tcp_frame(arm))[2, 3])
                    if best is None or z > best[0]:
                        best = (z, qt[idx].copy())
                    break
                if not only_table(qt):
                    break
        if best is None:
            return None
        res = m.planner.retimer(arm, "ruckig", ESCAPE_SPEED).retime(np.vstack([qa, best[1]]))
        if not res.success:
            return None
        m.log_plan(arm, "retract-escape", True, (time.perf_counter() - t0) * 1000.0, res.trajectory)
        return res.trajectory


class Perceive(MissionLeaf):
    """Wait until the scene is still (two depth frames ``settle_interval_s`` apart agree), capture the
    depth sensor, segment the cloud into instances, match them to remembered objects. When no sim time
    has passed since the latest capture (the cycle moved nothing: its selection gave an object up),
    the scene is the one captured then: that capture and its instances are matched again, at once.

    With ``mission.carry_over``, a still frame that differs from the latest capture's only where
    instances were taken away (the picked object, one knocked off the table), the table showing
    there now, carries that capture over: its instances, points and proposals less the removed ones'
    (no capture, segmentation or proposals: about 1.1 s of compute a pick). Anything else that
    changed, or nothing taken away since the step before (a failed attempt that moved nothing), a new
    capture.

    With ``mission.pick_overlap`` a carry may go on in the background with its arm still in the view
    (``Mission.carries_in_view``). The frames then leave out the pixels that arm and its held object
    cover (``Mission.carry_pixels``), and the latest capture is carried over when the rest shows only
    removals (the carried object counts as one): a ``partial`` step, its ``hidden`` instances those the
    arm covers. Anything else waits until the arm has left the view, then captures."""

    def initialise(self) -> None:
        m = self.mission
        self._last_depth = None
        self._last_mask = None
        self._frames = 0
        self._resume_at = None
        self._capturing = False
        self._change = None
        # Sim time has not moved since the latest capture: the scene is the one captured then.
        self._reuse = (m.perception is not None and m.perception.captured_at_s == m.backend.time_s
                       and not (m.perception.partial and m.need_full_view))
        self._shown = [] if self._reuse else m.carries_in_view()  # carrying arms left out of the frames
        self._watched = list(self._shown)  # their carries must not end short of the view's edge
        # The objects they carry (instance ids of the latest capture): taken away, whatever the frames show.
        self._taken = tuple(m.background[a].instance for a in self._shown if m.background[a].instance is not None)
        self._future = None
        if self._reuse:
            return
        if self._shown and (m.need_full_view or not self._may_carry_over()):
            self._wait_for_view()
        else:
            self._future = m.submit(self._frame, "sensing")

    def _frame(self):
        """An ideal depth frame and the pixels the carrying arms cover in it (None when there are none).
        A job: it runs before the carries in the background advance again, so ``_shown`` holds only
        arms whose carry goes on."""
        m = self.mission
        if not self._shown:
            return m.sensor.render_depth(), None
        return m.sensor.render_depth(), m.carry_pixels(self._shown)

    def _may_carry_over(self) -> bool:
        m = self.mission
        if not m.cfg.mission.carry_over or m.perception is None:
            return False
        full = m.perception.full or m.perception
        return full.reference_depth is not None and full.proposals is not None

    def _wait_for_view(self) -> None:
        """Perceive the usual way once the carrying arms have left the camera's view."""
        m = self.mission
        until = max((m.background[a].in_view_until_s for a in self._shown if a in m.background), default=m.backend.time_s)
        self._shown, self._frames, self._last_depth, self._last_mask = [], 0, None, None
        self._capturing, self._future = False, None
        self._resume_at = m.wait_sim(max(until - m.backend.time_s, 0.0))

    def _capture(self, depth: np.ndarray | None) -> Perception:
        """A new capture; ``depth``: the still ideal frame it is taken on (None: not still)."""
        from perception.observation import Observation

        m = self.mission
        # The simulator's object ids per pixel only for a scorer that reads them (the oracle segmentation).
        capture = m.sensor.capture(m.rng, object_ids=m.scorer.needs_object_ids)
        obs = Observation.from_capture(capture)
        seg = m.scorer.segment(obs)
        tracked = m.tracker.update({inst.id: np.asarray(inst.centroid, float) for inst in seg.instances})
        return Perception(capture, obs, seg, tracked, m.backend.time_s, reference_depth=depth)

    def _carry_over(self, depth: np.ndarray, hidden: np.ndarray | None = None) -> Perception | None:
        """The latest capture less the instances taken away since, when that is all that changed
        (``depth``: the still ideal frame now; ``hidden``: the pixels carrying arms cover in it, None:
        none); None when a new capture is needed."""
        from perception.cloud import table_volume_mask
        from perception.scene_change import scene_change, without_instances

        m = self.mission
        cfg = m.cfg.mission
        latest = m.perception
        if not cfg.carry_over or latest is None:
            return None
        full = latest.full or latest
        if full.reference_depth is None or full.proposals is None:
            return None
        seg = full.segmentation
        xyz_ref, xyz_now = m.sensor.world_points(full.reference_depth), m.sensor.world_points(depth)
        table, sensor = m.cfg.world.table, m.cfg.sensor
        region = (table_volume_mask(xyz_ref, table, sensor.crop_z, sensor.crop_margin)
                  | table_volume_mask(xyz_now, table, sensor.crop_z, sensor.crop_margin))
        taken = self._taken if hidden is not None else ()
        change = scene_change(full.reference_depth, depth, xyz_ref, xyz_now, full.capture.cloud_pixel, seg.labels, seg.table_normal,
                              seg.table_offset, cfg.settle_depth_change, m.cfg.proposals.segmentation.table_distance,
                              cfg.carry_over_fraction, cfg.carry_over_radius, cfg.carry_over_moved_fraction, region,
                              hidden=hidden, taken=taken)
        self._change = change
        if not change.only_removals(cfg.settle_max_pixels) or not set(change.removed) > set(latest.removed):
            # Something else moved, or nothing was taken away since the latest step (an attempt that
            # failed without moving anything): a new capture, with new noise, gives new proposals.
            return None
        capture, obs, seg2, props = without_instances(full.capture, full.observation, seg, full.proposals, change.removed)
        tracked = m.tracker.update({inst.id: np.asarray(inst.centroid, float) for inst in seg2.instances})
        return Perception(capture, obs, seg2, tracked, m.backend.time_s, proposals=props, full=full, removed=change.removed,
                          partial=hidden is not None, hidden=change.hidden)

    def _carry_or_capture(self, depth: np.ndarray) -> Perception:
        return self._carry_over(depth) or self._capture(depth)

    def _arm_stopping(self) -> bool:
        """Whether an arm that a failed carry in the background handed back is still coming to rest (its
        watch saw the object slip and stopped it): what the cycle plans next starts where it rests."""
        m = self.mission
        return any(m.backend.motion(a).busy for a in m.off_plan if a not in m.background)

    def update(self) -> Status:
        m = self.mission
        cfg = m.cfg.mission
        ended = [a for a in self._watched if a not in m.background and a in m.carries_failed]
        if ended:
            # A carry that may have shown in the view failed: its arm is where it stopped; the cycle
            # begins again (Retract).
            self._watched = []
            return self.fail("perceive", f"the {ended[0]} arm's carry ended in the camera's view")
        if self._arm_stopping():
            # The runner steps the world while that arm moves; the scene is perceived anew after it.
            if self._reuse:
                self._reuse, self._resume_at = False, m.backend.time_s
            return Status.RUNNING
        if self._reuse:
            p = m.perception
            tracked = m.tracker.update({inst.id: np.asarray(inst.centroid, float) for inst in p.segmentation.instances})
            return self.finish(replace(p, tracked=tracked, reused=True))
        if self._future is None:  # waiting for the scene to settle
            if m.backend.time_s < self._resume_at - 1e-9:
                return Status.RUNNING
            # Carries that have left the view (or ended) meanwhile are no longer left out of the frames.
            self._shown = [a for a in self._shown if a in m.carries_in_view()]
            self._future = m.submit(self._frame, "sensing")
            return Status.RUNNING
        if not self._future.done():
            return Status.RUNNING
        if self._capturing:
            perception = self._future.result()
            if perception is None:  # taken with a carrying arm in the view, and more changed than removals
                self._wait_for_view()
                return Status.RUNNING
            return self.finish(perception)
        depth, mask = self._future.result()
        self._frames += 1
        still = False
        if self._last_depth is not None:
            changed = np.abs(depth - self._last_depth) > cfg.settle_depth_change
            if m.background:
                # An arm carrying to its bin moves in the image, outside the view of the table volume.
                changed &= self._volume_pixels(depth)
            if mask is not None:
                changed &= ~(mask | self._last_mask)
            still = np.count_nonzero(changed) <= cfg.settle_max_pixels
        if self._shown and (still or self._frames >= cfg.settle_max_frames):
            if not still:
                self._wait_for_view()
                return Status.RUNNING
            self._capturing = True
            hidden = mask | self._last_mask
            self._future = m.submit(lambda: self._carry_over(depth, hidden), "sensing")
            return Status.RUNNING
        if still or self._frames >= cfg.settle_max_frames:
            self._capturing = True
            self._future = m.submit((lambda: self._carry_or_capture(depth)) if still else (lambda: self._capture(None)), "sensing")
            return Status.RUNNING
        self._last_depth, self._last_mask = depth, mask
        self._future = None
        self._resume_at = m.wait_sim(cfg.settle_interval_s)
        return Status.RUNNING

    def _volume_pixels(self, depth: np.ndarray) -> np.ndarray:
        """(H, W) bool: the pixels that see the table volume in ``depth`` or in the frame before."""
        from perception.cloud import table_volume_mask

        m = self.mission
        table, sensor = m.cfg.world.table, m.cfg.sensor
        mask = m.sensor.table_top_pixels().copy()
        for d in (depth, self._last_depth):
            mask |= table_volume_mask(m.sensor.world_points(d), table, sensor.crop_z, sensor.crop_margin)
        return mask

    def finish(self, perception: Perception) -> Status:
        m = self.mission
        m.off_plan.clear()  # what is planned from now on starts where the arms are (or their carries end)
        m.carries_failed.clear()
        if not perception.partial:
            m.need_full_view = False
        m.perception = perception
        m.proposals = perception.proposals  # a step that took up or carried over a capture has them
        m.action = m.push_action = None
        m.wanted = None
        m.out_of_reach = []
        left = sum(1 for o in perception.tracked.values() if not o.given_up)
        m.note(cycle=m.tracker.step, objects_left=left, action="", target="")
        m.log.emit("perceive", points=int(len(perception.capture.cloud)), instances=len(perception.segmentation.instances),
                   active=left, given_up=sum(1 for o in perception.tracked.values() if o.given_up), frames=self._frames,
                   **self._change_fields(perception))
        return Status.SUCCESS

    def _change_fields(self, perception: Perception) -> dict:
        """The perceive event's extra fields: whether the step took up or carried over a capture, or why
        the scene needed a new one."""
        if perception.reused:
            return {"reused": True}
        if perception.full is not None:
            extra = {"partial": True, "hidden_instances": list(perception.hidden)} if perception.partial else {}
            return {"carried_over": True, "removed_instances": list(perception.removed), **extra}
        c = self._change
        if c is None:
            return {}
        return {"scene_change": {"removed": list(c.removed), "moved": list(c.moved), "unexplained_pixels": c.unexplained,
                                 "changed_pixels": c.changed}}


class MissionOver(MissionLeaf):
    """SUCCESS (and the mission ends) when the attempt budget is spent, the table is clear, or only
    given-up objects are left; FAILURE otherwise (keep working)."""

    def update(self) -> Status:
        m = self.mission
        tracked = m.perception.tracked if m.perception is not None else {}
        active = [o for o in tracked.values() if not o.given_up]
        partial = m.perception is not None and m.perception.partial
        if not active and tracked and not partial and m.attempts + m.attempts_open() < m.budget:
            revived = m.tracker.revive(m.cfg.mission.max_revivals)
            if revived:
                m.log.emit("give_up", revived=len(revived), reason="taken up again: the scene changed since they were given up")
                active = revived
        attempts = m.attempts + m.attempts_open()  # a carry in the background has begun its attempt
        if attempts < m.budget and partial and not active:
            # Seen with a carrying arm in the view: whether the table is clear waits for the whole view.
            m.need_full_view = True
            self.feedback_message = "nothing to pick in what the carrying arm leaves in view"
            return Status.FAILURE
        if attempts >= m.budget:
            m.finish(f"attempt budget spent ({attempts}/{m.budget})")
        elif not tracked:
            m.finish("table clear")
        elif not active:
            m.finish(f"only given-up objects left ({len(tracked)})")
        else:
            return Status.FAILURE
        self.feedback_message = m.end_reason
        return Status.SUCCESS


class Propose(JobLeaf):
    """Grasp, suction and push proposals for the latest perception (only the method's actions); those
    of the capture before when the perception took it up again (the same scene)."""

    job_stage = "proposals"

    def compute(self):
        m = self.mission
        p = m.perception
        if p.proposals is not None:
            return p.proposals  # taken up or carried over: that capture's proposals (and no new picture)
        reachable = m.reach.reachable if m.method.push else None
        props = m.scorer.score(p.observation, reachable=reachable, rng=m.rng, segmentation=p.segmentation)
        path = m.picture_path("proposals")
        if path is not None:
            from perception.proposal_drawing import draw_proposals

            len(props.pushes)  # the picture shows the pushes: made now (proposals' compute), not when selected
            t0 = time.perf_counter()
            draw_proposals(props, p.observation, path, top_k=m.cfg.proposals.draw_top_k, cup_radius=m.cfg.robot.suction_cup_radius)
            m.book_picture(time.perf_counter() - t0)
        return props

    def finish(self, props) -> Status:
        m = self.mission
        m.proposals = props
        m.perception.proposals = props
        made = getattr(props.pushes, "made", True)  # pushes not read yet are made only if a push is selected
        self.feedback_message = (f"{len(props.grasps)} grasps, {len(props.suctions)} suctions"
                                 + (f", {len(props.pushes)} pushes" if made else ", pushes when needed"))
        return Status.SUCCESS
