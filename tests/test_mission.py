"""Clearing missions end to end (kinematic and MuJoCo backends) and the mission CLI."""

import json
from pathlib import Path

import numpy as np
import pytest

from executive.cli import main
from executive.events import read_events
from executive.metrics import summarize

SCENE = Path(__file__).parent / "data" / "three_objects.yaml"
INTERFACE_FIELDS = ("method", "seed", "objects", "removed", "attempts", "successes", "pushes", "success_rate",
                    "completion_rate", "sim_time_s", "wall_time_s", "mpph_sim", "failures")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def kinematic_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("kinematic")
    assert main(["clear", "--scene", str(SCENE), "--backend", "kinematic", "--out", str(out)]) == 0
    return out


def test_kinematic_mission_clears_three_objects_with_the_right_tools(kinematic_run):
    summary = json.loads((kinematic_run / "summary.json").read_text())
    assert summary["removed"] == 3 and summary["completion_rate"] == 1.0
    assert summary["attempts"] <= 4
    events = read_events(kinematic_run / "mission.jsonl")
    picks = {e["object"]: e["action"] for e in events if e["event"] == "attempt" and e["success"]}
    assert picks["flat_box"] == "suction"  # wider than the gripper opens
    assert picks["dowel"] == "grasp"  # narrower than the cup
    assert summary["end_reason"] == "table clear"
    # Compute hidden behind motions the robot was given before it is part of the compute, and the
    # pipelined figure is never below the serial one.
    assert 0.0 <= summary["compute_hidden_s"] <= summary["compute_time_s"]
    assert summary["mpph_pipelined"] >= summary["mpph_with_compute"] > 0.0


def test_compute_overlap_hides_jobs_only_behind_what_the_robot_was_given_before_them():
    """``ComputeOverlap``: the sim time after a block of jobs until the next decision (a command, a
    wait) is what a real robot went on with meanwhile; that much of the block, at most all of it, is
    hidden."""
    from executive.mission import ComputeOverlap

    o = ComputeOverlap()
    o.job(0.4, 1.0)
    o.decided(1.0)  # the jobs' result used at once: nothing hidden
    assert o.hidden_s == 0.0
    o.job(0.3, 2.0)
    o.job(0.2, 2.0)  # no sim time between them: one block of 0.5 s
    o.decided(2.3)  # 0.3 s of a motion given before the jobs went on first
    assert o.hidden_s == pytest.approx(0.3)
    o.job(0.2, 3.0)
    o.decided(4.0)  # a longer motion: the whole block hidden
    assert o.hidden_s == pytest.approx(0.5)
    o.job(0.1, 5.0)
    o.job(0.1, 5.5)  # 0.5 s passed between: the first block hides 0.1 s ...
    o.decided(5.5)  # ... the second nothing
    assert o.hidden_s == pytest.approx(0.6)
    o.decided(9.0)  # no jobs since: nothing changes
    assert o.hidden_s == pytest.approx(0.6)


def test_each_lift_goes_on_up_to_the_carry_height(kinematic_run):
    """``mission.lift_to_carry_height``: one straight motion from the grasp to the carry's height, so
    the carry plans no climb of its own (a line under 5 mm is no motion)."""
    events = read_events(kinematic_run / "mission.jsonl")
    plans = [e for e in events if e["event"] == "plan" and e["ok"]]
    lifts = [e for e in plans if e["purpose"] == "lift"]
    assert len(lifts) >= 3
    assert not [e for e in plans if e["purpose"] == "place-up"]


