"""The PGS network pipeline end to end on tiny settings: ``pgs dataset`` (build, round trip, resume),
``pgs train`` (runs, resumes, one-line errors), ``pgs eval`` (metrics.json), the mesh checks behind
the metrics, and the shipped weights as the executive's scorer."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh
import yaml
from scipy.spatial import cKDTree

from executive.cli import main
from perception.labels import grasp_labels, suction_labels
from perception.pgsnet.builder import (GENERATOR_VERSION, read_manifest, read_truth, scene_seed, split_of, split_samples,
                                       truth_path)
from perception.pgsnet.dataset import read_sample
from perception.pgsnet.ground_truth import MeshJudge
from perception.tool_geometry import gripper_geometry, suction_geometry
from proposal_scenes import box, overhead, pen

SCENE = Path(__file__).parent / "data" / "three_objects.yaml"

#: Tiny settings: a 344 x 258 camera, 2,048 cloud points, 2-3 objects, tiny networks, a few steps.
TINY = {
    "world": {"camera": {"resolution": [344, 258]}},
    "sensor": {"cloud_points": 2048},
    "network": {
        "dataset": {"objects": [2, 3], "test_fraction": 0.15},
        "prehensile": {"num_points": 2048, "sa_npoints": [256, 64], "sa_radii_m": [[0.02, 0.04], [0.04, 0.08]],
                       "sa_nsamples": [[8, 16], [8, 16]],
                       "sa_mlps": [[[16, 16, 32], [16, 16, 32]], [[32, 32, 64], [32, 32, 64]]],
                       "fp_mlps": [[32, 32], [64, 64]], "head_channels": 32},
        "segmentation": {"input_stride": 2, "channels": [8, 16, 16, 32, 32]},
        "train_prehensile": {"batch_size": 2, "iterations": 2, "checkpoint_every": 1, "num_workers": 0, "val_fraction": 0.0},
        "train_segmentation": {"batch_size": 2, "iterations": 2, "checkpoint_every": 1, "num_workers": 0, "val_fraction": 0.0},
    },
}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _seed_with_one_test_scene() -> int:
    """A data set seed whose first scene is a test scene and whose second is a training scene."""
    for s in range(1000):
        if split_of(scene_seed(s, 0), 0.15) == "test" and split_of(scene_seed(s, 1), 0.15) == "train":
            return s
    raise AssertionError("no such seed below 1000")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("pgsnet")
    cfg = root / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    seed = _seed_with_one_test_scene()
    data = root / "data"
    assert main(["dataset", "--scenes", "2", "--seed", str(seed), "--out", str(data), "--config", str(cfg), "--quiet"]) == 0
    return {"root": root, "cfg": cfg, "data": data, "seed": seed}


def test_dataset_builds_splits_by_seed_and_round_trips(tiny, capsys):
    data, seed = tiny["data"], tiny["seed"]
    m = read_manifest(data)
    assert m["generator_version"] == GENERATOR_VERSION and m["seed"] == seed and m["complete"]
    assert m["counts"] == {"train": 1, "test": 1} and len(m["config_hash"]) == 16
    assert [e["seed"] for e in m["scenes"]] == [scene_seed(seed, 0), scene_seed(seed, 1)]
    test, train = split_samples(data, "test"), split_samples(data, "train")
    assert [f.name for f in test] == ["scene_00000.npz"] and [f.name for f in train] == ["scene_00001.npz"]
    for f, entry in zip(test + train, m["scenes"]):
        a = read_sample(f)
        t = read_truth(truth_path(f))
        assert a["points"].shape == (2048, 3) and a["xyz_image"].shape == (258, 344, 3)
        assert len(t.meshes) == entry["objects"] and 2 <= entry["objects"] <= 3
        # instance ids are the objects' scene order + 1; each object's centre is the mean of its pixels
        inst = a["instance"]
        assert set(np.unique(inst[a["valid"]])) - {0} <= set(range(1, entry["objects"] + 1))
        k = int(np.bincount(inst[a["valid"]].ravel())[1:].argmax()) + 1
        mine = (inst == k) & a["valid"]
        centre = (a["xyz_image"][mine] + a["center_offset"][mine]).mean(axis=0)
        np.testing.assert_allclose(centre, a["xyz_image"][mine].mean(axis=0), atol=1e-5)
        # the visible object points lie on their meshes
        pix = a["cloud_pixel"]
        obj = inst[pix[:, 0], pix[:, 1]] - 1
        on = np.flatnonzero(obj >= 0)
        assert len(on) > 20
        for j in np.unique(obj[on]):
            sel = on[obj[on] == j]
            dense = trimesh.sample.sample_surface(t.meshes[j], 40000, seed=0)[0]
            d, _ = cKDTree(dense).query(a["points"][sel].astype(float))
            assert np.median(d) < 0.002  # 0.5 mm depth noise, ~1 mm between the samples
        # positives only on objects
        assert not (a["grasp_positive"] & (obj < 0)).any() and not (a["suction_positive"] & (obj < 0)).any()
        ss = a["suction_score"][a["suction_positive"]]
        assert a["suction_positive"].any() and np.all((ss >= 0) & (ss <= 1))  # seal x wrench
    # resume: nothing rebuilt; another seed in the same directory is refused in one line
    before = {f: f.stat().st_mtime_ns for f in test + train}
    code, out, _ = run(capsys, "dataset", "--scenes", 2, "--seed", seed, "--out", data, "--config", tiny["cfg"], "--quiet")
    assert code == 0 and "1 train + 1 test" in out
    assert {f: f.stat().st_mtime_ns for f in test + train} == before
    code, _, err = run(capsys, "dataset", "--scenes", 2, "--seed", seed + 1, "--out", data, "--config", tiny["cfg"])
    assert code == 2 and "seed" in err and len(err.strip().splitlines()) == 1
    code, _, err = run(capsys, "dataset", "--scenes", 0, "--out", data)
    assert code == 2 and "--scenes" in err


def test_train_cli_trains_resumes_and_rejects_bad_input(tiny, capsys):
    out = tiny["root"] / "model"
    for kind in ("prehensile", "segmentation"):
        code, text, _ = run(capsys, "train", kind, "--data", tiny["data"], "--out", out, "--config", tiny["cfg"], "--quiet")
        assert code == 0 and f"{kind}: 2 iterations" in text
        for name in (f"{kind}.pt", f"checkpoint_{kind}.pt", f"metrics_{kind}.csv", f"loss_{kind}.png"):
            assert (out / name).exists(), name
    # a second call with more iterations resumes from the checkpoint
    code, text, _ = run(capsys, "train", "prehensile", "--data", tiny["data"], "--out", out, "--config", tiny["cfg"],
                        "--iterations", 4, "--quiet")
    assert code == 0 and "4 iterations" in text
    ck = torch.load(out / "checkpoint_prehensile.pt", weights_only=False)
    assert ck["step"] == 4
    rows = (out / "metrics_prehensile.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 4  # header + one row per epoch (one training scene: one step an epoch)
    for argv, needle in ((["train", "grasp", "--data", tiny["data"], "--out", out], "valid: prehensile, segmentation"),
                         (["train", "prehensile", "--data", tiny["root"] / "none", "--out", out], "--data"),
                         (["train", "prehensile", "--data", tiny["data"], "--out", out, "--device", "tpu"], "valid: cpu, cuda"),
                         (["train", "prehensile", "--data", tiny["data"], "--out", out, "--iterations", 0], "--iterations"),
                         (["train", "segmentation", "--data", tiny["data"], "--out", tiny["root"] / "ft", "--config", tiny["cfg"],
                           "--init", "shipped"], "does not fit the configured segmentation network"),
                         (["train", "prehensile", "--data", tiny["data"], "--out", tiny["root"] / "ft",
                           "--init", out / "segmentation.pt"], "not a prehensile model")):
        code, _, err = run(capsys, *argv)
        assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


@pytest.fixture(scope="module")
def tiny_models(tiny):
    """Both models trained 2 steps on the tiny data set (a directory of their own: no test order)."""
    model = tiny["root"] / "eval_model"
    for kind in ("prehensile", "segmentation"):
        assert main(["train", kind, "--data", str(tiny["data"]), "--out", str(model), "--config", str(tiny["cfg"]), "--quiet"]) == 0
    return model


def test_eval_cli_writes_metrics_for_every_method(tiny, tiny_models, capsys):
    model = tiny_models
    out = tiny["root"] / "eval"
    code, text, _ = run(capsys, "eval", "--data", tiny["data"], "--model", model, "--out", out, "--config", tiny["cfg"], "--quiet")
    assert code == 0, text
    m = json.loads((out / "metrics.json").read_text())
    assert m["data"]["scenes"] == 1 and m["data"]["split"] == "test" and "synthetic" in m["note"]
    assert set(m["grasp"]) == {"learned", "learned_executive", "antipodal", "labels"}
    assert set(m["suction"]) == {"learned", "learned_executive", "seal", "normal_std", "labels"}
    assert set(m["segmentation"]) == {"learned", "depth_edges", "euclidean"}
    for block in (m["grasp"], m["suction"]):
        for v in block.values():
            assert all(0.0 <= v[k] <= 1.0 for k in ("AP", "AP0.8", "AP0.4"))
    assert 0.0 <= m["segmentation"]["depth_edges"]["F"] <= 1.0 and m["timing_s"]["learned_total"]["median"] > 0
    assert "PGS network (learned)" in text and "synthetic data" in text
    code, _, err = run(capsys, "eval", "--data", tiny["root"] / "none", "--out", out)
    assert code == 2 and "--data" in err


# ------------------------------------------------------------------------------------------------
# The mesh checks behind the metrics, on hand-made cases
# ------------------------------------------------------------------------------------------------
def top_down(x, y, z, yaw=0.0):
    """T_world_tcp pointing straight down, closing axis at ``yaw`` from world y."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, 0] = [c, s, 0.0]
    T[:3, 1] = [s, -c, 0.0]
    T[:3, 2] = [0.0, 0.0, -1.0]
    T[:3, 3] = [x, y, z]
    return T


