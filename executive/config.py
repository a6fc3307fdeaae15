"""Typed, validated, immutable settings of a PGS run, loaded from YAML.

The shipped defaults are ``executive/defaults.yaml`` (see :data:`DEFAULT_CONFIG_PATH`); a user file
given with ``--config FILE`` overrides any subset of them. Every section is a frozen dataclass whose
fields carry their units; values are checked when the config is built, and a bad key or value raises
:class:`ConfigError` with one line naming the key and the valid choices.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args, get_origin, get_type_hints

import yaml

DEFAULT_CONFIG_PATH = Path(__file__).with_name("defaults.yaml")


class ConfigError(ValueError):
    """A configuration file or value is malformed; the message is one line naming the key."""


def _check(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"{key}: {message}")


# ------------------------------------------------------------------------------------------------
# Sections
# ------------------------------------------------------------------------------------------------
ToolKind = Literal["gripper", "suction"]
BackendName = Literal["mujoco", "kinematic"]
IKSolverName = Literal["placo", "pinocchio"]
PlannerName = Literal["RRTConnect", "RRT", "RRTstar", "PRM", "KPIECE1", "BKPIECE1", "LBKPIECE1", "EST", "BITstar"]


@dataclass(frozen=True)
class ToolsConfig:
    """Which tool each arm carries."""

    left: ToolKind
    right: ToolKind


@dataclass(frozen=True)
class HomeConfig:
    """Home joint positions [rad] per arm, kinematic order 1, 2, 7, 3, 4, 5, 6."""

    left: tuple[float, ...]
    right: tuple[float, ...]

    def __post_init__(self):
        for arm in ("left", "right"):
            _check(len(getattr(self, arm)) == 7, arm, f"needs 7 joint values, got {len(getattr(self, arm))}")


@dataclass(frozen=True)
class RobotConfig:
    backend: BackendName
    tools: ToolsConfig
    suction_cup_radius: float  # [m]
    suction_hold_force: float  # [N] at a perfect seal
    gripper_force: float  # [N], at most ABB's 20 N
    home: HomeConfig

    def __post_init__(self):
        _check(0.003 <= self.suction_cup_radius <= 0.03, "suction_cup_radius", f"must be in [0.003, 0.03] m, got {self.suction_cup_radius}")
        _check(0.0 < self.suction_hold_force <= 100.0, "suction_hold_force", f"must be in (0, 100] N, got {self.suction_hold_force}")
        _check(0.0 < self.gripper_force <= 20.0, "gripper_force", f"must be in (0, 20] N (ABB's maximum), got {self.gripper_force}")


@dataclass(frozen=True)
class TableConfig:
    """The clearing table: its top is z = 0 of the world."""

    size: tuple[float, float]  # [m] extents along world x, y
    center: tuple[float, float]  # [m] centre in world x, y
    thickness: float  # [m]
    friction: float  # [-]

    def __post_init__(self):
        _check(len(self.size) == 2 and all(0.1 <= s <= 3.0 for s in self.size), "size", f"needs 2 extents in [0.1, 3.0] m, got {list(self.size)}")
        _check(len(self.center) == 2, "center", f"needs 2 values [x, y], got {list(self.center)}")
        _check(self.center[0] - self.size[0] / 2 >= 0.14, "center", "the table's near edge must clear the robot's toe plate (x >= 0.14 m)")
        _check(0.005 <= self.thickness <= 0.2, "thickness", f"must be in [0.005, 0.2] m, got {self.thickness}")
        _check(0.05 <= self.friction <= 2.0, "friction", f"must be in [0.05, 2.0], got {self.friction}")

    @property
    def x_range(self) -> tuple[float, float]:
        return (self.center[0] - self.size[0] / 2, self.center[0] + self.size[0] / 2)

    @property
    def y_range(self) -> tuple[float, float]:
        return (self.center[1] - self.size[1] / 2, self.center[1] + self.size[1] / 2)


@dataclass(frozen=True)
class NoiseConfig:
    """PhoXi-like depth noise model (set ``enabled: false`` for ideal depth)."""

    enabled: bool
    depth_std: float  # [m] Gaussian depth noise
    edge_dropout: float  # [-] probability that a pixel on a depth edge is invalid
    edge_threshold: float  # [m] depth step that counts as an edge
    quantization: float  # [m] depth quantization step (0 = off)

    def __post_init__(self):
        _check(0.0 <= self.depth_std <= 0.01, "depth_std", f"must be in [0, 0.01] m, got {self.depth_std}")
        _check(0.0 <= self.edge_dropout <= 1.0, "edge_dropout", f"must be in [0, 1], got {self.edge_dropout}")
        _check(0.0 < self.edge_threshold <= 0.5, "edge_threshold", f"must be in (0, 0.5] m, got {self.edge_threshold}")
        _check(0.0 <= self.quantization <= 0.01, "quantization", f"must be in [0, 0.01] m, got {self.quantization}")


@dataclass(frozen=True)
class CameraConfig:
    """The overhead depth sensor, looking straight down; image x runs along world -y.

    ``position`` is the optical centre in world [m] (z = height above the table top);
    ``fovy_deg`` the vertical field of view [deg] (across the image's 772 rows natively).
    """

    position: tuple[float, float, float]
    resolution: tuple[int, int]  # [px] width, height
    fovy_deg: float
    near: float  # [m] nearest valid depth
    far: float  # [m] farthest valid depth
    noise: NoiseConfig

    def __post_init__(self):
        _check(len(self.position) == 3 and 0.5 <= self.position[2] <= 3.0, "position", f"needs [x, y, z] with z in [0.5, 3.0] m, got {list(self.position)}")
        _check(len(self.resolution) == 2 and all(32 <= r <= 4096 for r in self.resolution), "resolution", f"needs [width, height] in [32, 4096] px, got {list(self.resolution)}")
        _check(10.0 <= self.fovy_deg <= 120.0, "fovy_deg", f"must be in [10, 120] deg, got {self.fovy_deg}")
        _check(0.0 < self.near < self.far, "near", "must be positive and below far")


@dataclass(frozen=True)
class DropoffConfig:
    """Where each arm releases what it picked: a bin beside the table [m], outside the table area."""

    left: tuple[float, float]
    right: tuple[float, float]
    release_height: float  # [m] TCP height above the table top when releasing
    bin_size: tuple[float, float, float]  # [m] inner extents x, y and wall height

    def __post_init__(self):
        _check(0.05 <= self.release_height <= 0.6, "release_height", f"must be in [0.05, 0.6] m, got {self.release_height}")


@dataclass(frozen=True)
class WorldConfig:
    table: TableConfig
    camera: CameraConfig
    dropoff: DropoffConfig


@dataclass(frozen=True)
class SimConfig:
    """MuJoCo settings."""

    timestep: float  # [s]
    control_rate_hz: float  # [Hz] rate of trajectory samples sent to the servos

    def __post_init__(self):
        _check(1e-4 <= self.timestep <= 0.01, "timestep", f"must be in [1e-4, 0.01] s, got {self.timestep}")
        _check(10.0 <= self.control_rate_hz <= 2000.0, "control_rate_hz", f"must be in [10, 2000] Hz, got {self.control_rate_hz}")


@dataclass(frozen=True)
class IKConfig:
    solver: IKSolverName
    time_budget_ms: float  # [ms] per pose, all restarts together
    tol_position: float  # [m]
    tol_rotation: float  # [rad]

    def __post_init__(self):
        _check(0.1 <= self.time_budget_ms <= 10000.0, "time_budget_ms", f"must be in [0.1, 10000] ms, got {self.time_budget_ms}")
        _check(0.0 < self.tol_position <= 0.01, "tol_position", f"must be in (0, 0.01] m, got {self.tol_position}")
        _check(0.0 < self.tol_rotation <= 0.1, "tol_rotation", f"must be in (0, 0.1] rad, got {self.tol_rotation}")


@dataclass(frozen=True)
class PlannerConfig:
    name: PlannerName
    time_budget_s: float  # [s] for finding a path
    simplify_time_s: float  # [s] for shortening it
    resolution: float  # [rad] motion-validation step in joint space

    def __post_init__(self):
        _check(0.001 <= self.time_budget_s <= 60.0, "time_budget_s", f"must be in [0.001, 60] s, got {self.time_budget_s}")
        _check(0.0 <= self.simplify_time_s <= 10.0, "simplify_time_s", f"must be in [0, 10] s, got {self.simplify_time_s}")
        _check(0.001 <= self.resolution <= 0.2, "resolution", f"must be in [0.001, 0.2] rad, got {self.resolution}")


@dataclass(frozen=True)
class LimitsConfig:
    """Fractions of the YuMi's joint limits that trajectories may use."""

    velocity_scale: float
    acceleration_scale: float
    jerk_scale: float

    def __post_init__(self):
        for name in ("velocity_scale", "acceleration_scale", "jerk_scale"):
            v = getattr(self, name)
            _check(0.01 <= v <= 1.0, name, f"must be in [0.01, 1.0], got {v}")


@dataclass(frozen=True)
class PlanningConfig:
    ik: IKConfig
    planner: PlannerConfig


# --- network ---
FpsMethod = Literal["bucket_kdline", "bucket_kdtree", "npdu_kdtree", "vanilla"]
KernelName = Literal["gaussian", "flat"]
DeviceName = Literal["cpu", "cuda"]


@dataclass(frozen=True)
class BinsConfig:
    """Bin classification + residual regression of the PGS prehensile parameters (the paper, Sec. III-A).

    Grasp centre offsets x, y, z [m] from the interest point are binned over [-center_range_m,
    center_range_m]; the width [m] over ``width_range_m``; azimuth theta1 over [0, 2 pi), elevation
    theta2 over [0, pi/2], in-plane rotation theta3 over [-pi, pi) [rad]. ``grasp_symmetric``: a
    parallel-jaw grasp equals itself turned by pi about its approach axis, so grasp targets are folded
    to theta3 in [-pi/2, pi/2) (bins still span the paper's [-pi, pi)).
    """

    center_range_m: float  # [m] half range of the grasp-centre offset bins, per axis
    center_bins: int
    width_range_m: tuple[float, float]  # [m] grasp opening width range
    width_bins: int
    theta1_bins: int  # azimuth, over [0, 2 pi)
    theta2_bins: int  # elevation, over [0, pi/2]
    theta3_bins: int  # in-plane rotation, over [-pi, pi)
    grasp_symmetric: bool

    def __post_init__(self):
        _check(0.005 <= self.center_range_m <= 0.2, "center_range_m", f"must be in [0.005, 0.2] m, got {self.center_range_m}")
        _check(len(self.width_range_m) == 2 and 0.0 <= self.width_range_m[0] < self.width_range_m[1] <= 0.3,
               "width_range_m", f"needs [min, max] with 0 <= min < max <= 0.3 m, got {list(self.width_range_m)}")
        for name in ("center_bins", "width_bins", "theta1_bins", "theta2_bins", "theta3_bins"):
            v = getattr(self, name)
            _check(1 <= v <= 72, name, f"must be in [1, 72], got {v}")


@dataclass(frozen=True)
class PrehensileNetConfig:
    """PointNet++ (multi-scale grouping) backbone with a grasp head and a suction head.

    Level l of ``sa_*`` samples ``sa_npoints[l]`` centroids by farthest point sampling and groups, per
    scale s, at most ``sa_nsamples[l][s]`` neighbours within ``sa_radii_m[l][s]`` [m] through the
    shared MLP ``sa_mlps[l][s]``; ``fp_mlps[l]`` is the feature-propagation MLP back to level l.
    """

    num_points: int  # input cloud size
    sa_npoints: tuple[int, ...]
    sa_radii_m: tuple[tuple[float, ...], ...]  # [m]
    sa_nsamples: tuple[tuple[int, ...], ...]
    sa_mlps: tuple[tuple[tuple[int, ...], ...], ...]
    fp_mlps: tuple[tuple[int, ...], ...]
    head_channels: int  # hidden width of each head
    height_scale_m: float  # [m] the input feature is the point height z / height_scale_m
    fps: FpsMethod
    fps_kdline_height: int  # tree height of fpsample's bucket_kdline variant

    def __post_init__(self):
        n = len(self.sa_npoints)
        _check(n >= 1, "sa_npoints", "needs at least one set-abstraction level")
        _check(64 <= self.num_points <= 200000, "num_points", f"must be in [64, 200000], got {self.num_points}")
        prev = self.num_points
        for i, m in enumerate(self.sa_npoints):
            _check(1 <= m <= prev, "sa_npoints", f"level {i} samples {m} of {prev} points; each level needs 1..previous level's count")
            prev = m
        for name in ("sa_radii_m", "sa_nsamples", "sa_mlps"):
            _check(len(getattr(self, name)) == n, name, f"needs one entry per level ({n}), got {len(getattr(self, name))}")
        for i in range(n):
            k = len(self.sa_radii_m[i])
            _check(k >= 1 and len(self.sa_nsamples[i]) == k and len(self.sa_mlps[i]) == k, "sa_radii_m",
                   f"level {i}: radii, nsamples and mlps need the same number of scales (>= 1)")
            _check(all(0.0 < r <= 2.0 for r in self.sa_radii_m[i]), "sa_radii_m", f"level {i}: radii must be in (0, 2] m")
            _check(all(1 <= s <= 256 for s in self.sa_nsamples[i]), "sa_nsamples", f"level {i}: nsamples must be in [1, 256]")
            _check(all(len(m) >= 1 and all(c >= 1 for c in m) for m in self.sa_mlps[i]), "sa_mlps", f"level {i}: each MLP needs >= 1 positive width")
        _check(len(self.fp_mlps) == n and all(len(m) >= 1 and all(c >= 1 for c in m) for m in self.fp_mlps), "fp_mlps",
               f"needs {n} MLPs (one per level) of positive widths")
        _check(1 <= self.head_channels <= 1024, "head_channels", f"must be in [1, 1024], got {self.head_channels}")
        _check(0.001 <= self.height_scale_m <= 10.0, "height_scale_m", f"must be in [0.001, 10] m, got {self.height_scale_m}")
        _check(1 <= self.fps_kdline_height <= 16, "fps_kdline_height", f"must be in [1, 16], got {self.fps_kdline_height}")


@dataclass(frozen=True)
class SegmentationNetConfig:
    """The improved U-Net on the organized XYZ image (GroupNorm + ReLU, dilations, ESP modules).

    The H x W x 3 world XYZ image is subsampled by ``input_stride`` (every stride-th pixel, so depth
    edges are not blurred) and zero-padded to a multiple of 16; x and y are centred on the mean of the
    valid pixels, and all three are divided by ``xyz_scale_m``.
    """

    input_stride: int
    channels: tuple[int, int, int, int, int]  # per U-Net level, the last is the bottleneck
    groups: int  # GroupNorm groups (divides every channel count)
    esp_branches: int  # parallel dilated branches in an ESP module (dilations 1, 2, 4, ...)
    bottleneck_dilation: int  # dilation of the 9th (bottleneck) convolution
    num_classes: int  # 3: background, table, object (UOIS); 2: background, object
    xyz_scale_m: float  # [m]

    def __post_init__(self):
        _check(1 <= self.input_stride <= 16, "input_stride", f"must be in [1, 16], got {self.input_stride}")
        _check(all(c >= 1 for c in self.channels), "channels", "must be positive")
        _check(self.groups >= 1 and all(c % self.groups == 0 for c in self.channels), "groups",
               f"must divide every channel count {list(self.channels)}, got {self.groups}")
        _check(2 <= self.esp_branches <= 6, "esp_branches", f"must be in [2, 6], got {self.esp_branches}")
        _check(all(c % self.esp_branches == 0 for c in self.channels[2:]), "esp_branches",
               f"must divide the channels of the ESP levels 3..5 {list(self.channels[2:])}, got {self.esp_branches}")
        _check(1 <= self.bottleneck_dilation <= 8, "bottleneck_dilation", f"must be in [1, 8], got {self.bottleneck_dilation}")
        _check(self.num_classes in (2, 3), "num_classes", f"must be 2 (background, object) or 3 (background, table, object), got {self.num_classes}")
        _check(0.01 <= self.xyz_scale_m <= 10.0, "xyz_scale_m", f"must be in [0.01, 10] m, got {self.xyz_scale_m}")


@dataclass(frozen=True)
class MeanShiftConfig:
    """Mean-shift clustering of the predicted object centres (xyz + offset) into instances."""

    bandwidth_m: float  # [m] kernel bandwidth
    kernel: KernelName
    max_iters: int
    num_seeds: int  # seeds drawn by farthest point sampling of the votes
    min_instance_pixels: int  # instances smaller than this (at the network's resolution) are dropped

    def __post_init__(self):
        _check(0.001 <= self.bandwidth_m <= 0.5, "bandwidth_m", f"must be in [0.001, 0.5] m, got {self.bandwidth_m}")
        _check(1 <= self.max_iters <= 200, "max_iters", f"must be in [1, 200], got {self.max_iters}")
        _check(1 <= self.num_seeds <= 10000, "num_seeds", f"must be in [1, 10000], got {self.num_seeds}")
        _check(0 <= self.min_instance_pixels <= 100000, "min_instance_pixels", f"must be in [0, 100000], got {self.min_instance_pixels}")


@dataclass(frozen=True)
class NetworkLossConfig:
    """Loss weights: loss_pre = grasp (focal + bins + score) + suction (same); loss_nonpre = lambda_fg l_fg + lambda_co l_co."""

    focal_alpha: float
    focal_gamma: float
    grasp_focal: float
    grasp_bins: float
    grasp_score: float
    suction_focal: float
    suction_bins: float
    suction_score: float
    lambda_fg: float
    lambda_co: float
    huber_delta_m: float  # [m] where the centre-offset Huber loss turns from quadratic to linear

    def __post_init__(self):
        _check(0.0 <= self.focal_alpha <= 1.0, "focal_alpha", f"must be in [0, 1], got {self.focal_alpha}")
        _check(0.0 <= self.focal_gamma <= 10.0, "focal_gamma", f"must be in [0, 10], got {self.focal_gamma}")
        for name in ("grasp_focal", "grasp_bins", "grasp_score", "suction_focal", "suction_bins", "suction_score", "lambda_fg", "lambda_co"):
            v = getattr(self, name)
            _check(0.0 <= v <= 1000.0, name, f"must be in [0, 1000], got {v}")
        _check(1e-5 <= self.huber_delta_m <= 1.0, "huber_delta_m", f"must be in [1e-5, 1] m, got {self.huber_delta_m}")


@dataclass(frozen=True)
class TrainConfig:
    """Adam + divide-on-plateau schedule, as the paper (batch 8); ``iterations`` optimizer steps in all."""

    lr: float
    lr_decay: float  # factor applied when the validation loss plateaus
    plateau_patience: int  # [epochs] without improvement before the decay
    min_lr: float
    weight_decay: float
    batch_size: int
    iterations: int
    val_fraction: float  # share of the scenes held out for validation (split by file name hash)
    checkpoint_every: int  # [iterations]
    num_workers: int  # DataLoader worker processes (0: in the main process)
    augment: bool  # random rotation about the vertical axis and 1 mm jitter (prehensile only)

    def __post_init__(self):
        _check(1e-7 <= self.lr <= 1.0, "lr", f"must be in [1e-7, 1], got {self.lr}")
        _check(0.0 < self.lr_decay <= 1.0, "lr_decay", f"must be in (0, 1], got {self.lr_decay}")
        _check(0 <= self.plateau_patience <= 1000, "plateau_patience", f"must be in [0, 1000], got {self.plateau_patience}")
        _check(0.0 <= self.min_lr <= self.lr, "min_lr", f"must be in [0, lr], got {self.min_lr}")
        _check(0.0 <= self.weight_decay <= 1.0, "weight_decay", f"must be in [0, 1], got {self.weight_decay}")
        _check(1 <= self.batch_size <= 1024, "batch_size", f"must be in [1, 1024], got {self.batch_size}")
        _check(1 <= self.iterations <= 10_000_000, "iterations", f"must be in [1, 1e7], got {self.iterations}")
        _check(0.0 <= self.val_fraction < 1.0, "val_fraction", f"must be in [0, 1), got {self.val_fraction}")
        _check(1 <= self.checkpoint_every, "checkpoint_every", f"must be >= 1, got {self.checkpoint_every}")
        _check(0 <= self.num_workers <= 64, "num_workers", f"must be in [0, 64], got {self.num_workers}")


@dataclass(frozen=True)
class InferenceConfig:
    """Turning network outputs into proposals."""

    grasp_threshold: float  # positivity probability a point needs to propose a grasp
    suction_threshold: float
    max_grasps: int
    max_suctions: int
    nms_distance_m: float  # [m] proposals closer than this to a better one are dropped
    nms_angle_rad: float  # [rad] ... when their approach axes are also within this angle
    num_threads: int  # torch CPU threads (0: leave torch's default)

    def __post_init__(self):
        for name in ("grasp_threshold", "suction_threshold"):
            v = getattr(self, name)
            _check(0.0 <= v <= 1.0, name, f"must be in [0, 1], got {v}")
        for name in ("max_grasps", "max_suctions"):
            v = getattr(self, name)
            _check(1 <= v <= 100000, name, f"must be in [1, 100000], got {v}")
        _check(0.0 <= self.nms_distance_m <= 0.5, "nms_distance_m", f"must be in [0, 0.5] m, got {self.nms_distance_m}")
        _check(0.0 <= self.nms_angle_rad <= 3.1416, "nms_angle_rad", f"must be in [0, pi] rad, got {self.nms_angle_rad}")
        _check(0 <= self.num_threads <= 256, "num_threads", f"must be in [0, 256], got {self.num_threads}")


@dataclass(frozen=True)
class NetworkConfig:
    """The learned PGS scorer: sizes, bin coding, losses, training and inference settings."""

    bins: BinsConfig
    prehensile: PrehensileNetConfig
    segmentation: SegmentationNetConfig
    meanshift: MeanShiftConfig
    loss: NetworkLossConfig
    train_prehensile: TrainConfig
    train_segmentation: TrainConfig
    inference: InferenceConfig
    device: DeviceName  # where training and inference run
# --- end network ---


@dataclass(frozen=True)
class PgsConfig:
    """All settings of a run."""

    robot: RobotConfig
    world: WorldConfig
    sim: SimConfig
    planning: PlanningConfig
    limits: LimitsConfig
    # --- network ---
    network: NetworkConfig


# ------------------------------------------------------------------------------------------------
# Building from plain data
# ------------------------------------------------------------------------------------------------
def _type_name(tp) -> str:
    if get_origin(tp) is Literal:
        return "one of " + ", ".join(map(str, get_args(tp)))
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp, key: str):
    origin = get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a mapping of {', '.join(f.name for f in dataclasses.fields(tp))}, got {value!r}")
        return build(tp, value, key)
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices:
            raise ConfigError(f"{key}: {value!r} is not valid (valid: {', '.join(map(str, choices))})")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        return None if value is None else _convert(value, args[0], key)
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {key}")  # a bug in a section definition


