"""The shipped PGS weights (perception/pgsnet/weights): they load the way ``pgs clear --scorer learned``
loads them, are small, record how they were trained, and turn one full-size scene (16,384 points,
the 1032 x 772 XYZ image) into proposals in the executive's format."""

import json

import numpy as np
import pytest
import torch

from perception.observation import Observation
from perception.pgsnet import synthetic
from perception.pgsnet.scorer import PREHENSILE_FILE, SEGMENTATION_FILE, SHIPPED_WEIGHTS, LearnedScorer, ModelLoadError
from perception.scorer import Proposals

pytestmark = pytest.mark.skipif(not (SHIPPED_WEIGHTS / PREHENSILE_FILE).exists(), reason="no shipped weights in this checkout")


@pytest.fixture(scope="module")
def scorer(cfg):
    from executive.mission import make_scorer

    threads = torch.get_num_threads()
    s = make_scorer("learned", cfg)  # what the mission builds for --scorer learned
    yield s
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def observation():
    rng = np.random.default_rng(3)
    sc = synthetic.render(synthetic.random_objects(6, rng), rng, num_points=16384)
    return Observation(points=np.asarray(sc.cloud, dtype=np.float64),
                       viewpoint=np.asarray(synthetic.SynthCamera().position, dtype=float),
                       xyz_image=np.where(sc.valid[..., None], sc.xyz_world, np.nan),
                       cloud_pixel=np.asarray(sc.cloud_pixel, dtype=np.int64)), sc


def test_shipped_files_are_small_and_record_their_training():
    for name in (PREHENSILE_FILE, SEGMENTATION_FILE):
        assert (SHIPPED_WEIGHTS / name).stat().st_size < 10e6
    card = (SHIPPED_WEIGHTS / "MODEL_CARD.md").read_text()
    assert "synthetic" in card and "pgs train prehensile" in card and "pgs train segmentation" in card
    metrics = json.loads((SHIPPED_WEIGHTS / "metrics.json").read_text())
    assert {"grasp", "suction", "segmentation", "note"} <= set(metrics) and "synthetic" in metrics["note"]
    assert metrics["model"]["shipped"] and metrics["data"]["split"] == "test"


def test_shipped_weights_load_as_the_missions_learned_scorer(scorer, cfg):
    assert isinstance(scorer, LearnedScorer) and scorer.name == "learned"
    m = scorer.models
    assert m.prehensile is not None and m.segmentation is not None
    assert not m.prehensile.training and not m.segmentation.training
    for kind in ("prehensile", "segmentation"):
        assert m.info[kind]["iterations"] > 0  # trained, not a fresh initialization
    assert tuple(m.prehensile_cfg.prehensile.sa_npoints) == (2048, 512, 128, 32)  # train_config.yaml's


def test_shipped_weights_propose_in_the_executives_format(scorer, observation):
    obs, sc = observation
    props = scorer.score(obs)
    assert isinstance(props, Proposals) and props.segmentation.method == "learned"
    assert len(props.instances) >= 1
    assert len(props.grasps) + len(props.suctions) > 0
    for sc_arr in (props.grasps.score, props.suctions.score):
        assert np.all((sc_arr >= 0) & (sc_arr <= 1)) and np.all(np.diff(sc_arr) <= 1e-12)
    g = props.grasps
    if len(g):
        R = g.T_world_tcp[:, :3, :3]
        np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-5)
        assert np.all((g.width >= 0) & (g.width <= scorer.rules.gripper.max_opening + 1e-9))
        ids = {i.id for i in props.instances}
        assert set(g.instance.tolist()) <= ids
    labels = props.segmentation.labels
    assert labels.shape == (len(obs.points),)
    js = json.loads(json.dumps(props.to_json()))  # plain JSON, as proposals.json
    assert {"grasps", "suctions", "instances", "pushes"} <= set(js) and js["segmentation"] == "learned"
    back = Proposals.from_json(js)
    assert len(back.grasps) == len(g) and len(back.suctions) == len(props.suctions)
    if len(g):
        np.testing.assert_allclose(back.grasps.T_world_tcp[0], g.T_world_tcp[0], atol=1e-5)


