"""What changed since a capture (perception/scene_change.py): removals of whole instances against
everything else, on hand-made depth images of boxes on a table, and the capture less removed instances."""

import numpy as np
import pytest

from perception.capture import Capture
from perception.grasp_proposals import GraspProposals
from perception.scene_change import changed_pixels, scene_change, without_instances
from perception.scorer import Proposals
from perception.segmentation import TABLE, Instance, Segmentation
from perception.suction_proposals import SuctionProposals

PX = 0.002  # [m] per pixel (a camera looking straight down from CAM_Z)
CAM_Z = 1.0
H, W = 60, 80
N_UP = np.array([0.0, 0.0, 1.0])
ARGS = dict(depth_change=0.003, table_distance=0.004, removed_fraction=0.9, radius=0.01)


def frame(boxes):
    """Depth (H, W) [m] and world XYZ (H, W, 3) of boxes ``(row0, row1, col0, col1, height [m])`` on
    the table z = 0."""
    height = np.zeros((H, W))
    for r0, r1, c0, c1, h in boxes:
        height[r0:r1, c0:c1] = np.maximum(height[r0:r1, c0:c1], h)
    rows, cols = np.mgrid[0:H, 0:W]
    xyz = np.stack([cols * PX, rows * PX, height], axis=-1)
    return CAM_Z - height, xyz


def cloud_of(boxes, step=3):
    """A sparse cloud (every ``step``-th pixel) of the boxes' tops and the table: pixels, labels."""
    rows, cols = np.mgrid[0:H:step, 0:W:step]
    rows, cols = rows.ravel(), cols.ravel()
    labels = np.full(len(rows), TABLE)
    for i, (r0, r1, c0, c1, _) in enumerate(boxes):
        labels[(rows >= r0) & (rows < r1) & (cols >= c0) & (cols < c1)] = i
    return np.stack([rows, cols], axis=1), labels


BOXES = [(10, 20, 10, 40, 0.03), (35, 50, 50, 70, 0.05)]  # a pen-like box and a block


def change(before, after, region=None, **kw):
    d0, x0 = frame(before)
    d1, x1 = frame(after)
    pix, lab = cloud_of(BOXES)
    return scene_change(d0, d1, x0, x1, pix, lab, N_UP, 0.0, region=region, **ARGS, **kw)


def test_an_unchanged_scene_removes_nothing():
    c = change(BOXES, BOXES)
    assert c.removed == () and c.moved == () and c.changed == 0
    assert not c.only_removals(30)


def test_a_picked_box_is_the_only_change():
    c = change(BOXES, BOXES[1:])
    assert c.removed == (0,) and c.moved == () and c.unexplained == 0
    assert c.only_removals(30)


def test_a_box_knocked_aside_is_moved_not_removed():
    pushed = [BOXES[0], (35, 50, 56, 76, 0.05)]  # 6 px = 12 mm along the table
    c = change(BOXES, pushed)
    assert c.moved == (1,) and not c.only_removals(30)


def test_a_box_moved_when_the_other_was_picked_needs_a_new_capture():
    c = change(BOXES, [(35, 50, 54, 74, 0.05)])
    assert c.removed == (0,) and c.moved == (1,)
    assert not c.only_removals(30)


def test_an_edge_shifted_by_a_pixel_is_no_change():
    nudged = [(10, 20, 11, 41, 0.03), BOXES[1]]  # 2 mm: within one pixel
    assert changed_pixels(*[frame(b)[0] for b in (BOXES, nudged)], 0.003).sum() == 0
    c = change(BOXES, nudged)
    assert c.moved == () and c.changed == 0


def test_a_removed_box_that_uncovers_another_is_not_only_a_removal():
    stacked = [(10, 20, 10, 40, 0.01), (12, 18, 15, 35, 0.04)]  # a box on a lower one
    d0, x0 = frame(stacked)
    d1, x1 = frame(stacked[:1])
    pix, lab = cloud_of([stacked[1], stacked[0]])  # instance 0: the top box (its pixels win)
    c = scene_change(d0, d1, x0, x1, pix, lab, N_UP, 0.0, **ARGS)
    # the top box's pixels now show the lower box, not the table: not a removal
    assert c.removed == () and not c.only_removals(30)


def test_something_new_on_the_table_is_unexplained():
    c = change(BOXES, BOXES[1:] + [(40, 48, 5, 13, 0.02)])  # 16 x 16 mm
    assert c.removed == (0,) and c.unexplained == 64 and not c.only_removals(30)


def test_changes_outside_the_region_are_ignored():
    arm = (0, 8, 60, 80, 0.2)  # an arm at the image's edge, beside the table volume
    region = np.ones((H, W), bool)
    region[0:8, 60:80] = False
    assert not change(BOXES, BOXES[1:] + [arm]).only_removals(30)
    assert change(BOXES, BOXES[1:] + [arm], region).only_removals(30)