def _top_down_hand(tip_height_m: float, gripper) -> np.ndarray:
    """T_world_tcp of a hand pointing straight down whose fingertips are ``tip_height_m`` over the table."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[2, 3] = tip_height_m + gripper.tip_z
    return T


def test_grip_depth_is_the_objects_part_between_the_pads():
    from behaviors.select import _gripper, grip_depth

    g = _gripper()
    T = _top_down_hand(0.001, g)
    # A wire clip 3 mm high lying flat, its two wires 18 mm apart across the closing axis: 2 mm in the pads.
    clip = np.array([[x, y, 0.003] for x in np.linspace(-0.03, 0.03, 13) for y in (-0.009, 0.009)])
    assert grip_depth(clip, T, 0.02, g) == pytest.approx(0.002, abs=1e-9)
    # A 60 mm tall box 30 mm wide: its top is above the palm face, so the pads hold it all along.
    box = np.array([[x, y, 0.06] for x in np.linspace(-0.02, 0.02, 5) for y in np.linspace(-0.015, 0.015, 5)])
    assert grip_depth(box, T, 0.034, g) == pytest.approx(g.closing_depth)
    # Points outside the closing region (beyond the pads' width, or outside the opening) are not held.
    beside = clip + np.array([0.0, 0.03, 0.0])
    assert grip_depth(beside, T, 0.02, g) == float("inf")
    assert grip_depth(np.zeros((0, 3)), T, 0.02, g) == float("inf")
    # Tilted by 30 deg about the closing axis, the same part of the hand holds the same points.
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    Tt = T.copy()
    Tt[:3, :3] = R @ T[:3, :3]
    pts_local = (clip - T[:3, 3]) @ T[:3, :3]
    assert grip_depth(Tt[:3, 3] + pts_local @ Tt[:3, :3].T, Tt, 0.02, g) == pytest.approx(0.002, abs=1e-9)


def test_a_shallow_grip_carries_gently_and_a_deep_one_at_the_carry_speed():
    from types import SimpleNamespace

    from behaviors.pick import carry_limits
    from executive.config import load_config

    cfg = load_config()
    m = SimpleNamespace(cfg=cfg)
    c = cfg.mission
    shallow = SimpleNamespace(kind="grasp", grip_depth_m=0.5 * c.shallow_grip.depth_m)
    deep = SimpleNamespace(kind="grasp", grip_depth_m=2.0 * c.shallow_grip.depth_m)
    suction = SimpleNamespace(kind="suction", grip_depth_m=float("inf"))
    assert carry_limits(m, deep) == {"speed": c.carry_speed.grasp, "velocity": c.carry_velocity.grasp}
    assert carry_limits(m, shallow) == {"speed": min(c.carry_speed.grasp, c.shallow_grip.speed),
                                        "velocity": min(c.carry_velocity.grasp, c.shallow_grip.velocity)}
    assert carry_limits(m, shallow)["speed"] < carry_limits(m, deep)["speed"]
    assert carry_limits(m, suction) == {"speed": c.carry_speed.suction, "velocity": c.carry_velocity.suction}
    off = load_config(overrides={"mission": {"shallow_grip": {"depth_m": 0.0}}})
    assert carry_limits(SimpleNamespace(cfg=off), shallow) == carry_limits(m, deep)


def test_summary_is_recomputed_from_the_event_log(kinematic_run):
    summary = json.loads((kinematic_run / "summary.json").read_text())
    events = read_events(kinematic_run / "mission.jsonl")
    again = summarize(events)
    for key in INTERFACE_FIELDS:
        assert again[key] == summary[key], key
    for e in events:
        assert {"t_sim", "t_wall", "event"} <= set(e)
    kinds = [e["event"] for e in events]
    assert kinds[0] == "start" and kinds[-1] == "end"
    assert {"perceive", "select", "plan", "attempt"} <= set(kinds)
    assert all(b["t_sim"] >= a["t_sim"] for a, b in zip(events, events[1:]))
    assert list((kinematic_run / "perception").glob("proposals_*.png"))


@pytest.fixture(scope="module")
def pick_overlap_run(tmp_path_factory):
    """The three-object kinematic mission with ``mission.pick_overlap`` on."""
    out = tmp_path_factory.mktemp("pick_overlap")
    cfg = out / "pick_overlap.yaml"
    cfg.write_text("mission:\n  pick_overlap: true\n")
    assert main(["clear", "--scene", str(SCENE), "--backend", "kinematic", "--config", str(cfg), "--out", str(out)]) == 0
    return out


def test_with_pick_overlap_the_other_arm_picks_while_a_carry_goes_on(pick_overlap_run, kinematic_run):
    """``mission.pick_overlap``: each carry goes on in the background from its start; the next cycle
    takes up the capture with the carrying arm's pixels left out (a ``partial`` perception) and the
    other arm's pick is selected before that carry has ended. The table is cleared as without it, in
    less sim time; the summary agrees with the event log."""
    events = read_events(pick_overlap_run / "mission.jsonl")
    summary = json.loads((pick_overlap_run / "summary.json").read_text())
    assert summary["removed"] == 3 and summary["end_reason"] == "table clear"
    partial = [e for e in events if e["event"] == "perceive" and e.get("partial")]
    assert partial and all(e.get("carried_over") for e in partial)
    places = [e for e in events if e["event"] == "place" and e.get("background_s", 0.0) > 0.0]
    overlapped = [e for e in events if e["event"] == "select" and e.get("arm") is not None
                  and any(p["arm"] != e["arm"] and p["t_sim"] - p["background_s"] < e["t_sim"] < p["t_sim"] for p in places)]
    assert overlapped
    base = json.loads((kinematic_run / "summary.json").read_text())
    assert summary["sim_time_s"] < base["sim_time_s"]
    again = summarize(events)
    for key in INTERFACE_FIELDS:
        assert again[key] == summary[key], key


@pytest.fixture(scope="module")
def overlap_run(tmp_path_factory):
    """The three-object kinematic mission with ``mission.place_overlap`` on (and the lift stopping at
    ``mission.lift_height``: with the lift going on up to the carry's height, no selection of the other
    arm falls within a background carry in this small scene; not traced further; likewise the table
    volume cropped at the table's edges: 3 cm beyond them, the default, the carries leave the view
    later and none overlaps a selection of the other arm here)."""
    out = tmp_path_factory.mktemp("overlap")
    cfg = out / "overlap.yaml"
    cfg.write_text("mission:\n  place_overlap: true\n  lift_to_carry_height: false\nsensor:\n  crop_margin: 0.0\n")
    assert main(["clear", "--scene", str(SCENE), "--backend", "kinematic", "--config", str(cfg), "--out", str(out)]) == 0
    return out


def test_without_place_overlap_every_carry_ends_before_the_next_cycle(kinematic_run):
    events = read_events(kinematic_run / "mission.jsonl")
    assert not any("background_s" in e for e in events)


def test_a_carry_out_of_view_goes_on_while_the_next_cycle_acts(overlap_run):
    """With ``mission.place_overlap`` a carry that has left the camera's view goes on in the
    background: the next cycle perceives and selects the other arm's pick before that carry's
    attempt is logged, and its place event says how long it went on; the summary still agrees with
    the event log."""
    kinematic_run = overlap_run
    events = read_events(kinematic_run / "mission.jsonl")
    places = [e for e in events if e["event"] == "place" and e.get("background_s", 0.0) > 0.0]
    assert places
    attempts = [e for e in events if e["event"] == "attempt"]
    overlapped = 0
    for place in places:
        attempt = next(a for a in reversed(attempts) if a["arm"] == place["arm"] and a["t_sim"] <= place["t_sim"])
        begun = [e for e in events if e["event"] == "select" and e.get("arm") not in (None, place["arm"])
                 and place["t_sim"] - place["background_s"] <= e["t_sim"] < attempt["t_sim"]]
        overlapped += bool(begun)
    assert overlapped >= 1
    summary = json.loads((kinematic_run / "summary.json").read_text())
    assert summary["attempts"] == len(attempts) and summary["removed"] == 3
    again = summarize(events)
    for key in INTERFACE_FIELDS:
        assert again[key] == summary[key], key
    assert all(b["t_sim"] >= a["t_sim"] for a, b in zip(events, events[1:]))


@pytest.fixture(scope="module")
def mujoco_run(tmp_path_factory):
    """The three-object mission in MuJoCo, recording per grasp approach the fingers' widest gap while the
    arm moved (ticks of the leaf while its motion runs), the width the approach was checked with, and whether they opened on the way; and the
    gap of every gripper release (the held width and the commanded opening)."""
    from behaviors.pick import Approach, Place
    from behaviors.select import preopen_width

    out = tmp_path_factory.mktemp("mujoco")
    approaches, releases = [], []
    approach_update, approach_compute, place_release = Approach.update, Approach.compute, Place._finger_release

    def compute(self):
        script = approach_compute(self)
        a = self.mission.action
        if a.kind == "grasp":
            approaches.append({"checked": preopen_width(self.mission, a.arm, a.width), "widest": 0.0,
                               "together": type(script.steps[0]).__name__ == "Together"})
        return script

    def update(self):
        a = self.mission.action
        if a.kind == "grasp" and approaches and self.mission.backend.motion(a.arm).busy:
            rec = approaches[-1]
            rec["widest"] = max(rec["widest"], self.mission.backend.tool(a.arm).finger_width_m)
        return approach_update(self)

    def finger_release(self, arm):
        command = place_release(self, arm)
        backend, max_opening = self.mission.backend, self.mission.tools[arm].max_opening

        def recorded():
            held = backend.tool(arm).finger_width_m
            command()
            releases.append((held, backend.tool(arm).commanded_width_m, max_opening))

        return recorded

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Approach, "compute", compute)
        mp.setattr(Approach, "update", update)
        mp.setattr(Place, "_finger_release", finger_release)
        assert main(["clear", "--scene", str(SCENE), "--backend", "mujoco", "--out", str(out)]) == 0
    return out, approaches, releases


def test_short_mujoco_mission_clears_the_table(mujoco_run):
    out = mujoco_run[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["removed"] == 3, summary
    assert summary["success_rate"] >= 0.75
    # The proposal pictures (drawn by default) are booked apart from the compute they show.
    assert summary["pictures_time_s"] > 0.0 and any((out / "perception").glob("proposals_*.png"))
    assert summary["wall_time_s"] < summary["sim_time_s"] + summary["compute_time_s"] + summary["pictures_time_s"]
    events = read_events(out / "mission.jsonl")
    held = [e["object"] for e in events if e["event"] == "attempt" and e["success"]]
    assert set(held) == {"cube", "flat_box", "dowel"}
    assert not [e for e in events if e.get("purpose") == "place-clear"]  # only after a stop on a bin's pile


def test_fingers_are_never_wider_on_an_approach_than_it_was_checked_with(mujoco_run):
    """The release opens the fingers only a little wider than the held object; the next grasp's
    approach opens them on the way when that grasp is wider (the approach is checked with the fingers
    at the grasp's pre-opening, so on the way they may be narrower than that, never wider)."""
    from executive.config import load_config

    _, approaches, releases = mujoco_run
    cfg = load_config()
    assert releases and approaches
    for held, commanded, max_opening in releases:
        assert commanded == pytest.approx(min(max_opening, held + cfg.mission.release_opening), abs=1e-6)
    for rec in approaches:
        assert rec["widest"] <= rec["checked"] + cfg.control.gripper.width_tolerance_m, rec

BAD = [
    (["clear", "--method", "shake"], "--method: 'shake' is not valid (valid: pgs, grasp-suction, grasp-only, suction-only)"),
    (["clear", "--scorer", "oracle"], "--scorer: 'oracle' is not valid (valid: analytic, learned)"),
    (["clear", "--objects", "0"], "--objects: must be in [1, 60], got 0"),
    (["clear", "--max-attempts", "0"], "--max-attempts: must be at least 1, got 0"),
    (["clear", "--video", "run.avi"], "must be an .mp4 file"),
    (["clear", "--backend", "ros"], "robot.backend: 'ros' is not valid (valid: "),
    (["clear", "--scene", "no/such/scene.yaml"], "no/such/scene.yaml"),
    (["clear", "--objects", "2", "--backend", "kinematic", "--scorer", "learned", "--model", "no/such/model"],
     "--model: no/such/model: no prehensile.pt"),
]


@pytest.mark.parametrize("argv,message", BAD)
def test_bad_mission_flags_give_one_line(capsys, tmp_path, argv, message):
    code, out, err = run(capsys, *argv, "--out", tmp_path)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pgs: error:") and message in lines[0], err


def test_tick_prints_the_tree_and_stops_at_a_node(capsys, tmp_path):
    code, out, err = run(capsys, "tick", "--scene", SCENE, "--backend", "kinematic", "--until", "Propose", "--out", tmp_path)
    assert code == 0, err
    assert "--- tick 1" in out and "Mission" in out and "reached Propose" in out
    assert "/mission/cycle: 0 -> 1" in out
    assert (tmp_path / "mission.jsonl").exists() and (tmp_path / "summary.json").exists()


def test_tick_unknown_node_is_one_line(capsys, tmp_path):
    code, _, err = run(capsys, "tick", "--scene", SCENE, "--backend", "kinematic", "--until", "Dance", "--out", tmp_path)
    assert code == 2 and "--until: no node 'Dance' in the tree (valid: Retract, Perceive," in err


def test_tree_renders_without_a_robot(capsys, tmp_path):
    code, out, _ = run(capsys, "tree", "--render", tmp_path, "--method", "grasp-only")
    assert code == 0
    assert {p.name for p in tmp_path.iterdir()} == {"tree.dot", "tree.png", "tree.svg"}
    assert "SelectPush" not in (tmp_path / "tree.dot").read_text()  # no push branch without push


def test_a_retract_that_always_fails_ends_the_mission_as_stuck(tmp_path, monkeypatch):
    """A failing leaf whose plan is a job fails every second tick (RUNNING while it plans); a Retract
    that can never plan, without sim time moving, must still end the mission (it used to tick forever)."""
    from behaviors.base import Script
    from behaviors.perceive import Retract

    monkeypatch.setattr(Retract, "compute", lambda self: Script(failure=("retract", "right arm: start configuration in collision")))
    assert main(["clear", "--scene", str(SCENE), "--backend", "kinematic", "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["end_reason"].startswith("stuck: 20 failed cycles in a row without progress"), summary["end_reason"]
    assert summary["removed"] == 0


def test_retract_escapes_a_touch_of_the_table():
    """An arm left with a fingertip on the table, where the straight lift is refused (its start is in
    collision): Retract's escape is a joint move to a configuration clear of everything, the tool
    higher than before, touching nothing but the table on the way."""
    import numpy as np

    from behaviors.perceive import Retract
    from executive.config import load_config
    from executive.mission import Mission
    from planning.ik import PinocchioIK
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    arm = "right"
    q = m.q_full()
    T = make_T(rpy_to_matrix([np.pi, 0.0, 0.0]), [0.35, -0.15, 0.002])  # fingertips 2 mm over the table
    ik = PinocchioIK(m.robot, arm).solve(T, q, np.random.default_rng(0))  # no collision test
    assert ik.success
    q[m.robot.q_indices(arm)] = ik.q
    checker = m.planner.world(None, q).checker(arm)
    assert not checker.is_valid(q) and all("table" in pair for pair in checker.collisions(q))
    escape = Retract("Retract", m)._escape(arm, q, None)
    assert escape is not None
    q_end = q.copy()
    q_end[m.robot.q_indices(arm)] = escape.q[-1]
    assert checker.is_valid(q_end)
    assert m.robot.fk(q_end, m.robot.tcp_frame(arm))[2, 3] > T[2, 3] + 0.005
    for s in np.linspace(0.0, 1.0, 11):
        qs = q.copy()
        qs[m.robot.q_indices(arm)] = ik.q + s * (escape.q[-1] - ik.q)
        assert all("table" in pair for pair in checker.collisions(qs))
    m.close()


def test_retract_gives_the_seen_scene_a_short_budget_then_plans_on_the_bare_table(monkeypatch):
    """Retract's way home goes through the scene seen before the last motion first, with a short
    iteration budget (that scene may box in an arm that has moved an object since: the full budget ran
    for seconds there to no avail), then over the bare table with the planner's whole budget."""
    from dataclasses import replace

    import numpy as np

    from behaviors.perceive import RETRACT_SEEN_ITERATIONS, Retract
    from executive.config import load_config
    from executive.mission import Mission
    from planning.ik import PinocchioIK
    from planning.motion import PlanStatus
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    assert RETRACT_SEEN_ITERATIONS < cfg.planning.planner.max_iterations
    arm = "right"
    q = m.q_full()
    T = make_T(rpy_to_matrix([np.pi, 0.0, 0.0]), [0.40, -0.10, 0.25])  # over the table, in the view
    ik = PinocchioIK(m.robot, arm).solve(T, q, np.random.default_rng(0))
    assert ik.success
    m.backend.set_arm(arm, ik.q)
    assert m.arm_in_view(arm) and not m.at_home(arm)
    calls, plan = [], m.plan

    def traced(request, purpose):
        res = plan(request, purpose)
        if purpose == "retract":
            calls.append(request.max_iterations)
            if len(calls) == 1:  # as if the seen scene boxed the arm in
                return replace(res, status=PlanStatus.NO_PATH, stage="plan", reason="boxed in")
        return res

    monkeypatch.setattr(m, "plan", traced)
    script = Retract("Retract", m).compute()
    assert calls == [RETRACT_SEEN_ITERATIONS, None]
    assert script.failure is None and script.steps
    m.close()


def test_retract_escapes_a_touch_of_the_robots_body():
    """An arm left against the robot's body (a carried object caught on it stopped the carry there):
    the escape also gets it clear, touching nothing but the body (or the table) on the way."""
    import numpy as np

    from behaviors.perceive import Retract
    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    arm, idx = "right", m.robot.q_indices("right")
    q = m.q_full()
    checker = m.planner.world(None, q).checker(arm)

    def body_only(qf):
        hits = checker.collisions(qf)
        return hits and all(any(n.startswith("yumi_body") for n in pair) for pair in hits)

    rng, lim = np.random.default_rng(1), m.robot.limits(arm)
    found = 0
    for _ in range(3000):
        qt = q.copy()
        qt[idx] = m.home[arm] + rng.uniform(-1.0, 1.0, 7) * 0.5 * (lim.upper - lim.lower)
        qt[idx] = np.clip(qt[idx], lim.lower, lim.upper)
        if not body_only(qt):
            continue
        escape = Retract("Retract", m)._escape(arm, qt, None)
        if escape is None:
            continue  # no clear configuration within the escape's reach toward home or up
        q_end = qt.copy()
        q_end[idx] = escape.q[-1]
        assert checker.is_valid(q_end)
        for s in np.linspace(0.0, 1.0, 11):
            qs = qt.copy()
            qs[idx] = qt[idx] + s * (escape.q[-1] - qt[idx])
            assert all("table" in pair or any(n.startswith("yumi_body") for n in pair) for pair in checker.collisions(qs))
        found += 1
        if found == 3:
            break
    assert found == 3
    m.close()


def test_fingers_open_on_the_way_only_outward_and_in_time():
    """Approach opens the fingers while the arm moves when they open outward and can be open before
    the tool nears the grasp; when they must close in (they would be wider than the approach was
    checked with) or have too far to go, they move first, before the arm."""
    import dataclasses

    import numpy as np

    from behaviors.base import Check, Move, Together, ToolCommand
    from behaviors.pick import Approach
    from behaviors.select import PickAction
    from executive.config import load_config
    from executive.mission import Mission
    from planning.motion import PlanRequest
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    arm, width = "right", 0.02
    T = make_T(rpy_to_matrix([np.pi, 0.0, 0.0]), [0.30, -0.30, 0.10])  # over an empty part of the table
    plan = m.plan(PlanRequest(arm, m.q_full(), target=T, approach=cfg.mission.approach_distance, seed=0), "grasp-approach")
    assert plan.success
    action = PickAction("grasp", arm, T, width, 1.0, 0, None, plan.trajectory, None, np.zeros(0, int))
    m.action = action

    def script_with_fingers_at(w):
        m.backend.open_gripper(arm, w)
        assert m.backend.run_until_idle(3.0)
        return Approach("Approach", m).compute().steps

    rate = 2.0 * m.tools[arm].finger_velocity  # [m/s] of the gap
    time_to_near = Approach("Approach", m)._time_to_near(m.q_full())
    assert (0.023 - 0.01) / rate + 0.1 < time_to_near < 0.048 / rate  # the cases below fall either side
    steps = script_with_fingers_at(0.01)  # opening by 13 mm
    assert len(steps) == 1 and isinstance(steps[0], Together)
    assert {type(s) for s in steps[0].steps} == {ToolCommand, Move}
    # Fingers that move before the arm are then checked for an object left between them (below).
    first = [ToolCommand, ToolCommand, ToolCommand, Check, Move]
    steps = script_with_fingers_at(0.04)  # wider than the grasp's pre-opening: close in first
    assert [type(s) for s in steps] == first
    m.action = dataclasses.replace(action, width=0.045)  # opening by 48 mm: longer than the way there
    steps = script_with_fingers_at(0.0)
    assert [type(s) for s in steps] == first
    m.close()


def test_footprint_overlap_is_the_hulls_not_the_bounding_boxes():
    """``executive.metrics.footprint_overlaps`` on hand-made footprints against a 1 x 1 m area."""
    from executive.metrics import footprint_overlaps

    area = ((0.0, 1.0), (0.0, 1.0))
    square = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]])
    assert footprint_overlaps(square + [0.45, 0.45], *area)  # inside
    assert footprint_overlaps(square + [-0.05, 0.45], *area)  # across the edge, centre outside
    assert footprint_overlaps(square + [-0.1, 0.45], *area)  # edges touching
    assert not footprint_overlaps(square + [-0.11, 0.45], *area)
    # A diamond off the area's corner: its bounding box overlaps the area, the diamond does not.
    diamond = np.array([[0.0, -0.1], [0.1, 0.0], [0.0, 0.1], [-0.1, 0.0]]) + [-0.06, -0.06]
    assert not footprint_overlaps(diamond, *area)
    assert footprint_overlaps(diamond + [0.03, 0.03], *area)
    # Many points inside the hull change nothing.
    cloud = np.random.default_rng(0).uniform(-0.1, 0.1, (200, 2)) @ np.array([[0.5, 0.5], [-0.5, 0.5]]) + [-0.06, -0.06]
    assert footprint_overlaps(np.vstack([diamond, cloud]), *area) is False


