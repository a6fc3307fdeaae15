"""Instance segmentation: table removal, Euclidean clustering (cloud and organized image), oracle."""

import numpy as np

from perception.normals import estimate_normals
from perception.segmentation import NOISE, TABLE, euclidean_segmentation, oracle_segmentation
from proposal_scenes import box, overhead, pen


def seg_of(cfg, obs, image=True):
    s = cfg.proposals.segmentation
    return euclidean_segmentation(obs.points, s.table_distance, s.table_fit_window, s.cluster_tolerance, s.min_cluster_points,
                                  obs.xyz_image if image else None, s.image_voxel, s.image_cluster_tolerance,
                                  s.side_merge_radius)


def test_table_points_are_removed_and_objects_clustered(cfg):
    meshes = [box((0.05, 0.04, 0.03), xy=(0.30, 0.2)), box((0.03, 0.03, 0.06), xy=(0.45, -0.1)),
              box((0.10, 0.06, 0.02), xy=(0.35, -0.35), yaw=1.0)]
    obs = overhead(meshes, noise=0.0005)
    for image in (True, False):
        seg = seg_of(cfg, obs, image)
        assert np.all(seg.labels[obs.point_seg == 1] == TABLE)
        # No instance mixes objects; on the image each object is exactly one instance (the sparse cloud
        # alone may cut a steep side face off a tall box).
        owners = [set(obs.point_seg[inst.points].tolist()) for inst in seg.instances]
        assert all(len(o) == 1 for o in owners) and set().union(*owners) == {2, 3, 4}
        if image:
            assert len(seg.instances) == 3
        # Ids by decreasing size.
        sizes = [len(i.points) for i in seg.instances]
        assert sizes == sorted(sizes, reverse=True) and [i.id for i in seg.instances] == [0, 1, 2]
        for inst in seg.instances:
            assert np.allclose(inst.centroid, obs.points[inst.points].mean(axis=0))
    assert abs(seg.table_offset) < 1e-3 and seg.table_normal[2] > 0.999


def test_objects_closer_than_the_tolerance_merge_and_farther_ones_do_not(cfg):
    s = cfg.proposals.segmentation
    a = np.array([[x, y, 0.02] for x in np.arange(0.0, 0.03, 0.002) for y in np.arange(0.0, 0.03, 0.002)])
    table = np.array([[x, y, 0.0] for x in np.arange(-0.05, 0.12, 0.004) for y in np.arange(-0.05, 0.08, 0.004)])
    for gap, expected in ((s.cluster_tolerance * 0.8, 1), (s.cluster_tolerance * 1.5, 2)):
        b = a + [0.028 + gap, 0.0, 0.0]
        pts = np.vstack([a, b, table])
        seg = euclidean_segmentation(pts, s.table_distance, s.table_fit_window, s.cluster_tolerance, s.min_cluster_points)
        assert len(seg.instances) == expected


def test_small_clusters_are_noise(cfg):
    s = cfg.proposals.segmentation
    blob = np.array([[0.0, 0.0, 0.05], [0.001, 0.0, 0.05]])  # 2 points < min_cluster_points
    table = np.array([[x, y, 0.0] for x in np.arange(-0.05, 0.05, 0.004) for y in np.arange(-0.05, 0.05, 0.004)])
    seg = euclidean_segmentation(np.vstack([blob, table]), s.table_distance, s.table_fit_window, s.cluster_tolerance,
                                 s.min_cluster_points)
    assert len(seg.instances) == 0 and np.all(seg.labels[:2] == NOISE)


def test_image_clustering_keeps_a_thin_pen_whole(cfg):
    obs = overhead([pen(radius=0.004, length=0.15, xy=(0.35, 0.1), yaw=0.3)])
    seg = seg_of(cfg, obs, image=True)
    assert len(seg.instances) == 1
    above = obs.points[:, 2] > cfg.proposals.segmentation.table_distance
    assert np.all(seg.labels[(obs.point_seg == 2) & above] == 0)
    assert seg.dense_points is not None and np.all(seg.dense_labels >= 0)


def test_oracle_uses_the_simulator_ids(cfg):
    obs = overhead([box((0.05, 0.04, 0.03), xy=(0.30, 0.2)), box((0.05, 0.04, 0.03), xy=(0.30, 0.25))])  # touching
    s = cfg.proposals.segmentation
    seg = oracle_segmentation(obs.points, obs.point_seg, s.table_distance, s.table_fit_window)
    assert [i.id for i in seg.instances] == [0, 1]
    assert np.all(seg.labels == np.where(obs.point_seg >= 2, obs.point_seg - 2, TABLE))


def test_normals_point_out_of_the_surface_toward_the_camera(cfg):
    obs = overhead([box((0.10, 0.08, 0.03), xy=(0.30, 0.2))])
    seg = seg_of(cfg, obs)
    n = estimate_normals(obs.points, 16, 0.015, obs.viewpoint, seg.labels).normals
    inner = (np.abs(obs.points[:, 0] - 0.30) < 0.035) & (np.abs(obs.points[:, 1] - 0.2) < 0.025)  # 15 mm inside the edges
    top = (seg.labels == 0) & (obs.points[:, 2] > 0.029) & inner
    assert top.sum() > 20
    assert np.all(n[top] @ [0.0, 0.0, 1.0] > 0.999)
    assert np.all(np.sum(n * (obs.viewpoint - obs.points), axis=1) > 0)