def test_a_directory_without_models_is_one_line(cfg, tmp_path):
    with pytest.raises(ModelLoadError) as e:
        LearnedScorer.load(cfg, tmp_path)
    assert "\n" not in str(e.value) and PREHENSILE_FILE in str(e.value)


def test_the_executives_learned_grasps_are_the_network_grasps_whose_hand_clears_the_scene(scorer, observation, cfg):
    """With ``network.inference.collision_check`` the executive gets, in the network's order, the
    grasps whose whole hand clears the observed objects and the table; without it, some of the
    network's grasps put a finger or the housing in what the sensor sees."""
    import dataclasses

    from perception.grasp_proposals import whole_hand_free
    from perception.geometry import voxel_downsample
    from perception.segmentation import TABLE

    obs, _ = observation
    assert not scorer.needs_object_ids  # the U-Net segments: the mission's captures carry no simulator ids
    seg = scorer.segment(obs)
    checked = scorer.score(obs, segmentation=seg).grasps
    raw_scorer = LearnedScorer(scorer.models, dataclasses.replace(scorer.inference, collision_check=False), "cpu", cfg)
    raw = raw_scorer.score(obs, segmentation=seg).grasps
    gcfg = cfg.proposals.grasp
    off = seg.labels != TABLE  # the learned segmentation labels the cloud (no image voxels)
    assert seg.dense_points is None
    obj, lab, _ = voxel_downsample(np.asarray(obs.points)[off], gcfg.collision_voxel, seg.labels[off])
    free = whole_hand_free(raw.T_world_tcp, raw.width, obj, seg.table_normal, seg.table_offset, gcfg, scorer.rules.gripper, lab, raw.instance)
    assert 0 < free.sum() < len(raw)  # the network alone proposes colliding hands here
    assert np.all(whole_hand_free(checked.T_world_tcp, checked.width, obj, seg.table_normal, seg.table_offset, gcfg,
                                  scorer.rules.gripper, lab, checked.instance))
    # the free ones of the unchecked list come first in the checked one, in the same order (the check
    # draws on a pool 3x as deep, so it can hold more)
    n = int(free.sum())
    assert len(checked) >= n
    np.testing.assert_allclose(checked.T_world_tcp[:n], raw.T_world_tcp[free], atol=1e-9)


def test_the_seal_check_keeps_the_learned_suctions_that_can_seal(scorer, observation, cfg):
    """``network.inference.seal_check``: of the network's suctions (in its order), those whose cup
    sits on a complete, flat ring of their own instance, as the analytic seal test finds it."""
    import dataclasses

    from perception.suction_proposals import ring_projector, seal_scores
    from scipy.spatial import cKDTree

    obs, _ = observation
    seg = scorer.segment(obs)
    assert scorer.inference.seal_check  # the default
    checked = scorer.score(obs, segmentation=seg).suctions
    plain_scorer = LearnedScorer(scorer.models, dataclasses.replace(scorer.inference, seal_check=False), "cpu", cfg)
    plain = plain_scorer.score(obs, segmentation=seg).suctions
    pts = np.asarray(obs.points, float)
    proj = ring_projector(pts, seg.labels, cKDTree(pts), cfg.proposals.suction, obs.xyz_image, obs.K, obs.T_world_camera)
    sealed = seal_scores(proj, plain.T_world_tcp[:, :3, 3], plain.T_world_tcp[:, :3, 2], plain.instance,
                         cfg.robot.suction_cup_radius, cfg.proposals.suction).score > 0
    assert 0 < sealed.sum() < len(plain)  # here half the network's suctions cannot seal
    np.testing.assert_allclose(checked.T_world_tcp, plain.T_world_tcp[sealed], atol=1e-12)