def test_hull_points_bound_each_geom_type_within_two_percent():
    """``robot.objects.body_hull_points``: the top-view extent of a body's hull points along any
    direction is that of its geoms, from above (circles are circumscribed polygons, 1/cos(pi/16))."""
    from executive.config import load_config
    from robot.objects import SceneObject, body_hull_points
    from robot.world import World

    cfg = load_config()
    lying = np.eye(4)
    lying[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # axis along y
    objs = [SceneObject("b", "box", (0.04, 0.06, 0.02), np.eye(4)),
            SceneObject("c", "cylinder", (0.02, 0.10), lying),
            SceneObject("k", "capsule", (0.01, 0.08), lying),
            SceneObject("s", "sphere", (0.03,), np.eye(4))]
    # Half-extents along x and y of each, lying with its axis along y.
    truth = {"b": (0.02, 0.03), "c": (0.02, 0.05), "k": (0.01, 0.05), "s": (0.03, 0.03)}
    w = World.build(cfg, objs)
    for o in objs:
        p = body_hull_points(w.model, w.objects[o.name].body)
        R = o.T_world_object[:3, :3]
        p_top = (p @ R.T)[:, :2]
        hx, hy = truth[o.name]
        for axis, h in ((0, hx), (1, hy)):
            ext = np.abs(p_top[:, axis]).max()
            assert h - 1e-9 <= ext <= h * 1.02 + 1e-9, (o.name, axis, ext, h)


def test_an_object_is_removed_when_held_fallen_or_wholly_off_the_clearing_area():
    """``Mission.removed_objects`` (the score's truth): an object whose footprint still reaches over
    the clearing area's edge is on the table though its centre is outside; one wholly beside the area,
    in a bin or fallen off the table is removed."""
    import mujoco

    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    be = m.backend
    x0 = cfg.world.table.x_range[0]

    def put(name, xyz):
        adr = be.model.jnt_qposadr[be.model.body(f"object_{name}").jntadr[0]]
        be.data.qpos[adr:adr + 3] = xyz
        be.data.qpos[adr + 3:adr + 7] = [1.0, 0.0, 0.0, 0.0]
        mujoco.mj_kinematics(be.model, be.data)

    assert m.removed_objects() == []
    put("cube", [x0 - 0.01, -0.3, 0.0175])  # 35 mm cube, centre 1 cm short of the area's near edge
    assert m.removed_objects() == []
    put("cube", [x0 - 0.02, -0.3, 0.0175])  # 2.5 mm short of it
    assert m.removed_objects() == ["cube"]
    put("dowel", [*cfg.world.dropoff.right, 0.05])  # in the right bin
    put("flat_box", [0.3, 0.0, -0.5])  # fallen off
    assert sorted(m.removed_objects()) == ["cube", "dowel", "flat_box"]
    m.close()


def test_an_object_a_release_left_between_the_fingers_falls_into_the_bin_before_the_approach():
    """MuJoCo. The gripper arm over its bin with the cube still between its fingers (as a release can
    leave an object wedged across the pads): the fingers closing in before an approach stop on it, so
    they open all the way there (a ``hand_not_empty`` event), the cube falls into the bin, the arm
    stays still for ``mission.release_wait_s``, and they close in to the approach's width: the hand is
    empty. Where the object cannot fall away (the fingers around the cube on the table) the check
    fails and names the stop; the first such failure of an arm in a row is not counted as an attempt."""
    import mujoco
    from py_trees.common import Status

    from behaviors.base import Script, ScriptRunner
    from behaviors.pick import Approach
    from behaviors.select import PickAction, over_bin
    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    cfg = load_config()
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    arm, width, be = "right", 0.02, m.backend
    body = be.model.body("object_cube")
    jnt = body.jntadr[0]
    qadr, dadr = be.model.jnt_qposadr[jnt], be.model.jnt_dofadr[jnt]
    on_table = be.data.xpos[body.id].copy()

    def run_hand_empty(T):
        m.action = PickAction("grasp", arm, T, width, 1.0, 0, None, None, None, np.zeros(0, int))
        runner = ScriptRunner(m, Script(Approach("Approach", m)._hand_empty(width)))
        while (status := runner.advance()) is Status.RUNNING:
            be.step()
        return status, runner.reason

    be.set_arm(arm, m.drop_configuration(arm))
    be.open_gripper(arm, m.tools[arm].max_opening)
    assert be.run_until_idle(3.0)
    T_bin = be.T_world_tcp(arm)
    be.data.qpos[qadr:qadr + 7] = [*T_bin[:3, 3], 1.0, 0.0, 0.0, 0.0]  # between the pads, over the bin
    be.data.qvel[dadr:dadr + 6] = 0.0
    mujoco.mj_forward(be.model, be.data)
    be.open_gripper(arm, width)  # the approach's close-in, onto the cube
    assert be.run_until_idle(3.0) and be.tool(arm).gripping
    t0 = be.time_s
    status, reason = run_hand_empty(T_bin)
    assert status is Status.SUCCESS, reason
    (event,) = [e for e in m.log.events if e["event"] == "hand_not_empty"]
    assert event["arm"] == arm and event["over_bin"] and event["finger_width_m"] > width + 0.01
    cube = be.data.xpos[body.id]
    assert over_bin(m, arm, cube[:2]) and cube[2] < T_bin[2, 3] - 0.1  # fell into the bin
    tool = be.tool(arm)
    assert not tool.gripping and tool.finger_width_m == pytest.approx(width, abs=1e-3)
    assert m.arm_still_until[arm] >= t0 + cfg.mission.release_wait_s

    # Around the cube on the table: it stays between the fingers, the check fails.
    be.data.qpos[qadr:qadr + 7] = [*on_table, 1.0, 0.0, 0.0, 0.0]
    be.data.qvel[dadr:dadr + 6] = 0.0
    mujoco.mj_forward(be.model, be.data)
    T = make_T(rpy_to_matrix([np.pi, 0.0, 0.3]), on_table + [0.0, 0.0, 0.005])
    ik = m.planner.ik_solver(arm).solve(T, m.q_full(), is_valid=None)
    assert ik.success
    be.set_arm(arm, ik.q)
    be.open_gripper(arm, width)
    assert be.run_until_idle(3.0) and be.tool(arm).gripping
    status, reason = run_hand_empty(T)
    assert status is Status.FAILURE and "hand not empty: the fingers stopped at" in reason
    assert len([e for e in m.log.events if e["event"] == "hand_not_empty"]) == 2
    # The arm never set off for the object: the first such failure in a row is no attempt, a second is.
    leaf = Approach("Approach", m)
    assert leaf.failed(None, reason) is Status.FAILURE and not m.action.attempted and m.hand_not_empty[arm] == 1
    assert leaf.failed(None, reason) is Status.FAILURE and m.action.attempted
    m.close()


def test_no_more_suction_on_an_object_the_cup_never_sealed_on():
    """An object on which suction attempts built no vacuum at all (the cup where it should be) is not
    for suction any more, even after it is taken up again: the selection leaves its suctions out."""
    from behaviors.select import SelectPrehensile
    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0, method="suction-only")
    while m.perception is None or m.proposals is None:
        m.tick()
    select = SelectPrehensile("SelectPrehensile", m)
    limit = cfg.mission.max_unsealed_suctions
    action, _, _ = select.compute()
    assert action is not None and action.kind == "suction"
    target = m.perception.tracked[action.instance]
    target.unsealed = limit - 1
    again, _, _ = select.compute()
    assert again is not None and again.instance == action.instance  # once is not enough
    target.unsealed = limit
    other, _, _ = select.compute()
    assert other is None or other.instance != action.instance
    m.tracker.give_up(target, "failures")
    m.tracker.revive()
    assert not target.given_up and target.unsealed == limit
    m.close()


