"""The object families of random scenes, with the size, mass and friction ranges each is drawn from.

The families differ in what the tools can do with them (the reason tri-mode picking matters):

==============  =====  =======  ======  =========================================================
family          grasp  suction  porous  kinds
==============  =====  =======  ======  =========================================================
small_thin      yes    no       no      pen, stick, clip (bent wire), dowel: narrower than the
                                        20 mm cup or too curved for it to seal
wide_flat       no     yes      no      flat box, book, plate: wider than 50 mm (the gripper's
                                        opening) in every horizontal direction
porous          yes    no       yes     mesh basket, ring, perforated box: no seal can form
medium          yes    yes      no      cube, block, can, bottle lying down
heavy           yes    yes      no      weight block, dense can: 0.40-0.50 kg (YuMi payload 0.5)
==============  =====  =======  ======  =========================================================

The grasp/suction columns describe the design intent; whether a pick succeeds is decided by the
physics. Every draw uses the ``np.random.Generator`` passed in. A drawn object is a
:class:`LibraryObject`: a :class:`~robot.objects.SceneObject` in its own frame (origin at the centre
of its bounding box in the first resting orientation) and the orientations it may rest in.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from robot.library import shapes
from robot.meshes import MeshGeometry
from robot.objects import SceneObject
from robot.transforms import make_T, rpy_to_matrix

Range = tuple[float, float]

_RX90 = rpy_to_matrix([np.pi / 2, 0.0, 0.0])  # lays a z-axis cylinder along world y
_RY90 = rpy_to_matrix([0.0, np.pi / 2, 0.0])


@dataclass(frozen=True)
class Shape:
    """What a kind's builder returns: a primitive (``shape``, ``size``) or a mesh ``geometry``, and
    the resting orientations ``R_world_object`` (before a random yaw) with their probabilities."""

    shape: str
    size: tuple[float, ...]
    geometry: MeshGeometry | None
    rests: tuple[np.ndarray, ...]
    rest_probs: tuple[float, ...]


@dataclass(frozen=True)
class Kind:
    """One kind of object in a family; ``sizes`` describes its size ranges for people."""

    name: str
    sizes: str
    mass: Range  # [kg]
    build: Callable[[np.random.Generator], Shape]


@dataclass(frozen=True)
class Family:
    name: str
    description: str
    graspable: bool
    suctionable: bool
    porous: bool
    friction: Range  # [-] Coulomb coefficient
    rgba: tuple[float, float, float]  # base colour; each object gets a shade of it
    kinds: tuple[Kind, ...]

    def sample(self, rng: np.random.Generator, name: str, kind: str | None = None) -> "LibraryObject":
        """Draw one object (a random kind unless ``kind`` names one) called ``name``."""
        if kind is None:
            k = self.kinds[int(rng.integers(len(self.kinds)))]
        else:
            matches = [k for k in self.kinds if k.name == kind]
            if not matches:
                raise ValueError(f"family {self.name} has no kind {kind!r} (valid: {', '.join(k.name for k in self.kinds)})")
            k = matches[0]
        built = k.build(rng)
        # Rounded as a scene file writes them, so a written scene rebuilds the same world.
        mass = round(float(rng.uniform(*k.mass)), 6)
        friction = round(float(rng.uniform(*self.friction)), 4)
        shade = np.clip(np.asarray(self.rgba) * rng.uniform(0.75, 1.15) + rng.uniform(-0.06, 0.06, 3), 0.05, 1.0)
        size = tuple(round(float(e), 6) for e in (built.size if built.geometry is None else built.geometry.extents))
        obj = SceneObject(
            name=name, shape=built.shape, size=size, T_world_object=np.eye(4), mass=mass, friction=friction,
            porous=self.porous, family=self.name, rgba=(*(round(float(c), 3) for c in shade), 1.0),
            collision="parts", geometry=built.geometry,
        )
        return LibraryObject(obj, k.name, built.rests, built.rest_probs)


@dataclass(frozen=True)
class LibraryObject:
    """A drawn object (pose: identity) and how it may rest on the table."""

    obj: SceneObject
    kind: str
    rests: tuple[np.ndarray, ...]
    rest_probs: tuple[float, ...]

    def rest_rotation(self, rng: np.random.Generator) -> np.ndarray:
        return self.rests[int(rng.choice(len(self.rests), p=np.asarray(self.rest_probs)))]

    def named(self, name: str) -> "LibraryObject":
        return replace(self, obj=replace(self.obj, name=name))


# ------------------------------------------------------------------------------------------------
# Builders (sizes in metres)
# ------------------------------------------------------------------------------------------------
def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _upright() -> tuple[tuple[np.ndarray, ...], tuple[float, ...]]:
    return (np.eye(3),), (1.0,)


def _centred(parts) -> MeshGeometry:
    """Parts moved so the bounding-box centre is the object origin."""
    geo = MeshGeometry.from_parts(parts)
    return geo.transformed(make_T(None, -geo.bounds.mean(axis=0)))


def _box_primitive(lo: Range, mid: Range, hi: Range) -> Callable[[np.random.Generator], Shape]:
    def build(rng):
        return Shape("box", (_u(rng, *lo), _u(rng, *mid), _u(rng, *hi)), None, *_upright())
    return build


def _pen(rng):
    r = _u(rng, 0.004, 0.0065)
    length = _u(rng, 0.11, 0.15)
    tip = _u(rng, 0.012, 0.02)
    # Axis along object x: a cone tip, the barrel, and a pocket clip standing on the barrel.
    profile = [(0.0012, 0.0), (r, tip), (r, length)]
    parts = shapes.revolution(profile, sections=16, T=make_T(_RY90))
    clip_len = _u(rng, 0.025, 0.035)
    parts.append(shapes.box([clip_len, 0.003, 0.0025], [length - clip_len / 2 - 0.004, 0.0, r + 0.001]))
    # Rests: clip up, or on its side (the clip keeps the pen from rolling further).
    return Shape("mesh", (), _centred(parts), (np.eye(3), rpy_to_matrix([np.pi / 2, 0.0, 0.0])), (0.5, 0.5))


def _clip(rng):
    r = _u(rng, 0.0015, 0.0025)
    length = _u(rng, 0.035, 0.07)
    width = _u(rng, 0.012, 0.02)
    if rng.random() < 0.5:  # paper-clip: an outer loop and an inner loop
        pts = [(length * 0.8, width * 0.2), (length * 0.8, 0.0), (0.0, 0.0), (0.0, width),
               (length, width), (length, width * 0.35), (length * 0.15, width * 0.35), (length * 0.15, width * 0.75)]
    else:  # hair-pin: a U with one long leg
        pts = [(length * 0.7, width), (0.0, width), (0.0, 0.0), (length, 0.0)]
    pts3 = [(x, y, 0.0) for x, y in pts]
    return Shape("mesh", (), _centred(shapes.wire(pts3, r)), *_upright())


def _dowel(rng):
    r, length = _u(rng, 0.005, 0.008), _u(rng, 0.04, 0.10)
    return Shape("cylinder", (r, length), None, (_RX90, np.eye(3)), (0.75, 0.25))


def _plate(rng):
    radius, t = _u(rng, 0.035, 0.065), _u(rng, 0.006, 0.015)
    bevel = _u(rng, 0.003, 0.008)
    profile = [(radius - bevel, 0.0), (radius, 0.4 * t), (radius, t)]
    return Shape("mesh", (), _centred(shapes.revolution(profile, sections=32)), *_upright())


def _basket(rng):
    sx, sy, h = _u(rng, 0.06, 0.10), _u(rng, 0.05, 0.08), _u(rng, 0.03, 0.05)
    bar, pitch = _u(rng, 0.003, 0.004), _u(rng, 0.013, 0.018)
    parts = shapes.lattice_panel(sx, sy, bar, pitch, bar, make_T(None, [0.0, 0.0, bar / 2]))  # floor
    for side, (u, T) in enumerate([
        (sx, make_T(rpy_to_matrix([np.pi / 2, 0.0, 0.0]), [0.0, sy / 2 - bar / 2, h / 2])),
        (sx, make_T(rpy_to_matrix([np.pi / 2, 0.0, 0.0]), [0.0, -sy / 2 + bar / 2, h / 2])),
        (sy, make_T(rpy_to_matrix([np.pi / 2, 0.0, np.pi / 2]), [sx / 2 - bar / 2, 0.0, h / 2])),
        (sy, make_T(rpy_to_matrix([np.pi / 2, 0.0, np.pi / 2]), [-sx / 2 + bar / 2, 0.0, h / 2])),
    ]):
        parts += shapes.lattice_panel(u, h, bar, pitch * 1.4, bar, T)  # open-mesh walls
    return Shape("mesh", (), _centred(parts), *_upright())


def _ring(rng):
    r_out = _u(rng, 0.018, 0.035)
    r_in = r_out - _u(rng, 0.005, 0.010)
    h = _u(rng, 0.006, 0.015)
    return Shape("mesh", (), _centred(shapes.annulus(r_in, r_out, h, segments=16)), *_upright())


def _perforated_box(rng):
    sx, sy, h = _u(rng, 0.034, 0.042), _u(rng, 0.055, 0.09), _u(rng, 0.03, 0.045)  # narrow side within the gripper opening less its margins
    wall = 0.003
    parts = [
        shapes.box([sx, sy, wall], [0.0, 0.0, wall / 2]),  # floor
        shapes.box([sx, wall, h], [0.0, sy / 2 - wall / 2, h / 2]),
        shapes.box([sx, wall, h], [0.0, -sy / 2 + wall / 2, h / 2]),
        shapes.box([wall, sy, h], [sx / 2 - wall / 2, 0.0, h / 2]),
        shapes.box([wall, sy, h], [-sx / 2 + wall / 2, 0.0, h / 2]),
    ]
    parts += shapes.lattice_panel(sx, sy, _u(rng, 0.003, 0.004), _u(rng, 0.009, 0.012), wall,
                                  make_T(None, [0.0, 0.0, h - wall / 2]))  # perforated lid
    return Shape("mesh", (), _centred(parts), *_upright())


def _cube(rng):
    a = _u(rng, 0.03, 0.045)
    return Shape("box", (a, a, a), None, *_upright())


def _can(radius: Range, height: Range, p_upright: float) -> Callable[[np.random.Generator], Shape]:
    def build(rng):
        r, h = _u(rng, *radius), _u(rng, *height)
        return Shape("cylinder", (r, h), None, (np.eye(3), _RX90), (p_upright, 1.0 - p_upright))
    return build


def _bottle(rng):
    r = _u(rng, 0.018, 0.024)
    body = _u(rng, 0.09, 0.14)
    shoulder = _u(rng, 0.015, 0.025)
    r_neck = _u(rng, 0.008, 0.012)
    neck = _u(rng, 0.015, 0.03)
    profile = [(r * 0.85, 0.0), (r, 0.006), (r, body), (r_neck, body + shoulder), (r_neck, body + shoulder + neck),
               (r_neck + 0.0015, body + shoulder + neck), (r_neck + 0.0015, body + shoulder + neck + 0.012)]
    # Lying down: the axis along object x.
    return Shape("mesh", (), _centred(shapes.revolution(profile, sections=24, T=make_T(_RY90))), *_upright())


FAMILIES: tuple[Family, ...] = (
    Family("small_thin", "pens, sticks, bent-wire clips, narrow cylinders: too narrow or curved for the 20 mm cup",
           graspable=True, suctionable=False, porous=False, friction=(0.5, 0.9), rgba=(0.85, 0.25, 0.2),
           kinds=(
               Kind("pen", "r 4-6.5 mm, 110-150 mm long, with a pocket clip", (0.008, 0.02), _pen),
               Kind("stick", "100-180 x 6-14 x 5-10 mm", (0.005, 0.03), _box_primitive((0.10, 0.18), (0.006, 0.014), (0.005, 0.010))),
               Kind("clip", "wire r 1.5-2.5 mm, 35-70 x 12-20 mm, paper-clip or hair-pin", (0.004, 0.015), _clip),
               Kind("dowel", "r 5-8 mm, 40-100 mm long, lying or standing", (0.005, 0.04), _dowel),
           )),
    Family("wide_flat", "boxes and plates wider than the gripper's 50 mm opening in every horizontal direction",
           graspable=False, suctionable=True, porous=False, friction=(0.4, 0.8), rgba=(0.2, 0.4, 0.85),
           kinds=(
               Kind("flat_box", "60-140 x 60-140 x 10-40 mm", (0.04, 0.25), _box_primitive((0.06, 0.14), (0.06, 0.14), (0.01, 0.04))),
               Kind("book", "100-160 x 70-120 x 15-35 mm", (0.10, 0.40), _box_primitive((0.10, 0.16), (0.07, 0.12), (0.015, 0.035))),
               Kind("plate", "r 35-65 mm, 6-15 mm thick, bevelled rim", (0.03, 0.20), _plate),
           )),
    Family("porous", "mesh baskets, rings, perforated boxes: graspable, but no suction seal can form",
           graspable=True, suctionable=False, porous=True, friction=(0.5, 0.9), rgba=(0.25, 0.7, 0.3),
           kinds=(
               Kind("basket", "60-100 x 50-80 x 30-50 mm, open top, 3-4 mm bars", (0.03, 0.10), _basket),
               Kind("ring", "outer r 18-35 mm, rim 5-10 mm, 6-15 mm high", (0.01, 0.06), _ring),
               Kind("perforated_box", "34-42 x 55-90 x 30-45 mm, perforated lid", (0.03, 0.12), _perforated_box),
           )),
    Family("medium", "cubes, blocks, cans, bottles lying down: both tools can pick them",
           graspable=True, suctionable=True, porous=False, friction=(0.5, 1.0), rgba=(0.95, 0.7, 0.15),
           kinds=(
               Kind("cube", "30-45 mm", (0.03, 0.15), _cube),
               Kind("block", "30-45 x 45-70 x 25-45 mm", (0.04, 0.20), _box_primitive((0.03, 0.045), (0.045, 0.07), (0.025, 0.045))),
               Kind("can", "r 17-23 mm, 50-100 mm high, mostly upright", (0.05, 0.30), _can((0.017, 0.023), (0.05, 0.10), 0.75)),
               Kind("bottle", "r 18-24 mm, 130-210 mm long with the neck, lying", (0.05, 0.30), _bottle),
           )),
    Family("heavy", "near the YuMi's 0.5 kg payload: weight blocks and dense cans",
           graspable=True, suctionable=True, porous=False, friction=(0.5, 0.9), rgba=(0.4, 0.4, 0.45),
           kinds=(
               Kind("weight", "35-45 x 40-60 x 30-40 mm", (0.40, 0.50), _box_primitive((0.035, 0.045), (0.04, 0.06), (0.03, 0.04))),
               Kind("dense_can", "r 18-22 mm, 50-70 mm high, upright", (0.40, 0.50), _can((0.018, 0.022), (0.05, 0.07), 1.0)),
           )),
)

FAMILY_NAMES: tuple[str, ...] = tuple(f.name for f in FAMILIES)


def family(name: str) -> Family:
    """The family called ``name``; ValueError listing the valid names otherwise."""
    for f in FAMILIES:
        if f.name == name:
            return f
    raise ValueError(f"unknown object family {name!r} (valid: {', '.join(FAMILY_NAMES)})")