@pytest.fixture(scope="module")
def judge(cfg):
    meshes = [box((0.03, 0.03, 0.03), xy=(0.40, 0.0)), box((0.06, 0.04, 0.02), xy=(0.30, 0.15)),
              box((0.04, 0.04, 0.04), xy=(0.30, -0.15))]
    com = np.array([m.centroid for m in meshes])
    return MeshJudge(cfg, meshes, np.array([False, False, True]), np.array([0.05, 0.5, 0.05]), com, np.random.default_rng(0))


def test_mesh_judge_min_friction(judge):
    g = gripper_geometry()
    z = 0.03 - 0.01 + g.tip_z  # fingertips 1 cm below the cube's top (they are tip_z ahead of the TCP)
    straight = top_down(0.40, 0.0, z)
    turned = top_down(0.40, 0.0, z, yaw=np.radians(20))  # closing axis 20 deg off the faces' normal
    narrow = top_down(0.40, 0.0, z)
    empty = top_down(0.47, 0.0, z)
    low = top_down(0.40, 0.0, 0.005)  # fingertips under the table top
    mf = judge.grasp_min_friction(np.stack([straight, turned, narrow, empty, low]), np.array([0.04, 0.045, 0.02, 0.04, 0.04]))
    assert mf[0] < 1e-3
    assert mf[1] == pytest.approx(np.tan(np.radians(20)), abs=0.03)
    assert np.isinf(mf[2:]).all()  # the jaws inside the cube; nothing between the pads; into the table