def test_a_cycle_that_moved_nothing_takes_up_the_capture_before(tmp_path):
    """Grasp only: the flat box (wider than the gripper) gets no grasp, so once the rest is picked it is
    given up without the robot moving. The next perception step is that same scene: it takes up the
    capture, instances and proposals before (no sim time, no new computation), and the mission still
    ends when only the given-up box is left."""
    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0, method="grasp-only", out_dir=tmp_path)
    seen = []  # (capture, proposals, reused, perception step) of every perception step with its proposals

    while not m.done:
        m.tick()
        if m.proposals is not None and (not seen or seen[-1][3] is not m.perception):
            seen.append((m.perception.capture, m.proposals, m.perception.reused, m.perception))
    summary = m.close()
    assert summary["removed"] == 2 and summary["end_reason"].startswith("only given-up objects left")
    events = read_events(tmp_path / "mission.jsonl")
    perceive = [i for i, e in enumerate(events) if e["event"] == "perceive"]
    reused = [i for i in perceive if events[i].get("reused")]
    assert reused  # the give-ups moved nothing
    for i in reused:
        before = max(j for j in perceive if j < i)
        between = {e["event"] for e in events[before + 1:i]}
        assert events[i]["t_sim"] == events[before]["t_sim"] and events[i]["frames"] == 0
        assert not between & {"attempt", "push", "place"}  # nothing moved in that cycle
    for (cap0, props0, _, _), (cap1, props1, again, _) in zip(seen, seen[1:]):
        assert (cap1 is cap0 and props1 is props0) == again
    # A fresh capture follows every cycle that moved the robot.
    fresh = [i for i in perceive if not events[i].get("reused")]
    assert len(fresh) >= summary["attempts"]
    assert summarize(events) == {k: summary[k] for k in summarize(events)}


def test_a_pick_that_moved_nothing_else_carries_the_capture_over(tmp_path):
    """After each clean pick of the three-object scene, the only change on the table is the picked
    object gone: the next perception step carries the capture over (no capture, segmentation or
    proposals) with that instance's points and proposals left out; the others' are the capture's own.
    With ``carry_over`` off every step captures anew, and the mission picks the same objects."""
    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene

    def mission(carry_over: bool, out):
        cfg = load_config(overrides={"robot": {"backend": "kinematic"}, "mission": {"carry_over": carry_over}})
        m = Mission(cfg, load_scene(SCENE, cfg), seed=0, out_dir=out)
        steps = []  # every perception step, once it has its proposals
        while not m.done:
            m.tick()
            if m.proposals is not None and (not steps or steps[-1] is not m.perception):
                steps.append(m.perception)
        return m.close(), steps, read_events(out / "mission.jsonl")

    summary, steps, events = mission(True, tmp_path / "on")
    assert summary["removed"] == 3 and summary["end_reason"] == "table clear"
    picked = [e["instance"] for e in events if e["event"] == "attempt" and e["success"]]
    carried = [p for p in steps if p.full is not None]
    assert carried, "no step carried a capture over"
    for p in carried:
        full = p.full
        assert set(p.removed) <= set(picked)
        kept = [i.id for i in full.segmentation.instances if i.id not in p.removed]
        assert [i.id for i in p.segmentation.instances] == kept
        for inst in p.segmentation.instances:  # the same points, renumbered
            np.testing.assert_array_equal(p.capture.cloud[inst.points], full.capture.cloud[full.segmentation.instance(inst.id).points])
        g, g0 = p.proposals.grasps, full.proposals.grasps
        np.testing.assert_array_equal(g.T_world_tcp, g0.T_world_tcp[np.isin(g0.instance, kept)])
        s, s0 = p.proposals.suctions, full.proposals.suctions
        np.testing.assert_array_equal(p.capture.cloud[s.point_index], full.capture.cloud[s0.point_index[np.isin(s0.instance, kept)]])
        assert len(p.capture.cloud) == len(full.capture.cloud) - np.isin(full.segmentation.labels, p.removed).sum()
    perceive = [e for e in events if e["event"] == "perceive"]
    assert sum(bool(e.get("carried_over")) for e in perceive) == len(carried)
    assert len(list((tmp_path / "on" / "perception").glob("proposals_*.png"))) == len(steps) - len(carried)

    summary_off, steps_off, events_off = mission(False, tmp_path / "off")
    assert all(p.full is None for p in steps_off) and not any(e.get("carried_over") for e in events_off)
    held = sorted(e["object"] for e in events if e["event"] == "attempt" and e["success"])
    assert held == sorted(e["object"] for e in events_off if e["event"] == "attempt" and e["success"])


