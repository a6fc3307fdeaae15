"""The tools' shapes as the proposal tests see them, in the TCP frame, derived from ``robot/yumi/yumi.yaml``.

TCP frame (INTERFACES.md): z = approach (out of the tool toward the object); for the gripper y is the
closing direction and the origin lies midway between the pads at the height of the TCP (114.2 mm from
the flange); for the suction tool the origin is the centre of the cup face.

Gripper (ABB SmartGripper, default fingers), all in the TCP frame [m]:

* pads: inner faces at ``y = +-opening / 2``, ``pad_thickness`` thick outward, ``|x| <= pad_half_width``,
  ``z`` from ``palm_z`` (where the fingers leave the housing) to ``tip_z`` (the fingertips);
* closing region: between the pads, ``z`` in ``[palm_z, tip_z]`` (``closing_depth`` long);
* housing (palm): the box ``|x| <= housing_half[0]``, ``|y| <= housing_half[1]``,
  ``z`` in ``[palm_z - housing_height, palm_z]``.

Suction tool: cup (radius ``cup_radius``, ``cup_height`` behind the face), tube, housing box; the
housing is taken as its circumscribed cylinder so the test holds for any turn about the approach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot.yumi.description import load_data


@dataclass(frozen=True)
class GripperGeometry:
    """Parallel-jaw gripper in the TCP frame [m]."""

    max_opening: float  # largest gap between the pads
    pad_half_width: float  # pad extent along TCP x, each side of the axis
    pad_thickness: float  # pad extent along TCP y, outward from the inner face
    tip_z: float  # fingertips (ahead of the TCP along the approach)
    palm_z: float  # housing face, where the visible fingers start (behind the TCP)
    housing_half: tuple[float, float]  # housing half extents along TCP x, y
    housing_height: float  # housing extent along TCP z, behind the palm face

    @property
    def closing_depth(self) -> float:
        """Length of the closing region along the approach [m]."""
        return self.tip_z - self.palm_z

    def tip_corners(self, opening: float) -> np.ndarray:
        """The 8 outer corners of both fingertips in the TCP frame (8, 3) for a given opening [m]."""
        xs = (-self.pad_half_width, self.pad_half_width)
        ys = (-opening / 2 - self.pad_thickness, -opening / 2, opening / 2, opening / 2 + self.pad_thickness)
        return np.array([[x, y, self.tip_z] for x in xs for y in ys])

    def low_corners(self, opening: float) -> np.ndarray:
        """Corners that could touch a table below a tilted hand: fingertips and the housing face (12, 3)."""
        hx, hy = self.housing_half
        palm = np.array([[sx * hx, sy * hy, self.palm_z] for sx in (-1, 1) for sy in (-1, 1)])
        return np.vstack([self.tip_corners(opening), palm])


@dataclass(frozen=True)
class SuctionGeometry:
    """Suction tool in the TCP frame [m]: z < 0 is behind the cup face, toward the flange."""

    cup_radius: float
    cup_height: float
    tube_radius: float
    tube_length: float  # from behind the cup to the housing
    housing_radius: float  # circumscribed radius of the housing box about the tool axis
    housing_height: float

    @property
    def length(self) -> float:
        """Cup face to the far end of the housing [m]."""
        return self.cup_height + self.tube_length + self.housing_height


def gripper_geometry() -> GripperGeometry:
    """The SmartGripper's pads and housing from ``yumi.yaml`` (fingers at their symmetric mean position).

    The two finger boxes are offset +-0.4 mm along TCP x from the axis; they are taken as centred.
    """
    g = load_data()["tools"]["gripper"]
    lo, hi = np.asarray(g["finger_box"]["min"], float), np.asarray(g["finger_box"]["max"], float)
    tcp_z = float(g["tcp"]["xyz"][2])
    joint_z = float(g["finger_joint_z"])
    housing_c, housing_h = np.asarray(g["housing"]["center"], float), np.asarray(g["housing"]["half_size"], float)
    housing_top = housing_c[2] + housing_h[2]  # flange z of the housing face the fingers come out of
    # The TCP frame is the flange frame turned +90 deg about z: TCP x = flange y, TCP y = -flange x.
    return GripperGeometry(
        max_opening=2.0 * float(g["finger_stroke"][1]),
        pad_half_width=0.5 * float(hi[1] - lo[1]),
        pad_thickness=float(hi[0] - lo[0]),
        tip_z=joint_z + float(hi[2]) - tcp_z,
        palm_z=float(max(joint_z + float(lo[2]), housing_top) - tcp_z),
        housing_half=(float(housing_h[1]), float(housing_h[0])),
        housing_height=float(2.0 * housing_h[2]),
    )


def suction_geometry(cup_radius: float | None = None) -> SuctionGeometry:
    """The suction tool from ``yumi.yaml``; ``cup_radius`` [m] overrides the default (robot.suction_cup_radius)."""
    s = load_data()["tools"]["suction"]
    hc, hh = np.asarray(s["housing"]["center"], float), np.asarray(s["housing"]["half_size"], float)
    housing_top = hc[2] + hh[2]
    length, cup_h = float(s["length"]), float(s["cup_height"])
    return SuctionGeometry(
        cup_radius=float(s["cup_radius"] if cup_radius is None else cup_radius),
        cup_height=cup_h,
        tube_radius=float(s["tube_radius"]),
        tube_length=float(length - cup_h - housing_top),
        housing_radius=float(np.hypot(hh[0], hh[1])),
        housing_height=float(2.0 * hh[2]),
    )