def test_mesh_judge_suction_quality(judge, cfg):
    down = top_down(0.40, 0.0, 0.03)
    edge = top_down(0.40 + 0.012, 0.0, 0.03)  # the 10 mm cup hangs over the cube's edge
    porous = top_down(0.30, -0.15, 0.04)
    heavy_centre = top_down(0.30, 0.15, 0.02)
    heavy_off = top_down(0.30 + 0.018, 0.15, 0.02)
    q = judge.suction_quality(np.stack([down, edge, porous, heavy_centre, heavy_off]))
    assert q[0] > 0.95 and q[1] == 0.0 and q[2] == 0.0
    # wrench: 0.5 kg 18 mm off the cup axis against 15 N x 10 mm
    expect = 1 - 0.5 * 9.81 * 0.018 / (cfg.robot.suction_hold_force * cfg.robot.suction_cup_radius)
    assert q[3] > 0.95 and q[4] == pytest.approx(max(expect, 0.0) * q[3], abs=0.02)
    seal_only = judge.suction_quality(np.stack([heavy_off]), wrench=False)
    assert seal_only[0] > 0.95


def test_visible_only_labels_match_the_full_labels(cfg):
    meshes = [box((0.03, 0.03, 0.03), xy=(0.40, 0.0)), pen(xy=(0.40, 0.12)), box((0.05, 0.03, 0.04), xy=(0.40, 0.05))]
    obs = overhead(meshes)
    obj = np.where(obs.point_seg >= 2, obs.point_seg - 2, -1)
    eye = [np.eye(4)] * 3
    full = grasp_labels(meshes, eye, obs.points, obj, cfg.proposals, gripper_geometry(), np.random.default_rng(1))
    fast = grasp_labels(meshes, eye, obs.points, obj, cfg.proposals, gripper_geometry(), np.random.default_rng(1), visible_only=True)
    np.testing.assert_array_equal(full.score, fast.score)  # the same scores (ties may pick another equal grasp)
    assert len(fast.grasps) <= len(full.grasps)
    cup = suction_geometry(0.01)
    s_full = suction_labels(meshes, eye, obs.points, obj, cfg.proposals, cup, np.random.default_rng(2))
    s_fast = suction_labels(meshes, eye, obs.points, obj, cfg.proposals, cup, np.random.default_rng(2), visible_only=True)
    np.testing.assert_array_equal(s_full.score, s_fast.score)
    np.testing.assert_array_equal(s_full.positive, s_fast.positive)


def test_housing_only_collision_test_checks_every_hand(cfg):
    """A batch of hands whose second one has the cube in its housing (the housing-only test once looked
    at the first hand only)."""
    from perception.grasp_proposals import gripper_in_collision

    g = gripper_geometry()
    pts = trimesh.sample.sample_surface(box((0.03, 0.03, 0.03), xy=(0.40, 0.0)), 3000, seed=0)[0]
    free = top_down(0.20, 0.0, 0.05)
    inside = top_down(0.40, 0.0, 0.0)  # TCP at the table: the housing sinks into the cube
    hit = gripper_in_collision(np.stack([free, inside]), np.array([0.04, 0.04]), cKDTree(pts), pts, g, 0.05, fingers=False)
    assert hit.tolist() == [False, True]
