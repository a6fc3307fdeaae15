"""The on-disk sample format, the datasets and the training loops (checkpoints, resume, CSV, PNG)."""

import csv
import dataclasses
import math

import numpy as np
import pytest
import torch

from perception.pgsnet.bins import PrehensileCoding, decode_params, pose_from_params
from perception.pgsnet.dataset import (
    PrehensileDataset, SampleFormatError, SegmentationDataset, read_sample, rotate_about_z, split_files, write_sample)
from perception.pgsnet.scorer import load_models
from perception.pgsnet.synthetic import synthetic_sample, tiny_network_config
from perception.pgsnet.scorer import SHIPPED_WEIGHTS
from perception.pgsnet.train import (
    TrainingError, build_model, init_weights, load_model, train_prehensile, train_segmentation)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def tiny(cfg):
    t = tiny_network_config(cfg.network)
    fast = dict(batch_size=2, iterations=4, checkpoint_every=2, num_workers=0, val_fraction=0.3, plateau_patience=0)
    return dataclasses.replace(t, train_prehensile=dataclasses.replace(t.train_prehensile, **fast),
                               train_segmentation=dataclasses.replace(t.train_segmentation, **fast))


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("samples")
    rng = np.random.default_rng(3)
    for i in range(5):
        write_sample(d / f"scene_{i:03d}.npz", synthetic_sample(rng)[0])
    return d


def test_sample_round_trip_and_pose_reconstruction(data_dir):
    rng = np.random.default_rng(4)
    sample, sc, lab = synthetic_sample(rng)
    back = read_sample(write_sample(data_dir.parent / "one" / "s.npz", sample))
    for k in ("points", "grasp_center", "grasp_angles", "xyz_image", "center_offset"):
        np.testing.assert_allclose(back[k], sample[k], atol=1e-6)
    assert back["fg_label"].dtype == np.uint8 and set(np.unique(back["fg_label"])) <= {0, 1, 2}
    # the stored angles rebuild the labelled TCP poses (up to the parallel-jaw turn by pi)
    pos = back["grasp_positive"]
    T = pose_from_params(back["grasp_center"][pos], back["grasp_angles"][pos])
    z_err = np.abs(np.einsum("ni,ni->n", T[:, :3, 2], lab.grasp_pose[pos][:, :3, 2]) - 1)
    y_dot = np.abs(np.einsum("ni,ni->n", T[:, :3, 1], lab.grasp_pose[pos][:, :3, 1]))
    assert z_err.max() < 1e-5 and y_dot.min() > 1 - 1e-5
    # suction targets share one yaw (the cup is free about its axis) and keep the labelled approach
    spos = back["suction_positive"]
    assert np.all(back["suction_angles"][spos, 2] == 0.0)
    Ts = pose_from_params(back["points"][spos], back["suction_angles"][spos])
    np.testing.assert_allclose(Ts[:, :3, 2], lab.suction_pose[spos][:, :3, 2], atol=1e-6)
    # the centre offsets point at the objects' centres
    inst = back["instance"]
    k = inst.max()
    m = inst == k
    np.testing.assert_allclose((back["xyz_image"][m] + back["center_offset"][m]).mean(axis=0),
                               sc.objects[k - 1].center, atol=1e-5)


def test_malformed_samples_name_the_key(tmp_path):
    sample = synthetic_sample(np.random.default_rng(5))[0]
    bad = dict(sample)
    bad.pop("grasp_score")
    with pytest.raises(SampleFormatError, match="missing key 'grasp_score'"):
        write_sample(tmp_path / "a.npz", bad)
    bad = dict(sample, grasp_width=np.zeros(7))
    with pytest.raises(SampleFormatError, match="grasp_width"):
        write_sample(tmp_path / "b.npz", bad)
    (tmp_path / "c.npz").write_bytes(b"not a zip")
    with pytest.raises(SampleFormatError, match="cannot read sample"):
        read_sample(tmp_path / "c.npz")


