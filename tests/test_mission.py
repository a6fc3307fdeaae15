"""Clearing missions end to end (kinematic and MuJoCo backends) and the mission CLI."""

import json
from pathlib import Path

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


def test_short_mujoco_mission_clears_the_table(tmp_path):
    assert main(["clear", "--scene", str(SCENE), "--backend", "mujoco", "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["removed"] == 3, summary
    assert summary["success_rate"] >= 0.75
    assert summary["wall_time_s"] < summary["sim_time_s"] + summary["compute_time_s"]
    held = [e["object"] for e in read_events(tmp_path / "mission.jsonl") if e["event"] == "attempt" and e["success"]]
    assert set(held) == {"cube", "flat_box", "dowel"}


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
