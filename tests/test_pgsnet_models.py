"""The PGS models: tiny versions overfit one synthetic scene; U-Net / ESP shapes; mean shift; the scorer."""

import numpy as np
import pytest
import torch

from perception.pgsnet.bins import PrehensileCoding
from perception.pgsnet.dataset import collate_prehensile, prehensile_targets, segmentation_inputs
from perception.pgsnet.losses import prehensile_loss, segmentation_loss
from perception.pgsnet.meanshift import cluster_centres
from perception.pgsnet.metrics import overlap_prf
from perception.pgsnet.pointnet2 import build_plan
from perception.pgsnet.prehensile import PrehensileNet, decode_grasps, decode_suctions, pose_nms
from perception.pgsnet.scorer import LearnedScorer, load_models
from perception.pgsnet.synthetic import synthetic_sample, tiny_network_config
from perception.pgsnet.train import save_model
from perception.pgsnet.unet import ESPModule, SegmentationUNet


@pytest.fixture(scope="module")
def tiny(cfg):
    return tiny_network_config(cfg.network)


@pytest.fixture(scope="module")
def scene():
    return synthetic_sample(np.random.default_rng(7))


@pytest.fixture(scope="module")
def trained(tiny, scene):
    """Both tiny models overfit on the one scene (module-scoped: trained once)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny tensors: one thread is as fast and does not spin against other jobs
    torch.manual_seed(0)
    sample, _, _ = scene
    coding = PrehensileCoding.from_config(tiny.bins)
    plan, targets = collate_prehensile([(build_plan(sample["points"], tiny.prehensile),
                                         prehensile_targets(sample, sample["points"], coding))])
    pre = PrehensileNet(tiny.prehensile, coding)
    opt = torch.optim.Adam(pre.parameters(), lr=0.005)
    pre_losses = []
    for _ in range(150):
        terms = prehensile_loss(pre(plan), targets, tiny.loss)
        opt.zero_grad()
        terms["total"].backward()
        opt.step()
        pre_losses.append(terms["total"].item())
    with torch.no_grad():  # BatchNorm statistics of the final weights (the running ones lag behind)
        for m in pre.modules():
            if isinstance(m, torch.nn.BatchNorm1d):
                m.reset_running_stats()
                m.momentum = None  # cumulative average
        pre(plan)
    d = {k: torch.from_numpy(v)[None] for k, v in segmentation_inputs(sample, tiny.segmentation).items()}
    seg = SegmentationUNet(tiny.segmentation)
    opt = torch.optim.Adam(seg.parameters(), lr=0.005)
    seg_losses = []
    for _ in range(150):
        terms = segmentation_loss(seg(d["input"]), d, tiny.loss)
        opt.zero_grad()
        terms["total"].backward()
        opt.step()
        seg_losses.append(terms["total"].item())
    torch.set_num_threads(threads)
    return pre.eval(), seg.eval(), pre_losses, seg_losses, plan, targets


def test_tiny_prehensile_model_overfits_one_scene(trained):
    _, _, losses, _, _, _ = trained
    assert np.mean(losses[-5:]) < 0.1 * losses[0]


def test_tiny_unet_overfits_one_scene(trained):
    _, _, _, losses, _, _ = trained
    assert np.mean(losses[-5:]) < 0.1 * losses[0]


def test_overfit_model_finds_the_labelled_points_and_decodes_proper_poses(trained, tiny, scene):
    pre, _, _, _, plan, targets = trained
    sample, _, _ = scene
    coding = PrehensileCoding.from_config(tiny.bins)
    with torch.no_grad():
        out = pre(plan)
    for head in ("grasp", "suction"):
        pos = targets[head]["positive"]
        n = int(pos.sum())
        assert n > 10
        top = torch.topk(out[head]["logit"], n).indices  # the n most confident points are the labelled ones
        assert pos[top].float().mean() > 0.85
    g = decode_grasps(out, sample["points"], coding, 0.5)
    R = g.poses[:, :3, :3]
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-6)
    # decoded centres are near the labelled ones
    err = np.linalg.norm(g.poses[:, :3, 3] - sample["grasp_center"][g.point_idx], axis=1)
    assert np.median(err) < 0.01
    s = decode_suctions(out, sample["points"], coding, 0.5)
    np.testing.assert_allclose(s.poses[:, :3, 3], sample["points"][s.point_idx], atol=1e-6)
    assert np.median(s.poses[:, 2, 2]) < -0.95  # top faces: approach straight down


def test_pose_nms_keeps_one_per_cluster():
    T = np.tile(np.eye(4), (4, 1, 1))
    T[1, :3, 3] = [0.001, 0, 0]  # near duplicate of 0
    T[2, :3, 3] = [0.1, 0, 0]
    T[3, :3, :3] = np.diag([-1.0, -1.0, 1.0])  # pose 0 turned by pi about z: the same parallel-jaw grasp
    keep = pose_nms(T, np.array([0.9, 0.95, 0.5, 0.1]), 0.01, 0.5, 10, symmetric_y=True)
    assert list(keep) == [1, 2]
    keep_asym = pose_nms(T, np.array([0.9, 0.95, 0.5, 0.1]), 0.01, 0.5, 10)
    assert list(keep_asym) == [1, 2, 3]


def test_esp_module_and_unet_shapes(tiny, cfg):
    esp = ESPModule(16, 16, 4, 4)
    x = torch.randn(2, 16, 20, 24)
    assert esp(x).shape == x.shape and esp.residual
    assert [b.dilation[0] for b in esp.branches] == [1, 2, 4, 8]
    net = SegmentationUNet(cfg.network.segmentation)
    out = net(torch.randn(1, 3, 64, 80))
    assert out["fg_logits"].shape == (1, 3, 64, 80) and out["offsets"].shape == (1, 3, 64, 80)
    # the 6th, 8th and 10th convolutions are ESP modules
    assert isinstance(net.enc3[1], ESPModule) and isinstance(net.enc4[1], ESPModule) and isinstance(net.bottleneck[1], ESPModule)
    assert net.bottleneck[0][0].dilation[0] == cfg.network.segmentation.bottleneck_dilation
    assert any(isinstance(m, torch.nn.GroupNorm) for m in net.enc1.modules())


def test_mean_shift_separates_two_blobs(rng):
    a = rng.normal([0.3, 0.1, 0.02], 0.004, (300, 3))
    b = rng.normal([0.4, -0.1, 0.03], 0.004, (200, 3))
    labels, modes = cluster_centres(np.vstack([a, b]), bandwidth=0.02, num_seeds=50)
    assert len(modes) == 2
    assert len(set(labels[:300])) == 1 and len(set(labels[300:])) == 1 and labels[0] != labels[300]
    assert labels[0] == 1  # the bigger cluster gets id 1
    np.testing.assert_allclose(modes[0], [0.3, 0.1, 0.02], atol=0.002)
    flat, _ = cluster_centres(np.vstack([a, b]), bandwidth=0.02, kernel="flat", num_seeds=50)
    assert len(np.unique(flat)) == 2
    small, _ = cluster_centres(np.vstack([a, b[:5]]), bandwidth=0.02, num_seeds=50, min_size=10)
    assert set(small[300:]) == {0}  # a cluster below min_size is dropped


def test_scorer_on_the_overfit_models(trained, tiny, scene, tmp_path):
    pre, seg, _, _, _, _ = trained
    save_model(tmp_path / "prehensile.pt", "prehensile", pre, tiny)
    save_model(tmp_path / "segmentation.pt", "segmentation", seg, tiny)
    models = load_models(tmp_path)
    sample, sc, _ = scene
    # the reloaded model computes the same outputs
    plan, _ = collate_prehensile([(build_plan(sample["points"], tiny.prehensile),
                                   prehensile_targets(sample, sample["points"], PrehensileCoding.from_config(tiny.bins)))])
    with torch.no_grad():
        torch.testing.assert_close(models.prehensile(plan)["grasp"]["logit"], pre(plan)["grasp"]["logit"])
    scorer = LearnedScorer(models)
    props = scorer.predict({"cloud": sc.cloud, "xyz_world": sc.xyz_world, "valid": sc.valid, "cloud_pixel": sc.cloud_pixel})
    assert len(props.grasp_poses) > 0 and len(props.suction_poses) > 0
    assert np.all(np.diff(props.grasp_scores) <= 0) and len(props.grasp_poses) <= tiny.inference.max_grasps
    assert np.all((props.grasp_widths > 0) & (props.grasp_widths <= tiny.bins.width_range_m[1] + 0.01))
    # instances match the scene's objects
    inst_gt = np.where(sc.seg >= 2, sc.seg - 1, 0)
    assert overlap_prf(props.instance_map, inst_gt)["F"] > 0.7
    majority, total = 0, 0
    for inst in props.instances:  # instances hold (almost only) one object's points each
        owners = np.asarray(sc.cloud_object)[inst["points"]]
        assert np.median(owners) >= 0
        majority, total = majority + np.bincount(owners + 1).max(), total + len(owners)
        np.testing.assert_allclose(inst["centroid"], sc.cloud[inst["points"]].mean(axis=0), atol=1e-6)
    assert majority >= 0.9 * total
    js = props.to_json()
    assert set(js) == {"grasps", "suctions", "instances", "pushes"}
    assert len(js["grasps"][0]["pose"]["quat"]) == 4 and isinstance(js["grasps"][0]["width"], float)
    # without cloud_pixel, cloud points are matched to the labelled pixels in 3-D
    props2 = scorer.predict({"cloud": sc.cloud, "xyz_world": sc.xyz_world})
    assert len(props2.instances) == len(props.instances)