def test_rotation_augmentation_keeps_targets_consistent():
    sample = synthetic_sample(np.random.default_rng(6))[0]
    rot = rotate_about_z(sample, 0.9, symmetric=True)
    pos = sample["grasp_positive"]
    T0 = pose_from_params(sample["grasp_center"][pos], sample["grasp_angles"][pos])
    T1 = pose_from_params(rot["grasp_center"][pos], rot["grasp_angles"][pos])
    c, s = math.cos(0.9), math.sin(0.9)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    # approach axes turn with the scene; grasp centres keep their offset to their points, turned
    np.testing.assert_allclose(T1[:, :3, 2], T0[:, :3, 2] @ Rz.T, atol=1e-5)
    off0 = sample["grasp_center"][pos] - sample["points"][pos]
    off1 = rot["grasp_center"][pos] - rot["points"][pos]
    np.testing.assert_allclose(off1, off0 @ Rz.T, atol=1e-5)


def test_datasets_produce_batches(data_dir, tiny):
    files = sorted(data_dir.glob("*.npz"))
    coding = PrehensileCoding.from_config(tiny.bins)
    ds = PrehensileDataset(files, tiny.prehensile, coding, augment=True, seed=1)
    i = int(np.argmax([read_sample(f)["grasp_positive"].sum() for f in files]))
    plan, targets = ds[i]
    assert len(plan.xyz[0]) == tiny.prehensile.num_points
    g = targets["grasp"]
    assert g["bins"].shape == (tiny.prehensile.num_points, 7) and g["positive"].any()
    # bins decode back to the (augmented) targets: the centre offsets stay within the search range
    vals = decode_params(coding.grasp, g["bins"][g["positive"]], g["res"][g["positive"]])
    assert np.all(np.abs(vals[:, :3]) <= tiny.bins.center_range_m + 1e-6)
    same = PrehensileDataset(files, tiny.prehensile, coding, augment=True, seed=1)[i][0]
    np.testing.assert_array_equal(same.xyz[0], plan.xyz[0])  # seeded augmentation
    seg = SegmentationDataset(files, tiny.segmentation)[0]
    assert seg["input"].shape[1] % 16 == 0 and seg["input"].shape[2] % 16 == 0
    assert seg["fg_label"].shape == seg["input"].shape[1:] == seg["valid"].shape
    train, val = split_files(files, 0.3)
    assert set(train) | set(val) == set(files) and not set(train) & set(val) and val


def test_training_writes_checkpoints_metrics_curves_and_resumes(data_dir, tmp_path, tiny):
    out = tmp_path / "run"
    s1 = train_prehensile(data_dir, out, tiny, device="cpu", seed=3, progress=False)
    assert s1["iterations"] == 4
    for name in ("prehensile.pt", "checkpoint_prehensile.pt", "metrics_prehensile.csv", "loss_prehensile.png"):
        assert (out / name).exists(), name
    rows = list(csv.DictReader(open(out / "metrics_prehensile.csv")))
    assert int(rows[-1]["step"]) == 4 and float(rows[-1]["train_total"]) > 0 and rows[-1]["val_total"] != ""
    # resume: asking for more iterations continues from step 4
    s2 = train_prehensile(data_dir, out, tiny, device="cpu", seed=3, progress=False, iterations=6)
    assert s2["iterations"] == 6
    rows = list(csv.DictReader(open(out / "metrics_prehensile.csv")))
    assert [int(r["step"]) for r in rows][-1] == 6 and int(rows[0]["step"]) <= 4
    # the same seed gives the same first run
    s3 = train_prehensile(data_dir, tmp_path / "run2", tiny, device="cpu", seed=3, progress=False)
    assert s3["val"]["total"] == pytest.approx(s1["val"]["total"], rel=1e-4)
    seg = train_segmentation(data_dir, out, tiny, device="cpu", seed=3, progress=False)
    assert seg["iterations"] == 4 and (out / "segmentation.pt").exists() and (out / "loss_segmentation.png").exists()
    models = load_models(out)
    assert models.prehensile is not None and models.segmentation is not None
    assert models.prehensile_cfg.prehensile == tiny.prehensile  # the architecture travels with the weights
    model, ncfg, info = load_model(out / "prehensile.pt")
    assert info["seed"] == 3 and not model.training


