"""The ``network`` config section: shipped defaults load, bad values give one line naming the key."""

import pytest

from executive.config import ConfigError, load_config


def test_defaults_are_the_papers_where_it_gives_them(cfg):
    n = cfg.network
    assert n.prehensile.num_points == 16384
    assert n.train_prehensile.batch_size == 8 and n.train_segmentation.batch_size == 8
    assert n.train_segmentation.lr == 1e-4 and n.train_segmentation.iterations == 30000
    assert n.train_prehensile.lr_decay == pytest.approx(0.1)
    assert n.bins.width_range_m[1] == pytest.approx(0.05)  # the 50 mm gripper


BAD = [
    ({"bins": {"theta1_bins": 0}}, "network.bins.theta1_bins: must be in [1, 72]"),
    ({"bins": {"width_range_m": [0.05, 0.01]}}, "network.bins.width_range_m: needs [min, max]"),
    ({"prehensile": {"sa_npoints": [4096, 8192, 256, 64]}}, "network.prehensile.sa_npoints: level 1 samples 8192 of 4096"),
    ({"prehensile": {"sa_radii_m": [[0.01], [0.02], [0.04], [0.08]]}}, "network.prehensile.sa_radii_m: level 0: radii, nsamples and mlps"),
    ({"prehensile": {"fps": "random"}}, "network.prehensile.fps: 'random' is not valid (valid: bucket_kdline"),
    ({"segmentation": {"groups": 5}}, "network.segmentation.groups: must divide every channel count"),
    ({"segmentation": {"num_classes": 4}}, "network.segmentation.num_classes: must be 2"),
    ({"meanshift": {"kernel": "epanechnikov"}}, "network.meanshift.kernel: 'epanechnikov' is not valid (valid: gaussian, flat)"),
    ({"train_prehensile": {"lr": 0.0}}, "network.train_prehensile.lr: must be in [1e-7, 1]"),
    ({"device": "tpu"}, "network.device: 'tpu' is not valid (valid: cpu, cuda)"),
    ({"inference": {"grasp_threshold": 1.5}}, "network.inference.grasp_threshold: must be in [0, 1]"),
]


@pytest.mark.parametrize("override,message", BAD)
def test_bad_network_values_name_the_key(override, message):
    with pytest.raises(ConfigError) as e:
        load_config(overrides={"network": override})
    assert message in str(e.value) and "\n" not in str(e.value)


def test_network_config_is_frozen(cfg):
    with pytest.raises(AttributeError):
        cfg.network.device = "cuda"  # type: ignore[misc]