def test_without_instances_drops_points_and_proposals_and_renumbers():
    pts = np.array([[0.0, 0, 0], [1, 0, 0.02], [2, 0, 0.02], [3, 0, 0], [4, 0, 0.03], [5, 0, 0.03]])
    labels = np.array([TABLE, 0, 0, TABLE, 1, 1])
    seg = Segmentation((Instance(0, pts[1:3].mean(0), np.array([1, 2])), Instance(1, pts[4:].mean(0), np.array([4, 5]))),
                       labels, N_UP, 0.0, "test", dense_points=pts[[1, 2, 4]], dense_labels=np.array([0, 0, 1]),
                       pixel_labels=np.array([[0, 1, TABLE]]))
    T = np.tile(np.eye(4), (3, 1, 1))
    grasps = GraspProposals(T, np.full(3, 0.02), np.full(3, 0.01), np.array([0.9, 0.8, 0.7]), np.array([0, 1, 1]), np.zeros((3, 2, 3)))
    suctions = SuctionProposals(T[:2], np.array([0.9, 0.5]), np.array([0, 1]), np.array([2, 5]))
    props = Proposals(grasps, suctions, seg, (), np.arange(6.0), pts.copy())

    img = np.zeros((1, 3))
    capture = Capture(img, np.zeros((1, 3, 3)), img > 0, img.astype(np.int32), np.eye(3), np.eye(4), pts, np.arange(12).reshape(6, 2), 3, 1)
    cap, obs, seg2, props2 = without_instances(capture, None, seg, props, [0])
    assert obs is None and cap.depth is capture.depth
    np.testing.assert_array_equal(cap.cloud, pts[[0, 3, 4, 5]])
    np.testing.assert_array_equal(seg2.labels, [TABLE, TABLE, 1, 1])
    assert [i.id for i in seg2.instances] == [1]
    np.testing.assert_array_equal(cap.cloud[seg2.instances[0].points], pts[4:])
    np.testing.assert_array_equal(seg2.dense_labels, [1])
    np.testing.assert_array_equal(seg2.pixel_labels, [[TABLE, 1, TABLE]])
    assert list(props2.grasps.instance) == [1, 1] and list(props2.suctions.instance) == [1]
    np.testing.assert_array_equal(cap.cloud[props2.suctions.point_index], pts[[5]])  # still on its point
    np.testing.assert_array_equal(props2.point_suction_score, [0, 3, 4, 5])
    assert props2.segmentation is seg2


@pytest.mark.parametrize("fraction", [0.4, 1.5])
def test_carry_over_settings_are_validated(fraction):
    from executive.config import ConfigError, load_config

    with pytest.raises(ConfigError, match="carry_over_fraction"):
        load_config(overrides={"mission": {"carry_over_fraction": fraction}})


def _hidden(r0, r1, c0, c1):
    mask = np.zeros((H, W), bool)
    mask[r0:r1, c0:c1] = True
    return mask


def test_an_arm_over_a_picked_box_hides_it_the_rest_is_seen():
    """An arm carrying box 0 away is still over where it lay (its pixels ``hidden``): the box is
    ``taken`` (held), the block seen unchanged: only removals."""
    arm = (5, 25, 5, 45, 0.25)
    hidden = _hidden(3, 27, 3, 47)
    plain = change(BOXES, BOXES[1:] + [arm])
    assert not plain.only_removals(30)  # the arm itself is a change
    c = change(BOXES, BOXES[1:] + [arm], hidden=hidden, taken=(0,))
    assert c.removed == (0,) and c.moved == () and c.hidden == () and c.only_removals(30)


def test_an_instance_under_the_arm_is_hidden_and_a_move_beside_it_still_counts():
    arm = (30, 55, 45, 60, 0.25)  # over the block's left part
    hidden = _hidden(28, 57, 43, 62)
    c = change(BOXES, BOXES[:1] + [BOXES[1], arm], hidden=hidden, taken=(0,))
    assert c.removed == (0,) and c.hidden == (1,) and c.only_removals(30)
    # The block pushed out from under the arm: what shows of it where the table was is a change.
    pushed = [(35, 50, 56, 76, 0.05), arm]
    c = change(BOXES, pushed, hidden=hidden, taken=(0,))
    assert c.unexplained > 0 and not c.only_removals(30)


def test_a_box_mostly_hidden_is_not_taken_for_removed():
    """Removal is read from at least half an instance's points: a box the arm covers but for a strip
    that shows the table now is not taken for removed (it may have been pushed from under the arm);
    what is seen of it changed: not only removals."""
    hidden = _hidden(0, H, 0, 36)  # box 0 spans columns 10-39: only its last columns are seen
    c = change(BOXES, BOXES[1:], hidden=hidden)
    assert c.removed == () and not c.only_removals(30)