def build(cls, data: dict, prefix: str = ""):
    """Build the dataclass ``cls`` from a mapping holding every field."""
    hints = get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else str(key)
            raise ConfigError(f"{where}: unknown key (valid: {', '.join(names)})")
    for name in names:
        if name not in data:
            where = f"{prefix}.{name}" if prefix else name
            raise ConfigError(f"{where}: missing key")
    kwargs = {k: _convert(v, hints[k], f"{prefix}.{k}" if prefix else k) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError as e:
        raise ConfigError(f"{prefix}.{e}" if prefix else str(e)) from None


def to_dict(obj) -> Any:
    """A config as plain data (lists for tuples), e.g. for ``pgs config show``."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def _merge(base: dict, override: dict) -> dict:
    out = dict(base)
    for k, v in override.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read_yaml(path: Path) -> dict:
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ConfigError(f"{path}: cannot read config file ({e.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{where}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections (valid: {', '.join(f.name for f in dataclasses.fields(PgsConfig))})")
    return data


def load_config(path: str | Path | None = None, overrides: dict | None = None) -> PgsConfig:
    """The shipped defaults, overridden by the file at ``path`` and then by ``overrides``."""
    data = _read_yaml(DEFAULT_CONFIG_PATH)
    if path is not None:
        data = _merge(data, _read_yaml(Path(path)))
    if overrides:
        data = _merge(data, overrides)
    return build(PgsConfig, data)


def dump_config(cfg: PgsConfig) -> str:
    return yaml.safe_dump(to_dict(cfg), sort_keys=False, default_flow_style=None, width=110)
