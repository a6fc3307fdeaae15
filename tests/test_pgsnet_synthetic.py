"""The synthetic scenes' analytic grasp / suction checks (inputs of the AP metrics) on known cases."""

import math

import numpy as np
import pytest

from perception.pgsnet.metrics import grasp_ap, suction_ap
from perception.pgsnet.synthetic import (
    SynthCamera, SynthObject, analytic_labels, grasp_min_friction, render, suction_quality)


@pytest.fixture(scope="module")
def box_scene():
    """One 10 x 3 x 4 cm box yawed by 0.4 rad, and a 1.5 cm radius cylinder."""
    objs = (SynthObject("box", (0.35, 0.0), (0.10, 0.03, 0.04), 0.4, 0.0),
            SynthObject("cylinder", (0.40, 0.10), (0.015, 0.015, 0.06), 0.0, 0.0))
    cam = SynthCamera((0.375, 0.05, 0.6), width=258, height=193)
    return render(objs, np.random.default_rng(0), num_points=3000, camera=cam, x_range=(0.25, 0.5), y_range=(-0.1, 0.2))


def _rot_z(T, a):
    c, s = math.cos(a), math.sin(a)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    out = T.copy()
    out[..., :3, :3] = T[..., :3, :3] @ R  # about the tool's own approach axis
    return out


def test_the_analytic_labels_are_antipodal_grasps(box_scene):
    lab = analytic_labels(box_scene)
    pos = np.flatnonzero(lab.grasp_positive)
    assert len(pos) > 50
    mf = grasp_min_friction(box_scene, lab.grasp_pose[pos], lab.grasp_width[pos])
    assert np.all(mf < 1e-6)  # closing exactly along the face normals
    assert grasp_ap(lab.grasp_score[pos], mf)["AP"] == 1.0  # 0 friction needed: success at every mu
    # turned by 90 deg about the approach: the jaws would close along the 10 cm side -> collision
    box = box_scene.cloud_object[pos] == 0
    turned = grasp_min_friction(box_scene, _rot_z(lab.grasp_pose[pos][box], math.pi / 2), lab.grasp_width[pos][box])
    assert np.all(np.isinf(turned))
    assert grasp_ap(lab.grasp_score[pos][box], turned)["AP"] == 0.0


def test_a_skewed_closing_line_needs_tan_of_its_angle(box_scene):
    lab = analytic_labels(box_scene)
    pos = np.flatnonzero(lab.grasp_positive & (box_scene.cloud_object == 0))
    T = _rot_z(lab.grasp_pose[pos[:20]], 0.3)
    mf = grasp_min_friction(box_scene, T, np.full(20, 0.05))
    np.testing.assert_allclose(mf, math.tan(0.3), rtol=1e-6)
    # the same grasps fail when their width cannot take the longer chord 3 cm / cos 0.3
    assert np.all(np.isinf(grasp_min_friction(box_scene, T, np.full(20, 0.031))))
    # a grasp in the air holds nothing
    air = lab.grasp_pose[pos[:1]].copy()
    air[0, :3, 3] = [0.3, -0.2, 0.05]
    assert np.isinf(grasp_min_friction(box_scene, air, [0.05])[0])


def test_suction_quality_on_top_faces(box_scene):
    lab = analytic_labels(box_scene)
    pos = np.flatnonzero(lab.suction_positive)
    q = suction_quality(box_scene, lab.suction_pose[pos])
    np.testing.assert_allclose(q, 1.0)
    k = np.arange(1, 51)
    assert suction_ap(lab.suction_score[pos], q)["AP"] == pytest.approx(np.mean(np.minimum(k, len(pos)) / k))
    # tilted by 0.5 rad: cos 0.5; on the table: 0
    T = lab.suction_pose[pos[:5]].copy()
    c, s = math.cos(0.5), math.sin(0.5)
    T[:, :3, :3] = T[:, :3, :3] @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    np.testing.assert_allclose(suction_quality(box_scene, T), math.cos(0.5), rtol=1e-6)
    table = np.flatnonzero(box_scene.cloud_object < 0)[:5]
    assert np.all(suction_quality(box_scene, lab.suction_pose[table]) == 0)
