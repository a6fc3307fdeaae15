"""The Scorer interface, proposals.json exactly as INTERFACES.md says, and ``pgs propose``."""

import json

import numpy as np
import pytest

from executive.cli import main
from perception.observation import Observation
from perception.scorer import AnalyticScorer, Proposals, Scorer
from proposal_scenes import box, overhead, pen
from robot.transforms import pose_to_T


@pytest.fixture(scope="module")
def scene_obs():
    return overhead([box((0.08, 0.06, 0.03), xy=(0.33, 0.05)), box((0.035, 0.035, 0.04), xy=(0.45, -0.15)),
                     pen(xy=(0.30, -0.30), yaw=0.4)], noise=0.0005)


@pytest.fixture(scope="module")
def props(cfg, scene_obs):
    return AnalyticScorer(cfg).score(scene_obs, rng=np.random.default_rng(0))


def test_analytic_scorer_is_a_scorer_and_finds_each_kind(cfg, props):
    assert issubclass(AnalyticScorer, Scorer)
    assert len(props.instances) == 3
    assert len(props.grasps) > 0 and len(props.suctions) > 0
    assert np.all(np.diff(props.grasps.score) <= 1e-12) and np.all(np.diff(props.suctions.score) <= 1e-12)
    assert set(props.timings_ms) >= {"segmentation", "normals", "grasp", "suction", "push", "total"}


def test_proposals_json_has_exactly_the_interface_fields(tmp_path, props):
    path = props.write_json(tmp_path / "proposals.json")
    doc = json.loads(path.read_text())
    assert {"grasps", "suctions", "instances", "pushes"} <= set(doc)
    for g in doc["grasps"]:
        assert {"pose", "width", "score"} <= set(g) and set(g["pose"]) == {"xyz", "rpy"}
    for s in doc["suctions"]:
        assert {"pose", "score"} <= set(s)
    for inst in doc["instances"]:
        assert {"id", "centroid", "points"} <= set(inst) and len(inst["centroid"]) == 3
    # TCP poses round-trip (z = approach).
    T = pose_to_T(doc["grasps"][0]["pose"])
    assert np.allclose(T, props.grasps.T_world_tcp[0], atol=1e-5)
    back = Proposals.from_json(doc)
    assert len(back.grasps) == len(props.grasps) and len(back.suctions) == len(props.suctions)
    assert np.allclose(back.suctions.T_world_tcp[:, :3, 2], props.suctions.T_world_tcp[:, :3, 2], atol=1e-5)
    assert [i.id for i in back.instances] == [i.id for i in props.instances]
    assert all(np.array_equal(a.points, b.points) for a, b in zip(back.instances, props.instances))


def test_scorer_accepts_a_bare_cloud_and_the_oracle(cfg, scene_obs):
    bare = AnalyticScorer(cfg).score(scene_obs.points)
    # Without the image, the sparse cloud may split the pen, but no instance mixes two objects.
    assert len(bare.instances) >= 3 and len(bare.grasps) > 0
    owners = [set(scene_obs.point_seg[i.points].tolist()) - {1} for i in bare.instances]
    assert all(len(o) == 1 for o in owners) and set().union(*owners) == {2, 3, 4}
    oracle = AnalyticScorer(cfg, segmentation="oracle").score(scene_obs)
    assert [i.id for i in oracle.instances] == [0, 1, 2]
    with pytest.raises(ValueError, match="oracle"):
        AnalyticScorer(cfg, segmentation="oracle").score(scene_obs.points)
    # Only the oracle asks the mission's captures for the simulator's object ids.
    assert AnalyticScorer(cfg, segmentation="oracle").needs_object_ids and not AnalyticScorer(cfg).needs_object_ids
    baseline = AnalyticScorer(cfg, suction_method="normal_std").score(scene_obs)
    assert baseline.suction_method == "normal_std" and len(baseline.suctions) > 0


