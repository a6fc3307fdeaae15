"""`pgs scene` end to end: the files INTERFACES.md lists, with their types, deterministic per seed,
and a written scene.yaml that reproduces the capture when given back as --scene."""

import json

import mujoco
import numpy as np
import pytest
import yaml

from executive.cli import main
from robot.scene import load_scene

W, H = 200, 150


@pytest.fixture(scope="module")
def config_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("cfg") / "small.yaml"
    p.write_text(yaml.safe_dump({"world": {"camera": {"resolution": [W, H]}}, "sensor": {"cloud_points": 2000}}))
    return p


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, config_file):
    out = tmp_path_factory.mktemp("scene")
    assert main(["scene", "--objects", "8", "--seed", "2", "--config", str(config_file), "--no-noise", "--out", str(out)]) == 0
    return out


def test_scene_writes_every_file_in_its_format(run_dir):
    depth = np.load(run_dir / "depth.npy")
    seg = np.load(run_dir / "seg.npy")
    assert depth.shape == (H, W) and depth.dtype == np.float32 and (depth == 0).any() and (depth > 0).any()
    assert seg.shape == (H, W) and seg.dtype == np.int32 and set(np.unique(seg)) <= set(range(10))
    cam = json.loads((run_dir / "camera.json").read_text())
    assert cam["width"] == W and cam["height"] == H
    assert np.asarray(cam["K"]).shape == (3, 3) and np.asarray(cam["T_world_camera"]).shape == (4, 4)
    with np.load(run_dir / "cloud.npz") as z:
        pts = z["points"]
        assert pts.dtype == np.float32 and pts.shape == (2000, 3)
    from PIL import Image

    for png in ("depth.png", "seg.png", "overhead.png"):
        img = np.asarray(Image.open(run_dir / png))
        assert img.shape == (H, W, 3) and img.std() > 5, png
    scene = load_scene(run_dir / "scene.yaml")
    assert len(scene.objects) == 8 and not scene.settle
    m = mujoco.MjModel.from_xml_path(str(run_dir / "scene.xml"))
    assert sum(m.body(i).name.startswith("object_") for i in range(m.nbody)) == 8


def test_same_seed_same_files(run_dir, config_file, tmp_path):
    assert main(["scene", "--objects", "8", "--seed", "2", "--config", str(config_file), "--no-noise", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "scene.yaml").read_text() == (run_dir / "scene.yaml").read_text()
    for name in ("depth.npy", "seg.npy"):
        assert np.array_equal(np.load(tmp_path / name), np.load(run_dir / name))


def test_written_scene_given_back_reproduces_the_capture(run_dir, config_file, tmp_path):
    assert main(["scene", "--scene", str(run_dir / "scene.yaml"), "--config", str(config_file), "--no-noise",
                 "--out", str(tmp_path)]) == 0
    a, b = np.load(run_dir / "depth.npy"), np.load(tmp_path / "depth.npy")
    sa, sb = np.load(run_dir / "seg.npy"), np.load(tmp_path / "seg.npy")
    assert np.mean(sa == sb) > 0.999
    both = (a > 0) & (b > 0)
    assert np.median(np.abs(a[both] - b[both])) < 1e-5  # poses are written to 1e-6 m / rad
