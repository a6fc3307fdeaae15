import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import yaml  # noqa: E402

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def published():
    return yaml.safe_load((DATA / "yumi_published.yaml").read_text())


@pytest.fixture(scope="session")
def cfg():
    from executive.config import load_config

    return load_config()


@pytest.fixture(scope="session")
def desc(cfg):
    from robot.world import description_from_config

    return description_from_config(cfg)


@pytest.fixture(scope="session")
def robot_model(desc):
    from robot.model import RobotModel

    return RobotModel(desc)


@pytest.fixture(scope="session")
def home_q(cfg, robot_model):
    return robot_model.compose({"left": cfg.robot.home.left, "right": cfg.robot.home.right})


@pytest.fixture()
def rng():
    return np.random.default_rng(12345)


@pytest.fixture()
def one_torch_thread():
    """Tiny models: one torch thread is as fast and does not spin against other jobs on the 2 cores."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