def write_cloud_dir(tmp_path, obs):
    d = tmp_path / "scene"
    d.mkdir()
    np.savez(d / "cloud.npz", points=obs.points.astype(np.float32), pixels=obs.cloud_pixel)
    np.save(d / "depth.npy", obs.depth)
    np.save(d / "seg.npy", np.zeros(obs.depth.shape, np.int32))
    (d / "camera.json").write_text(json.dumps({"width": obs.depth.shape[1], "height": obs.depth.shape[0],
                                               "K": obs.K.tolist(), "T_world_camera": obs.T_world_camera.tolist()}))
    return d


def test_cli_propose_from_a_cloud_writes_json_and_png(tmp_path, capsys, scene_obs):
    d = write_cloud_dir(tmp_path, scene_obs)
    out = tmp_path / "out"
    assert main(["propose", "--cloud", str(d / "cloud.npz"), "--out", str(out), "--reach", "none"]) == 0
    doc = json.loads((out / "proposals.json").read_text())
    assert len(doc["instances"]) == 3 and doc["grasps"] and doc["suctions"] and doc["pushes"] == []
    png = (out / "proposals.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "grasps" in capsys.readouterr().out
    # Without camera files the picture is a top-down rendering of the cloud.
    bare = tmp_path / "bare.npz"
    np.savez(bare, points=scene_obs.points)
    assert main(["propose", "--cloud", str(bare), "--out", str(tmp_path / "out2"), "--reach", "none"]) == 0
    assert (tmp_path / "out2" / "proposals.png").exists()
    assert Observation.from_cloud_file(bare).K is None


@pytest.mark.parametrize("argv,message", [
    (["--cloud", "nope.npz"], "nope.npz: no such file"),
    (["--scene", "nope.yaml"], "nope.yaml: no such file"),
    ([], "give exactly one of --scene FILE or --cloud FILE.npz"),
])
def test_cli_propose_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    code = main(["propose", *argv, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0]


def test_cli_propose_rejects_a_cloud_file_without_points_and_oracle_without_ids(tmp_path, capsys, scene_obs):
    bad = tmp_path / "bad.npz"
    np.savez(bad, xyz=np.zeros((3, 3)))
    assert main(["propose", "--cloud", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "no 'points' array (keys: xyz)" in capsys.readouterr().err
    bare = tmp_path / "bare.npz"
    np.savez(bare, points=scene_obs.points)
    assert main(["propose", "--cloud", str(bare), "--segmentation", "oracle", "--out", str(tmp_path / "o")]) == 2
    assert "oracle needs the simulator's ids" in capsys.readouterr().err


SCENE = """objects:
  - {name: box_1, shape: box, size: [0.08, 0.06, 0.03], pose: {xyz: [0.35, 0.05, 0.015], rpy: [0, 0, 0.3]}}
  - {name: can_1, shape: cylinder, size: [0.018, 0.06], pose: {xyz: [0.40, -0.12, 0.03], rpy: [0, 0, 0]}}
settle: false
"""


def test_cli_propose_on_a_scene_file_end_to_end(tmp_path, capsys):
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    out = tmp_path / "out"
    assert main(["propose", "--scene", str(scene), "--out", str(out), "--reach", "none", "--segmentation", "oracle"]) == 0
    doc = json.loads((out / "proposals.json").read_text())
    assert [i["id"] for i in doc["instances"]] == [0, 1] and doc["segmentation"] == "oracle"
    assert {s["object"] for s in doc["suctions"]} == {0, 1}  # the box's and the standing can's flat tops
    assert {g["object"] for g in doc["grasps"]} == {1}  # the can (36 mm) fits the gripper; the box (60 x 80) does not
    assert (out / "proposals.png").exists()


def test_ik_reach_adapter_knows_each_arms_side(cfg):
    from executive.commands.propose import ik_reachable

    reach = ik_reachable(cfg)
    T = np.tile(np.diag([1.0, -1.0, -1.0, 1.0]), (2, 1, 1))  # top-down
    T[:, :3, 3] = [[0.40, -0.15, 0.05], [0.40, 0.50, 0.05]]
    assert reach("right", T).tolist() == [True, False]