def test_a_blocked_arm_backs_out_the_way_it_came():
    """A motion blocked after it got under way is noted with the time along it the arm backed off to;
    backing out from there follows that path backward, slowly, until the tool is BACK_OUT_DISTANCE
    away. A block before the arm got under way, or a failure that was no block, keeps the note before;
    an arm that moved on since has no way back."""
    import numpy as np

    from behaviors.pick import BACK_OUT_DISTANCE, BACK_OUT_MAX_GAP, back_out
    from executive.config import load_config
    from executive.mission import Mission
    from planning.motion import PlanRequest
    from robot.backends.state import MotionPhase, MotionStatus
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    arm, idx, tcp = "right", m.robot.q_indices("right"), m.robot.tcp_frame("right")
    T = make_T(rpy_to_matrix([np.pi, 0.0, 0.0]), [0.30, -0.30, 0.10])  # over an empty part of the table
    plan = m.plan(PlanRequest(arm, m.q_full(), target=T, seed=0), "test")
    assert plan.success
    traj = plan.trajectory
    backoff = cfg.control.tracking.backoff_s
    failed = MotionPhase.FAILED
    m.motion_blocked(traj, MotionStatus(arm, failed, 0.9, 0.9 * traj.duration, traj.duration, reason="blocked: joint error", blocked=True))
    t_back = 0.9 * traj.duration - backoff
    assert m.blocked_motion[arm] == (traj, t_back)
    other = plan.trajectory  # a later motion blocked at once, and one that never settled: the note stays
    m.motion_blocked(other, MotionStatus(arm, failed, 0.01, 0.5 * backoff, 1.0, reason="blocked: joint error", blocked=True))
    m.motion_blocked(other, MotionStatus(arm, failed, 1.0, 2.0, 1.0, reason="did not settle: joint error"))
    assert m.blocked_motion[arm][1] == t_back

    m.backend.set_arm(arm, traj.sample(t_back)[0])
    q = m.q_full()
    back = back_out(m, arm, q)
    assert back is not None and back.arm == arm
    assert np.allclose(back.q[0], q[idx], atol=1e-9)
    path = traj.q[traj.t <= t_back + 1e-9]
    lim = m.robot.limits(arm)
    assert np.all(np.abs(back.qd) <= lim.velocity * 0.3 + 1e-6)  # slow
    p0 = m.robot.fk(q, tcp)[:3, 3]
    gone, qs = [], q.copy()
    for qk in back.q:
        assert np.min(np.max(np.abs(path - qk), axis=1)) < 0.02  # on the way it came (corners rounded)
        qs[idx] = qk
        gone.append(float(np.linalg.norm(m.robot.fk(qs, tcp)[:3, 3] - p0)))
    assert BACK_OUT_DISTANCE - 0.005 <= gone[-1] <= BACK_OUT_DISTANCE + 0.015

    # Pushed a little off the path by the contact (within BACK_OUT_MAX_GAP): it still backs out along it.
    pushed = traj.sample(t_back)[0]
    pushed[3] += 0.5 * BACK_OUT_MAX_GAP
    m.backend.set_arm(arm, pushed)
    back = back_out(m, arm, m.q_full())
    assert back is not None and np.allclose(back.q[0], pushed, atol=1e-9)
    assert np.min(np.max(np.abs(path - back.q[-1]), axis=1)) < 0.02

    m.backend.set_arm(arm, m.home[arm])  # moved on since: no way back from here
    assert back_out(m, arm, m.q_full()) is None
    m.close()


def _pen_mission(tmp_path, xyz, max_attempts: int, overrides: dict | None = None):
    """A kinematic mission on one pen lying at ``xyz`` [m] (world), out to ``tmp_path / "run"``
    (``overrides``: more config settings)."""
    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene

    x, y, z = xyz
    scene = tmp_path / "pen.yaml"
    scene.write_text("objects:\n  - {name: pen, shape: cylinder, size: [0.005, 0.12], mass: 0.02,"
                     f" pose: {{xyz: [{x}, {y}, {z}], rpy: [0, 1.5708, 0]}}}}\n")
    cfg = load_config(overrides={"robot": {"backend": "kinematic"}, **(overrides or {})})
    return Mission(cfg, load_scene(scene, cfg), seed=0, out_dir=tmp_path / "run", max_attempts=max_attempts)


def test_a_push_whose_start_collides_tries_the_tool_turned(tmp_path):
    """Every IK solution of a push's start in collision (an arm against a bin's wall) is not the end of
    that push: SelectPush turns the tool about its axis and plans again."""
    import numpy as np

    from planning.motion import PlanStatus, _fail

    m = _pen_mission(tmp_path, (0.36, 0.42, 0.005), max_attempts=1)
    plan, refused = m.plan, []

    def first_push_start_collides(request, purpose):
        if purpose == "push-approach" and not refused:
            refused.append(purpose)
            return _fail(PlanStatus.IK_IN_COLLISION, "ik", "3 converged solutions in 32 starts were in collision (test)", {})
        return plan(request, purpose)

    m.plan = first_push_start_collides
    m.run(max_ticks=400)
    pushes = [e for e in read_events(tmp_path / "run" / "mission.jsonl") if e["event"] == "select" and e.get("kind") != "prehensile"
              and e.get("action") == "push"]
    assert refused and pushes
    tried = pushes[0]["tried"]
    assert "(test)" in tried[0]["reason"] and not tried[0]["ok"]
    # The same proposal again, the tool turned: its start was planned this time (whatever its stroke did).
    assert (tried[1]["object"], tried[1]["score"], tried[0]["turn"], tried[1]["turn"]) == (tried[0]["object"], tried[0]["score"], 0, 1)
    assert tried[1]["ok"] or tried[1]["reason"].startswith("stroke:")
    assert np.isfinite(pushes[0]["score"])


def _lying_cylinder_mission(tmp_path, radius: float, xyz, overrides: dict | None = None):
    """A kinematic mission on one cylinder of ``radius`` [m], 12 cm long, lying at ``xyz`` (world)."""
    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene

    x, y, _ = xyz
    scene = tmp_path / "cylinder.yaml"
    scene.write_text(f"objects:\n  - {{name: bottle, shape: cylinder, size: [{radius}, 0.12], mass: 0.1,"
                     f" pose: {{xyz: [{x}, {y}, {radius}], rpy: [0, 1.5708, 0]}}}}\n")
    cfg = load_config(overrides={"robot": {"backend": "kinematic"}, **(overrides or {})})
    return Mission(cfg, load_scene(scene, cfg), seed=0, out_dir=tmp_path / "run", max_attempts=1)


@pytest.mark.parametrize("radius, raise_to", [(0.02, 0.02), (0.02, 0.0), (0.005, 0.02)])
def test_a_push_beyond_reach_at_the_table_is_tried_with_the_tool_higher(tmp_path, radius, raise_to):
    """A lying bottle (4 cm thick) on the suction arm's side is pushed to the gripper. When the arm
    cannot reach the push's start at the proposal's height (here every start with the tool's lowest
    point under 12 mm is refused), SelectPush plans the same push again with the tool at half the
    bottle's height, up to 2 cm (``proposals.push.raise_height``), and pushes; a 1 cm pen, whose middle is
    under 4 mm higher, and the option off get no such retry."""
    from planning.motion import PlanStatus, _fail

    m = _lying_cylinder_mission(tmp_path, radius, (0.36, 0.42, radius), {"proposals": {"push": {"raise_height": raise_to}}})
    plan, starts = m.plan, []

    def low_starts_beyond_reach(request, purpose):
        if purpose == "push-approach":
            low = float(request.target[2, 3])  # the cup's rim centre; a tilted cup's lowest point is lower still
            starts.append(low)
            if low < 0.012:
                return _fail(PlanStatus.NO_IK, "ik", "no convergence (test)", {})
        return plan(request, purpose)

    m.plan = low_starts_beyond_reach
    m.run(max_ticks=400)
    events = read_events(tmp_path / "run" / "mission.jsonl")
    selects = [e for e in events if e["event"] == "select" and (e.get("kind") == "push" or e.get("action") == "push")]
    assert selects and starts
    tried = [t for e in selects for t in e["tried"]]
    raised = [t for t in tried if "raised_m" in t]
    if radius > 0.01 and raise_to > 0:
        # Raised by at least MIN_PUSH_RAISE, the tool's lowest point at most at the bottle's middle.
        assert raised and all(0.004 <= t["raised_m"] <= raise_to for t in raised), raised
        assert max(starts) >= 0.012 > min(starts)
        assert any(t["ok"] for t in raised) and not any(t["ok"] for t in tried if "raised_m" not in t)
        assert any(e["event"] == "push" and e["ok"] for e in events)
    else:
        assert not raised and not any(t["ok"] for t in tried)
        assert not any(e["event"] == "push" for e in events)


@pytest.mark.parametrize("method", ["depth_edges", "oracle"])
def test_a_missions_captures_carry_object_ids_only_for_the_oracle(tmp_path, method):
    """The mission's scorer decides whether its captures render the simulator's object ids: the
    oracle segmentation reads them (and its instances are the scene's objects), the others do not."""
    m = _pen_mission(tmp_path, (0.36, 0.0, 0.005), max_attempts=1, overrides={"proposals": {"segmentation": {"method": method}}})
    while m.perception is None:
        m.tick()
    capture = m.perception.capture
    assert m.scorer.needs_object_ids == (method == "oracle")
    assert (capture.seg is not None) == (method == "oracle")
    assert len(m.perception.segmentation.instances) == 1
    m.close()


