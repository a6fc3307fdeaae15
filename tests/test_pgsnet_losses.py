"""Loss functions of the PGS network on hand-made cases."""

import math

import pytest
import torch
import torch.nn.functional as F

from perception.pgsnet.losses import (
    bin_residual_loss, center_offset_loss, foreground_loss, inverse_count_weights, score_loss, sigmoid_focal_loss)


def test_focal_loss_by_hand():
    # one positive at p = 0.5 and one negative at p = sigmoid(-2): alpha_t (1 - p_t)^gamma (-log p_t), / 1 positive
    logits = torch.tensor([0.0, -2.0])
    t = torch.tensor([1.0, 0.0])
    p_neg = 1 / (1 + math.exp(2.0))
    expect = 0.25 * 0.5 ** 2 * math.log(2) + 0.75 * p_neg ** 2 * -math.log(1 - p_neg)
    assert float(sigmoid_focal_loss(logits, t, alpha=0.25, gamma=2.0)) == pytest.approx(expect, rel=1e-6)


def test_focal_loss_reduces_to_cross_entropy_and_downweights_easy_points():
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(100, generator=g) * 3
    t = (torch.rand(100, generator=g) < 0.3).float()
    bce = F.binary_cross_entropy_with_logits(logits, t, reduction="sum")
    assert float(sigmoid_focal_loss(logits, t, alpha=0.5, gamma=0.0)) == pytest.approx(0.5 * float(bce) / float(t.sum()), rel=1e-5)
    easy = sigmoid_focal_loss(torch.tensor([6.0]), torch.tensor([1.0]), 0.25, 2.0)
    hard = sigmoid_focal_loss(torch.tensor([-6.0]), torch.tensor([1.0]), 0.25, 2.0)
    bce_easy = F.binary_cross_entropy_with_logits(torch.tensor([6.0]), torch.tensor([1.0]))
    assert float(easy) < 1e-4 * float(bce_easy) and float(hard) > 0.2 * 6.0
    # no positives: normalized by 1, still finite
    assert torch.isfinite(sigmoid_focal_loss(torch.zeros(5), torch.zeros(5)))


def test_bin_residual_loss_by_hand():
    # two rows, one parameter with 3 bins; only row 0 is positive (true bin 2, residual 0.25)
    logits = [torch.tensor([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]])]
    res = [torch.tensor([[0.9, 0.9, 0.75], [0.0, 0.0, 0.0]])]
    bins = torch.tensor([[2], [0]])
    target_res = torch.tensor([[0.25], [0.5]])
    pos = torch.tensor([True, False])
    expect = math.log(3) + (0.75 - 0.25) ** 2
    assert float(bin_residual_loss(logits, res, bins, target_res, pos)) == pytest.approx(expect, rel=1e-6)
    zero = bin_residual_loss(logits, res, bins, target_res, torch.tensor([False, False]))
    assert float(zero) == 0.0


def test_score_loss_is_mse_over_positives():
    s = score_loss(torch.tensor([0.0, 10.0]), torch.tensor([1.0, 0.0]), torch.tensor([True, False]))
    assert float(s) == pytest.approx(0.25)


def test_inverse_count_weights_balance_labels_and_sum_to_one():
    labels = torch.tensor([[[0, 0, 0, 1], [0, 0, 0, 2]]])  # 6 x label 0, 1 x label 1, 1 x label 2
    w = inverse_count_weights(labels)
    assert float(w.sum()) == pytest.approx(1.0)
    for v in (0, 1, 2):
        assert float(w[labels == v].sum()) == pytest.approx(1 / 3)


def test_foreground_loss_zero_when_right_and_balanced_when_wrong():
    labels = torch.tensor([[[0, 0, 0, 1], [0, 0, 0, 2]]])
    right = F.one_hot(labels, 3).permute(0, 3, 1, 2).float() * 50
    assert float(foreground_loss(right, labels)) < 1e-6
    # uniform logits: CE = log 3 everywhere, weights sum to 1
    assert float(foreground_loss(torch.zeros(1, 3, 2, 4), labels)) == pytest.approx(math.log(3), rel=1e-6)


def test_center_offset_loss_weighs_each_instance_equally():
    inst = torch.tensor([[[1, 1, 1, 2]]])  # a 3-pixel and a 1-pixel object, plus nothing else
    target = torch.zeros(1, 3, 1, 4)
    pred = torch.zeros(1, 3, 1, 4)
    pred[0, 0, 0, 3] = 1.0  # 1 m error on the small object's only pixel: Huber(1, delta) = 1 - delta/2
    delta = 0.01
    assert float(center_offset_loss(pred, target, inst, delta)) == pytest.approx(0.5 * (1 - delta / 2), rel=1e-6)
    pred2 = torch.zeros(1, 3, 1, 4)
    pred2[0, 0, 0, :3] = 1.0  # the same error on all three pixels of the big object weighs the same
    assert float(center_offset_loss(pred2, target, inst, delta)) == pytest.approx(0.5 * (1 - delta / 2), rel=1e-6)
    # small errors are quadratic: 0.5 e^2 / delta
    pred3 = torch.zeros(1, 3, 1, 4)
    pred3[0, 1] = 0.004
    assert float(center_offset_loss(pred3, target, inst, delta)) == pytest.approx(0.5 * 0.004 ** 2 / delta, rel=1e-5)
