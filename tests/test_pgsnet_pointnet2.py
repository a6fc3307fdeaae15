"""PointNet++ geometry (FPS, ball query, 3-NN) and layer truths."""

import numpy as np
import pytest
import torch
from scipy.spatial import cKDTree

from perception.pgsnet.pointnet2 import (
    GroupScale, ball_query, build_plan, collate_plans, farthest_point_sample, three_nn)
from perception.pgsnet.synthetic import tiny_network_config


@pytest.mark.parametrize("method", ["bucket_kdline", "bucket_kdtree", "vanilla"])
def test_fps_covers_the_cloud(rng, method):
    pts = rng.uniform(0, 1, (3000, 3)).astype(np.float32)
    idx = farthest_point_sample(pts, 200, method, start_idx=5)
    assert len(np.unique(idx)) == 200
    np.testing.assert_array_equal(idx, farthest_point_sample(pts, 200, method, start_idx=5))  # deterministic
    if method == "vanilla":  # the bucket variants return their samples in another order
        assert idx[0] == 5
    # every point lies near a sample; a random subset of the same size leaves far bigger holes
    cover = cKDTree(pts[idx]).query(pts)[0].max()
    rand = cKDTree(pts[rng.choice(3000, 200, replace=False)]).query(pts)[0].max()
    assert cover < 0.8 * rand
    assert len(farthest_point_sample(pts[:10], 50, method)) == 10


def test_ball_query_stays_in_the_ball_and_pads_with_the_nearest(rng):
    pts = rng.uniform(0, 0.1, (500, 3))
    ctr = pts[:20]
    tree = cKDTree(pts)
    g_small, g_big = ball_query(tree, len(pts), ctr, (0.01, 0.03), (4, 16))
    assert g_small.shape == (20, 4) and g_big.shape == (20, 16)
    for g, r in ((g_small, 0.01), (g_big, 0.03)):
        d = np.linalg.norm(pts[g] - ctr[:, None], axis=2)
        assert np.all(d <= r + 1e-12)
        assert np.all(g[:, 0] == np.arange(20))  # the centroid itself is its nearest neighbour
    # an isolated point's group is itself repeated
    lone = np.vstack([pts, [[5.0, 5.0, 5.0]]])
    (g,) = ball_query(cKDTree(lone), len(lone), lone[-1:], (0.01,), (8,))
    assert np.all(g == len(lone) - 1)


def test_three_nn_weights_interpolate_exactly_at_coarse_points(rng):
    coarse = rng.uniform(0, 1, (50, 3))
    fine = np.vstack([coarse[:5], rng.uniform(0, 1, (30, 3))])
    idx, w = three_nn(cKDTree(coarse), fine)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=1e-6)
    assert np.all(idx[:5, 0] == np.arange(5)) and np.all(w[:5, 0] > 0.999)


def test_first_layer_trick_equals_grouping_first(rng):
    torch.manual_seed(0)
    layer = GroupScale(in_features=4, radius=0.05, widths=(8, 8)).eval()
    src = torch.from_numpy(rng.uniform(0, 0.2, (100, 3))).float()
    feat = torch.randn(100, 4)
    ctr_idx = torch.arange(0, 100, 10)
    group = torch.from_numpy(rng.integers(0, 100, (10, 6)))
    out = layer(src, feat, src[ctr_idx], group)
    # naive: gather [(x_j - x_i) / r, f_j], then the same layers
    rel = (src[group] - src[ctr_idx][:, None]) / 0.05
    x = torch.cat([rel, feat[group]], dim=2).reshape(60, 7)
    h = torch.relu(layer.first_bn(x @ layer.first.weight.t()))
    naive = layer.rest(h).view(10, 6, -1).amax(dim=1)
    torch.testing.assert_close(out, naive, rtol=1e-5, atol=1e-5)


def test_plan_shapes_and_batch_offsets(cfg, rng):
    ncfg = tiny_network_config(cfg.network)
    pc = ncfg.prehensile
    clouds = [rng.uniform(0, 0.3, (pc.num_points, 3)).astype(np.float32) for _ in range(2)]
    plans = [build_plan(c, pc) for c in clouds]
    p = plans[0]
    assert [len(x) for x in p.xyz] == [pc.num_points, *pc.sa_npoints]
    for level in range(len(pc.sa_npoints)):
        np.testing.assert_array_equal(p.xyz[level + 1], p.xyz[level][p.sample_idx[level]])
        for s, k in enumerate(pc.sa_nsamples[level]):
            assert p.group_idx[level][s].shape == (pc.sa_npoints[level], k)
    b = collate_plans(plans)
    n0, n1 = pc.num_points, pc.sa_npoints[0]
    assert b.xyz[0].shape == (2 * n0, 3)
    # the second cloud's indices point into its own rows
    g = b.group_idx[0][0][n1:]
    assert int(g.min()) >= n0
    torch.testing.assert_close(b.xyz[0][g[:, 0]], b.xyz[1][n1:])