def test_a_push_stroke_is_checked_without_the_object_it_pushes(tmp_path):
    """The pushed object moves ahead of the tool: the stroke and the retreat are planned against the
    scene without its points (the pen's, where it lay), the approach down onto the start with them."""
    import numpy as np

    m = _pen_mission(tmp_path, (0.36, 0.42, 0.005), max_attempts=1)
    plan, seen = m.plan, {}

    def record(request, purpose):
        if purpose.startswith("push-"):
            seen.setdefault(purpose, []).append((request.cloud, request.exclude))
        return plan(request, purpose)

    m.plan = record
    m.run(max_ticks=400)
    pushes = [e for e in read_events(tmp_path / "run" / "mission.jsonl") if e["event"] == "push"]
    assert pushes and pushes[0]["object"] == "pen"
    assert all(exclude is None for _, exclude in seen["push-approach"])
    for purpose in ("push-stroke", "push-retreat"):
        assert seen.get(purpose), purpose
        first_cloud = seen[purpose][0][0]  # the capture of the first push: the pen where it was dropped
        for cloud, exclude in seen[purpose]:
            assert exclude is not None and len(exclude) == len(cloud), purpose
            if cloud is not first_cloud:
                continue
            near_pen = (np.abs(cloud[:, 0] - 0.36) < 0.08) & (np.abs(cloud[:, 1] - 0.42) < 0.03)
            on_pen = near_pen & (cloud[:, 2] > 0.004)  # above the planner's table clearance
            assert exclude.sum() > 20 and on_pen.sum() > 20
            assert not np.any(exclude & ~near_pen), purpose  # only the pen's points are left out ...
            assert (exclude & on_pen).sum() >= 0.9 * on_pen.sum(), purpose  # ... and (nearly) all of them


def test_an_object_whose_approach_line_fails_is_pushed(tmp_path):
    """The reachability map has the pen's grasps in the gripper arm's reach, so its capture holds no
    push for it; when exact planning then fails at the IK stage, here on the approach line (near the
    reach limit, or a neighbour in the way), SelectPush proposes pushes anew with a reach test that
    knows where it failed, and pushes the pen (the failure was only recorded for no IK before)."""
    from planning.motion import PlanStatus, _fail

    m = _pen_mission(tmp_path, (0.38, -0.20, 0.005), max_attempts=2)
    plan = m.plan

    def approach_line_fails(request, purpose):
        if purpose in ("grasp-approach", "suction-approach"):
            return _fail(PlanStatus.LINE_FAILED, "ik", "approach: IK lost the line 0.040 m along it (test)", {})
        return plan(request, purpose)

    m.plan = approach_line_fails
    m.run(max_ticks=300)
    events = read_events(tmp_path / "run" / "mission.jsonl")
    first = next(e for e in events if e["event"] == "perceive")
    assert first["instances"] == 1
    selects = [e for e in events if e["event"] == "select"]
    assert selects[0]["action"] is None and selects[0]["tried"][0]["reason"].endswith("(test)")
    pushes = [e for e in selects if e.get("action") == "push"]
    assert pushes, [e.get("kind") or e.get("action") for e in selects]
    assert any(e["event"] == "push" and e["object"] == "pen" for e in events)


def test_the_push_event_names_the_object_on_the_table_that_moved_most():
    """``behaviors.push.moved_most``: the push event's ``object`` / ``moved_m`` come from the objects
    that lay on the table before the push (ExecutePush leaves out ``Mission.removed_objects``: held,
    in a bin, fallen). Seed 4 at f933299 logged a basket falling beside the table, 0.78 m in a push's
    time, as the pushed object."""
    from behaviors.push import moved_most
    from robot.transforms import make_T

    before = {"faller": make_T(np.eye(3), [0.3, 0.7, -20.0]), "pen": make_T(np.eye(3), [0.36, 0.42, 0.005]),
              "cube": make_T(np.eye(3), [0.30, 0.10, 0.02])}
    after = {"faller": make_T(np.eye(3), [0.3, 0.0, -40.0]), "pen": make_T(np.eye(3), [0.36, 0.30, 0.005]),
             "cube": make_T(np.eye(3), [0.30, 0.11, 0.02])}
    assert moved_most(before, after, set(before))[0] == "faller"  # what the event said before
    obj, d = moved_most(before, after, {"pen", "cube"})
    assert obj == "pen" and d == pytest.approx(0.12)
    assert moved_most(before, after, set()) == (None, 0.0)
    still = {n: T.copy() for n, T in before.items()}
    assert moved_most(before, still, {"pen", "cube"}) == ("pen", 0.0)  # nothing moved: the first, at 0


def test_an_approach_from_over_the_bin_leaves_it_before_going_down(tmp_path):
    """The pile in a bin is not seen: an approach that starts with the tool over its bin is planned
    with a lid just under the arm, so the path goes out of the bin's footprint before it goes down.
    Straight down from the drop-off pose is then in collision; the approach to the table is not."""
    import numpy as np

    from behaviors.select import bin_lid, lowest_point_z
    from executive.config import load_config
    from executive.mission import Mission
    from planning.motion import PlanRequest
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    scene = tmp_path / "cube.yaml"
    scene.write_text("objects:\n  - {name: cube, shape: box, size: [0.02, 0.02, 0.02], mass: 0.05, pose: {xyz: [0.40, -0.30, 0.02]}}\n")
    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(scene, cfg), seed=0, max_attempts=1)
    arm = "right"
    assert len(bin_lid(m, arm)) == 0  # at home: not over the bin
    q_drop = m.drop_configuration(arm)
    m.backend.set_arm(arm, q_drop)
    lid = bin_lid(m, arm)
    col = cfg.planning.collision
    low = lowest_point_z(m, arm)
    assert len(lid) > 100 and np.ptp(lid[:, 2]) == 0.0
    assert lid[0, 2] == pytest.approx(low - col.padding - col.octree_resolution - 0.003)
    centre, half = np.asarray(cfg.world.dropoff.right), 0.5 * np.asarray(cfg.world.dropoff.bin_size[:2])
    assert np.all(np.abs(lid[:, :2] - centre) <= half + 1e-9)
    q = m.q_full()
    # 3 cm further down into the bin: free without the lid, not with it.
    ik = m.planner.ik_solver(arm)
    T_drop = ik.tcp_pose(q_drop, q)
    q_down, ok = ik.track(make_T(T_drop[:3, :3], T_drop[:3, 3] - [0.0, 0.0, 0.03]), q_drop, q, time_budget_s=0.2)
    assert ok
    assert m.plan(PlanRequest(arm, q, q_goal=q_down, seed=0), "test").success
    assert not m.plan(PlanRequest(arm, q, q_goal=q_down, cloud=lid, seed=0), "test").success
    T = make_T(rpy_to_matrix([np.pi, 0.0, 0.0]), [0.35, -0.15, 0.05])
    res = m.plan(PlanRequest(arm, q, target=T, approach=0.05, cloud=lid, seed=0), "test")
    assert res.success
    for q_arm in res.trajectory.q:
        m.backend.set_arm(arm, q_arm)
        if np.all(np.abs(m.backend.T_world_tcp(arm)[:2, 3] - centre) <= half):
            assert lowest_point_z(m, arm) >= lid[0, 2]
    m.close()


def test_the_unseen_pile_in_a_bin_blocks_paths_that_do_not_start_over_it(tmp_path):
    """What an arm delivered to its bin piles up there unseen: ``Mission.pile_top`` takes the held
    boxes stacked flat or the longest leaning up, under the release height; an arm's plans that do
    not start over that bin get the bin filled up to there (``with_bin_piles``). A pose with the
    tool 3 cm under the pile's top, over the bin, is free before and after the deliveries, reached
    from home only without the pile; the arm over its bin plans without its own pile (the lid's job)."""
    from behaviors.select import bin_pile, with_bin_piles
    from executive.config import load_config
    from executive.mission import Mission
    from planning.collision_world import AttachedObject
    from planning.motion import PlanRequest
    from robot.scene import load_scene
    from robot.transforms import make_T

    scene = tmp_path / "cube.yaml"
    scene.write_text("objects:\n  - {name: cube, shape: box, size: [0.02, 0.02, 0.02], mass: 0.05, pose: {xyz: [0.40, -0.30, 0.02]}}\n")
    cfg = load_config(overrides={"robot": {"backend": "kinematic"}, "mission": {"bin_piles": True}})
    m = Mission(cfg, load_scene(scene, cfg), seed=0, max_attempts=1)
    arm, d = "right", cfg.world.dropoff
    assert m.pile_top(arm) == 0.0 and len(bin_pile(m, arm)) == 0
    assert with_bin_piles(m, arm, None) is None  # nothing delivered: the plan's cloud as it was
    m.deliver(arm, AttachedObject(arm, (0.03, 0.02, 0.01), np.eye(4)))
    assert m.pile_top(arm) == pytest.approx(0.005 + 0.06)  # one box, leaning up
    for _ in range(3):
        m.deliver(arm, AttachedObject(arm, (0.04, 0.04, 0.02), np.eye(4)))
    assert m.pile_top(arm) == pytest.approx(0.005 + 0.02 + 3 * 0.04)  # stacked flat
    m.deliver(arm, AttachedObject(arm, (0.04, 0.04, 0.02), np.eye(4)))
    top = m.pile_top(arm)
    assert top == pytest.approx(d.release_height - 0.04)  # at most 4 cm under the release height
    pile = bin_pile(m, arm)
    centre, half = np.asarray(d.right), 0.5 * np.asarray(d.bin_size[:2])
    assert np.all(np.abs(pile[:, :2] - centre) <= half) and pile[:, 2].max() == pytest.approx(top)
    assert pile[:, 2].min() > 0.0 and len(np.unique(pile[:, 2])) >= 10  # the column is filled, not a lid
    q = m.q_full()  # home: not over the bin
    assert len(with_bin_piles(m, arm, None, q)) == len(pile)
    assert len(with_bin_piles(m, "left", None, q)) == len(pile)  # the other arm's plans see it too
    ik = m.planner.ik_solver(arm)
    q_drop = m.drop_configuration(arm)
    T_in = make_T(ik.tcp_pose(q_drop, q)[:3, :3], [*centre, top - 0.03])
    q_in, ok = ik.track(T_in, q_drop, q, time_budget_s=0.2)
    assert ok
    assert m.plan(PlanRequest(arm, q, q_goal=q_in, seed=0), "test").success
    assert not m.plan(PlanRequest(arm, q, q_goal=q_in, cloud=with_bin_piles(m, arm, None, q), seed=0), "test").success
    m.backend.set_arm(arm, q_drop)
    assert with_bin_piles(m, arm, None) is None  # over its own bin: no pile of its own
    m.close()
    off = Mission(load_config(overrides={"robot": {"backend": "kinematic"}}), load_scene(scene, cfg), seed=0, max_attempts=1)
    off.deliver(arm, AttachedObject(arm, (0.04, 0.04, 0.02), np.eye(4)))
    assert with_bin_piles(off, arm, None) is None  # mission.bin_piles false (the default): the cloud as it was
    off.close()