def test_bad_device_and_missing_data(tmp_path, tiny, data_dir):
    if not torch.cuda.is_available():
        with pytest.raises(TrainingError, match="cuda"):
            train_prehensile(data_dir, tmp_path / "x", tiny, device="cuda", progress=False)
    with pytest.raises(TrainingError, match="valid: cpu, cuda"):
        train_prehensile(data_dir, tmp_path / "x", tiny, device="tpu", progress=False)
    with pytest.raises(SampleFormatError, match="no .npz samples"):
        train_segmentation(tmp_path / "empty", tmp_path / "y", tiny, progress=False)
    with pytest.raises(FileNotFoundError, match="prehensile.pt"):
        load_models(tmp_path)


def test_fine_tuning_starts_from_the_given_weights_and_rejects_misfits(data_dir, tmp_path, tiny):
    first = train_prehensile(data_dir, tmp_path / "a", tiny, device="cpu", seed=3, progress=False)
    trained, _, _ = load_model(tmp_path / "a" / "prehensile.pt")
    fresh = build_model("prehensile", tiny)
    assert any(not torch.equal(v, trained.state_dict()[k]) for k, v in fresh.state_dict().items())
    init_weights(fresh, "prehensile", tmp_path / "a" / "prehensile.pt")
    assert all(torch.equal(v, trained.state_dict()[k]) for k, v in fresh.state_dict().items())
    # a fine-tuning run records where it started and goes on from the first run's end: after its
    # first step the validation loss is already below the first run's after all four
    tuned = train_prehensile(data_dir, tmp_path / "b", tiny, device="cpu", seed=3, progress=False,
                             init=tmp_path / "a" / "prehensile.pt")
    _, _, info = load_model(tmp_path / "b" / "prehensile.pt")
    assert info["init"] == str(tmp_path / "a" / "prehensile.pt") and tuned["iterations"] == 4
    val = {r: [float(x["val_total"]) for x in csv.DictReader(open(tmp_path / r / "metrics_prehensile.csv"))] for r in "ab"}
    assert val["b"][0] < val["a"][-1] == pytest.approx(first["val"]["total"], rel=1e-4)
    # misfits are one-line errors naming the file
    with pytest.raises(TrainingError, match="not a segmentation model") as e:
        init_weights(build_model("segmentation", tiny), "segmentation", tmp_path / "a" / "prehensile.pt")
    assert "\n" not in str(e.value)
    with pytest.raises(TrainingError, match="does not fit the configured prehensile network") as e:
        init_weights(build_model("prehensile", tiny), "prehensile", SHIPPED_WEIGHTS / "prehensile.pt")
    assert "\n" not in str(e.value)
    with pytest.raises(TrainingError, match="is not a file"):
        init_weights(fresh, "prehensile", tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(TrainingError, match="not a PGS model file"):
        init_weights(fresh, "prehensile", tmp_path / "junk.pt")


def test_training_only_the_suction_head_keeps_the_backbone_and_the_grasps(data_dir, tmp_path, tiny):
    train_prehensile(data_dir, tmp_path / "a", tiny, device="cpu", seed=3, progress=False)
    start, _, _ = load_model(tmp_path / "a" / "prehensile.pt")
    train_prehensile(data_dir, tmp_path / "b", tiny, device="cpu", seed=3, progress=False,
                     init=tmp_path / "a" / "prehensile.pt", only=["suction_head"])
    tuned, _, info = load_model(tmp_path / "b" / "prehensile.pt")
    assert info["only"] == ["suction_head"]
    before, after = start.state_dict(), tuned.state_dict()
    for k in before:  # weights and the normalization statistics alike
        same = torch.equal(before[k], after[k])
        assert same == (not k.startswith("suction_head.")) or k.endswith("num_batches_tracked"), k
    assert any(not torch.equal(before[k], after[k]) for k in before if k.startswith("suction_head."))
    with pytest.raises(TrainingError, match=r"'neck' is not a part of the prehensile model \(valid: backbone, grasp_head, suction_head\)"):
        train_prehensile(data_dir, tmp_path / "c", tiny, device="cpu", progress=False, only=["neck"])