def test_an_arm_over_its_bin_stays_unless_it_hides_the_table_volume():
    """Retract's test: the right arm over its bin with the elbow above the table's back edge (its
    bounding spheres reach into the camera's view of the table volume) covers no pixel that sees the
    volume, so it may stay; another configuration over the bin covers some and must go home."""
    import mujoco
    import numpy as np

    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene

    # The two configurations were found against the table volume cropped at the table's edges; with
    # the default 3 cm beyond them, the first one's elbow covers a pixel of that strip on the coarse
    # render (such an arm goes home).
    cfg = load_config(overrides={"robot": {"backend": "kinematic"}, "sensor": {"crop_margin": 0.0}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    assert not m.arm_in_view("left") and not m.arm_in_view("right")  # home
    d = m.world.data

    def put(q):
        d.qpos[m.backend._qadr["right"]] = q
        mujoco.mj_forward(m.world.model, d)

    # Both tool poses over the bin (0.04, -0.40, 0.20): the camera sees the first elbow beside the
    # table volume, the second one in front of it.
    stays = [1.5199, -1.018, 2.8208, 0.2346, -1.0087, -1.1161, -1.1121]
    goes = [1.9539, -1.4017, 2.1827, 0.1889, -0.6568, -1.5359, -1.9065]
    for q, in_view in ((stays, False), (goes, True)):
        put(q)
        assert np.allclose(m.robot.fk(m.q_full(), m.robot.tcp_frame("right"))[:3, 3], [0.04, -0.40, 0.20], atol=2e-3)
        assert m.arm_in_view("right") is in_view
    # The same test of configurations the arm will reach (a carry's path; a coarser render), the arm at home.
    put(m.home["right"])
    for q, in_view in ((stays, False), (goes, True)):
        assert m.arm_in_view("right", q_arm=np.array(q)) is in_view
    # With a held box hanging from the tool over the bin down into the table's corner, it must go.
    from planning.collision_world import AttachedObject

    below = np.eye(4)
    below[2, 3] = 0.12
    assert m.arm_in_view("right", q_arm=np.array(stays), attached=AttachedObject("right", (0.17, 0.05, 0.1), below))
    m.close()


def test_motions_beside_a_carry_in_the_background_wait_unless_they_keep_clear():
    """A step of the arm whose carry goes on in the background waits for it to end; a motion of the
    other arm starts beside it only when the two never meet on the way (tested against where the
    carry's plan has the arm at each moment), and waits for it otherwise."""
    from py_trees.common import Status

    from behaviors.base import Background, Move, Script, ScriptRunner
    from executive.config import load_config
    from executive.mission import Mission
    from planning.motion import PlanRequest
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    q = m.q_full()

    def plan(arm, xyz):
        res = m.planner.plan(PlanRequest(arm, q, target=make_T(rpy_to_matrix([np.pi, 0.0, 0.0]), xyz), seed=0))
        assert res.success, res.reason
        return res.trajectory

    centre = plan("right", [0.40, -0.02, 0.12])  # the right arm's "carry", through the middle of the table
    carry = ScriptRunner(m, Script([Move([centre], label="to bin")]), background=True)
    assert carry.advance() is Status.RUNNING
    m.run_in_background(Background("right", carry, lambda ok, why: None))
    m.backend.step()
    assert 0.0 < m.background["right"].remaining_s(m.backend.time_s) < centre.duration
    assert np.allclose(m.q_plan()[m.robot.q_indices("right")], centre.q[-1])

    own = ScriptRunner(m, Script([Move([plan("right", [0.35, -0.3, 0.2])], label="next")]))
    meets = ScriptRunner(m, Script([Move([plan("left", [0.40, 0.02, 0.12])], label="meets")]))
    clear = ScriptRunner(m, Script([Move([plan("left", [0.30, 0.45, 0.25])], label="clear")]))
    assert own.advance() is Status.RUNNING and not own._started  # waits for its own arm's carry
    assert meets.advance() is Status.RUNNING and not meets._started  # would meet it in the middle
    assert clear.advance() is Status.RUNNING and clear._started  # keeps to its side: starts at once
    assert m._awaited == {"right"}
    while m.background:
        m.backend.step()
        m._advance_background()
    assert not m.backend.motion("right").busy
    m.close()


def test_selection_passes_over_a_pose_the_arm_cannot_lift_from():
    """``behaviors.select.lift_blocked``: from a right-arm configuration near the end of its reach (the
    tool 28 mm over the table, tilted 23 deg) IK cannot follow the straight lift, so selection passes
    the candidate over; from an ordinary one the check plans the lift, the tool 0.6 x
    ``mission.lift_height`` higher with its orientation kept."""
    from behaviors.select import lift_blocked
    from executive.config import load_config
    from executive.mission import Mission
    from planning.motion import PlanRequest
    from robot.scene import load_scene

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    arm, frame, idx = "right", m.robot.tcp_frame("right"), m.robot.q_indices("right")
    q = m.q_full()
    q[idx] = [2.191, -1.313, -0.52, -1.771, -0.06, -0.395, 0.138]
    assert lift_blocked(m, arm, q).startswith("lift: stroke: IK lost the line")
    q[idx] = [2.096, -2.013, -1.201, -0.225, -2.722, 0.581, -1.307]
    assert lift_blocked(m, arm, q) == ""
    res = m.planner.plan(PlanRequest(arm, q, stroke=np.array([0.0, 0.0, 0.6 * cfg.mission.lift_height])))
    T0 = m.robot.fk(q, frame)
    q[idx] = res.trajectory.q[-1]
    T1 = m.robot.fk(q, frame)
    np.testing.assert_allclose(T1[:3, 3] - T0[:3, 3], [0.0, 0.0, 0.6 * cfg.mission.lift_height], atol=1e-3)
    np.testing.assert_allclose(T1[:3, :3], T0[:3, :3], atol=1e-2)
    m.close()


def test_every_selected_pick_was_checked_for_its_lift(kinematic_run):
    """Each prehensile selection of the kinematic mission chose a candidate whose lift it had planned
    (an ok ``lift-check`` of that arm right after the candidate's approach plan)."""
    events = read_events(kinematic_run / "mission.jsonl")
    picks = [i for i, e in enumerate(events) if e["event"] == "select" and e["action"] in ("grasp", "suction")]
    assert picks
    for i in picks:
        plans = [e for e in events[:i] if e["event"] == "plan" and e["t_sim"] == events[i]["t_sim"]]
        assert plans[-1]["purpose"] == "lift-check" and plans[-1]["ok"] and plans[-1]["arm"] == events[i]["arm"]
        assert plans[-2]["purpose"].endswith("-approach") and plans[-2]["ok"]


def test_an_arm_going_home_out_of_view_goes_on_in_the_background():
    """With ``mission.retract_overlap`` (the default) Retract hands an arm's way home to the background
    once the rest of it keeps out of the camera's view: the leaf succeeds (the cycle perceives) with
    the arm out of view short of home, plans of it start at home, and it gets there; off, the leaf
    succeeds with the arm at home."""
    from py_trees.common import Status

    from behaviors.perceive import Retract
    from executive.config import load_config
    from executive.mission import Mission
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    for overlap in (True, False):
        cfg = load_config(overrides={"robot": {"backend": "kinematic"}, "mission": {"retract_overlap": overlap}})
        m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
        arm, be = "right", m.backend
        T = make_T(rpy_to_matrix([np.pi, 0.0, 0.0]), [0.40, -0.05, 0.16])  # over the middle of the table
        ik = m.planner.ik_solver(arm).solve(T, m.q_full(), is_valid=None)
        assert ik.success
        be.set_arm(arm, ik.q)
        assert m.arm_in_view(arm) and not m.at_home(arm)
        leaf = Retract("Retract", m)
        leaf.initialise()
        while (status := leaf.update()) is Status.RUNNING:
            be.step()
        assert status is Status.SUCCESS
        if overlap:
            assert arm in m.background and not m.at_home(arm) and not m.arm_in_view(arm)
            assert np.allclose(m.q_plan()[m.robot.q_indices(arm)], m.home[arm], atol=1e-6)
            t_handoff = be.time_s
            m.drain_background()
            assert not m.background and be.time_s > t_handoff
        else:
            assert not m.background
        assert m.at_home(arm) and not [e for e in m.log.events if e["event"] == "failure"]
        m.close()


def test_a_motion_of_an_arm_still_stopping_waits_for_it():
    """A script's motion of an arm whose last motion is not over (a background carry that failed
    while its arm was still stopping hands the arm back so) waits until that motion has ended, then
    starts from where it ended; it does not start on the busy arm (the backend refuses that)."""
    from py_trees.common import Status

    from behaviors.base import Move, Script, ScriptRunner
    from executive.config import load_config
    from executive.mission import Mission
    from planning.motion import PlanRequest
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    arm, be, q = "right", m.backend, m.q_full()
    there = m.planner.plan(PlanRequest(arm, q, target=make_T(rpy_to_matrix([np.pi, 0.0, 0.0]), [0.35, -0.2, 0.2]), seed=0))
    assert there.success, there.reason
    q_there = m.robot.compose({arm: there.trajectory.q[-1]}, base=q)
    back = m.planner.plan(PlanRequest(arm, q_there, q_goal=m.home[arm], seed=0))
    assert back.success, back.reason
    be.start(there.trajectory)
    runner = ScriptRunner(m, Script([Move([back.trajectory], label="back")]))
    assert runner.advance() is Status.RUNNING and not runner._started  # waits: the arm is busy
    t_end = be.time_s + there.trajectory.duration
    while not runner._started:
        be.step()
        assert runner.advance() is Status.RUNNING
    assert be.time_s >= t_end - 1e-9  # started once the first motion had ended
    while (status := runner.advance()) is Status.RUNNING:
        be.step()
    assert status is Status.SUCCESS, runner.reason
    assert m.at_home(arm)
    m.close()


def test_perceive_waits_for_an_arm_a_failed_background_carry_handed_back_still_moving():
    """An arm a failed carry in the background handed back while it was still stopping (``off_plan``)
    is perceived around only once it rests: the cycle's next plans start where it stopped (planned
    from where it was, the approach started 0.12 rad off and the backend refused it: forty seeds with
    ``place_overlap``, seed 31). A step that would have taken the last capture up again perceives anew."""
    from types import SimpleNamespace

    from py_trees.common import Status

    from behaviors.perceive import Perceive
    from executive.config import load_config
    from executive.mission import Mission
    from planning.motion import PlanRequest
    from robot.scene import load_scene
    from robot.transforms import make_T, rpy_to_matrix

    cfg = load_config(overrides={"robot": {"backend": "kinematic"}})
    m = Mission(cfg, load_scene(SCENE, cfg), seed=0)
    arm, be, q = "right", m.backend, m.q_full()
    there = m.planner.plan(PlanRequest(arm, q, target=make_T(rpy_to_matrix([np.pi, 0.0, 0.0]), [0.35, -0.3, 0.25]), seed=0))
    assert there.success, there.reason
    # A capture just taken (it would be taken up again); none to carry over.
    m.perception = SimpleNamespace(captured_at_s=be.time_s, full=None, reference_depth=None, proposals=None, partial=False, hidden=())
    be.start(there.trajectory)
    m.off_plan.add(arm)

    def world():  # what the runner does after a tick: wait for the compute job, else step the world
        if m._pending is not None and not m._pending.done():
            m._pending.result()
        be.step()

    leaf = Perceive("Perceive", m)
    leaf.initialise()
    assert leaf._reuse
    while be.motion(arm).busy:
        assert leaf.update() is Status.RUNNING
        world()
    t_rest = be.time_s
    assert t_rest >= there.trajectory.duration - 1e-9
    while (status := leaf.update()) is Status.RUNNING:
        world()
    assert status is Status.SUCCESS and not m.off_plan
    assert not m.perception.reused and m.perception.captured_at_s >= t_rest  # perceived anew, after the arm rested
    m.close()


def _pen_mission_with_lost_strokes(tmp_path, followed: float, first_only: bool, max_ticks: int):
    """A kinematic mission on a pen only the suction arm reaches, whose push strokes are reported lost
    ``followed`` [m] along (the first only, or every one): the stroke lengths asked for, and the events."""
    import numpy as np

    from planning.motion import PlanStatus, _fail

    m = _pen_mission(tmp_path, (0.36, 0.42, 0.005), max_attempts=1)
    plan, strokes = m.plan, []

    def stroke_is_lost(request, purpose):
        if purpose == "push-stroke":
            strokes.append(float(np.linalg.norm(request.stroke)))
            if len(strokes) == 1 or not first_only:
                return _fail(PlanStatus.LINE_FAILED, "ik", f"stroke: IK lost the line {followed:.3f} m along it (test)", {},
                             line_followed=followed)
        return plan(request, purpose)

    m.plan = stroke_is_lost
    m.run(max_ticks=max_ticks)
    return strokes, read_events(tmp_path / "run" / "mission.jsonl")


def test_a_push_the_arm_can_follow_only_part_way_is_cut_short(tmp_path):
    """A push stroke whose line the arm loses 9 cm along it (near its reach) is not given up: SelectPush
    plans the same stroke cut 5 mm short of there, since the object still moves more than
    ``mission.push_min_motion``; the push event's tool travel is the cut length."""
    import numpy as np

    strokes, events = _pen_mission_with_lost_strokes(tmp_path, 0.09, first_only=True, max_ticks=400)
    pushes = [e for e in events if e["event"] == "select" and e.get("action") == "push"]
    assert pushes and len(strokes) >= 2 and strokes[0] > 0.09
    assert strokes[1] == pytest.approx(0.085, abs=1e-6)
    assert pushes[0]["tried"][0]["ok"] and pushes[0]["tried"][0]["reason"] == "stroke cut to 0.085 m"
    done = next(e for e in events if e["event"] == "push")
    assert np.linalg.norm(np.subtract(done["end"], done["start"])) == pytest.approx(0.085, abs=1e-3)


def test_a_push_lost_before_the_object_would_move_far_is_not_cut(tmp_path):
    """Lost 5 cm along, the object would move 2.5 cm (the tool first closes the 2 cm protecting gap):
    less than ``mission.push_min_motion``, so that stroke is not cut and the push is not taken."""
    strokes, events = _pen_mission_with_lost_strokes(tmp_path, 0.05, first_only=False, max_ticks=200)
    assert strokes and all(s > 0.05 for s in strokes)  # never a cut one
    assert not any(e["event"] == "push" for e in events)


def test_a_carry_stopped_by_the_pile_in_its_bin_lets_go_there(tmp_path):
    """The camera does not see into the bins: a 17 cm block standing in the gripper arm's bin (20 kg,
    put there after the scene settled, off its centre) stops the carry of a grasped box, whose bottom
    hangs under the fingers at the 20 cm release height, with the box's centre over the bin. The arm
    comes to rest, lets go where it stopped (held where it rests, so that the plans made meanwhile
    start where it is) and goes straight up from there: the attempt succeeds (``stopped_over_bin``),
    no motion fails and the box lies in the bin. Where a stopped carry may let go: the held box's
    centre 1 cm or more inside the bin's walls."""
    import mujoco

    from behaviors.pick import BIN_DROP_MARGIN, centre_inside_bin
    from executive.config import load_config
    from executive.mission import Mission
    from planning.collision_world import AttachedObject
    from robot.scene import load_scene
    from robot.transforms import make_T

    scene = tmp_path / "post.yaml"
    scene.write_text("objects:\n  - {name: box, shape: box, size: [0.04, 0.04, 0.03], mass: 0.25, pose: {xyz: [0.40, -0.15, 0.015]}}\n"
                     "  - {name: post, shape: box, size: [0.05, 0.05, 0.17], mass: 20.0, friction: 1.5,"
                     " pose: {xyz: [0.50, 0.30, 0.025], rpy: [0, 1.5708, 0]}}\n")
    cfg = load_config(overrides={"robot": {"backend": "mujoco"}, "mission": {"pictures": False}})
    out = tmp_path / "out"
    m = Mission(cfg, load_scene(scene, cfg), seed=0, method="grasp-only", out_dir=out, max_attempts=1)
    d, be = cfg.world.dropoff, m.backend
    centre, half = np.asarray(d.right, float), 0.5 * np.asarray(d.bin_size[:2], float)
    joint = be.model.body_jntadr[be._object_bodies["post"]]
    qa, va = be.model.jnt_qposadr[joint], be.model.jnt_dofadr[joint]
    # Standing on the bin's floor, 3 cm from its centre away from where the carry comes in: the box
    # is stopped over the bin's middle and falls beside the block.
    be.data.qpos[qa:qa + 7] = [centre[0] - 0.025, centre[1] - 0.017, 0.091, 1.0, 0.0, 0.0, 0.0]
    be.data.qvel[va:va + 6] = 0.0
    mujoco.mj_forward(be.model, be.data)
    be.run_for(0.5)
    summary = m.run()  # a motion planned before the arm came to rest would raise when it starts
    events = read_events(out / "mission.jsonl")
    attempts = [e for e in events if e["event"] == "attempt"]
    assert [(e["object"], e["success"], e.get("stopped_over_bin")) for e in attempts] == [("box", True, True)]
    assert not [e for e in events if e["event"] == "failure"]
    # Let go on the pile, the fingers leave it straight up first (sideways they would drag the box).
    clear = [e for e in events if e["event"] == "plan" and e["purpose"] == "place-clear"]
    assert len(clear) == 1 and clear[0]["ok"] and clear[0]["t_sim"] >= attempts[0]["t_sim"]
    p = be.object_poses()["box"][:3, 3]
    assert np.all(np.abs(p[:2] - centre) <= half) and p[2] < d.bin_size[2]
    assert summary["successes"] == 1 and "box" in summary.get("removed_objects", ["box"])
    held = AttachedObject("right", (0.02, 0.02, 0.015), make_T(None, [0.0, 0.0, 0.015]))
    inside = half[0] - BIN_DROP_MARGIN
    for dx, ok in [(0.0, True), (inside - 1e-4, True), (inside + 1e-3, False), (-inside - 1e-3, False)]:
        T = make_T(None, [centre[0] + dx, centre[1], 0.2])
        assert centre_inside_bin(m, "right", held, T) is ok, dx
