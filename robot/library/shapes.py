"""Convex building blocks for library objects, made with trimesh: boxes, cylinders, frustums of a
revolution, prisms of an extrusion, wire segments and rings.

Every function returns convex, watertight ``trimesh.Trimesh`` parts in metres, so an object is
exactly the union of its parts (``MeshGeometry.from_parts``): what MuJoCo collides with is what the
camera sees. A revolution with a piecewise-linear profile is cut into one frustum per profile segment,
and an annulus into trapezoidal prisms, which is an exact convex decomposition of each.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh

from robot.transforms import make_T

#: Facets around a round part: the chord error of a 25 mm radius is 0.2 mm.
SECTIONS = 24


def box(extents: Sequence[float], center: Sequence[float] = (0.0, 0.0, 0.0), R: np.ndarray | None = None) -> trimesh.Trimesh:
    """A box of full ``extents`` [m] at ``center`` in the object frame, axes rotated by ``R``."""
    return trimesh.creation.box(extents=np.asarray(extents, float), transform=make_T(R, center))


def _frame_z_along(axis: np.ndarray) -> np.ndarray:
    """A rotation whose z column is the unit vector ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def cylinder(radius: float, length: float, center: Sequence[float] = (0.0, 0.0, 0.0),
             axis: Sequence[float] = (0.0, 0.0, 1.0), sections: int = SECTIONS) -> trimesh.Trimesh:
    """A faceted cylinder (a prism over a regular polygon) of ``radius`` and ``length`` [m]."""
    return trimesh.creation.cylinder(radius=radius, height=length, sections=sections,
                                     transform=make_T(_frame_z_along(np.asarray(axis, float)), center))


def revolution(profile: Sequence[Sequence[float]], sections: int = SECTIONS,
               T: np.ndarray | None = None) -> list[trimesh.Trimesh]:
    """A solid of revolution about the z axis, as one convex frustum per profile segment.

    ``profile``: (radius, z) points [m] with z increasing; the solid is r <= profile(z).
    ``T`` (4x4) places the result in the object frame.
    """
    pts = np.asarray(profile, float)
    if np.any(np.diff(pts[:, 1]) < 0):
        raise ValueError("revolution profile: z must not decrease")
    parts = []
    for (r0, z0), (r1, z1) in zip(pts[:-1], pts[1:]):
        if z1 - z0 <= 1e-6:
            continue
        seg = np.array([[0.0, z0], [r0, z0], [r1, z1], [0.0, z1]])
        part = trimesh.creation.revolve(seg, sections=sections)
        part = part.convex_hull  # drops the axis points of the caps; the solid is unchanged
        if T is not None:
            part.apply_transform(T)
        parts.append(part)
    return parts


def prism(polygon: Sequence[Sequence[float]], z0: float, z1: float, T: np.ndarray | None = None) -> trimesh.Trimesh:
    """The extrusion from ``z0`` to ``z1`` [m] of a convex polygon (x, y points [m], counter-clockwise)."""
    poly = np.asarray(polygon, float)
    n = len(poly)
    faces = np.array([[0, k, k + 1] for k in range(1, n - 1)])  # a fan: valid for convex polygons
    part = trimesh.creation.extrude_triangulation(poly, faces, height=z1 - z0, transform=make_T(None, [0.0, 0.0, z0]))
    part = part.convex_hull
    if T is not None:
        part.apply_transform(T)
    return part


def annulus(r_inner: float, r_outer: float, height: float, segments: int = 16,
            T: np.ndarray | None = None) -> list[trimesh.Trimesh]:
    """A ring (washer) about z from z = -height/2 to +height/2, as ``segments`` trapezoidal prisms."""
    parts = []
    for k in range(segments):
        a0, a1 = 2 * np.pi * k / segments, 2 * np.pi * (k + 1) / segments
        quad = [(r_inner * np.cos(a0), r_inner * np.sin(a0)), (r_outer * np.cos(a0), r_outer * np.sin(a0)),
                (r_outer * np.cos(a1), r_outer * np.sin(a1)), (r_inner * np.cos(a1), r_inner * np.sin(a1))]
        parts.append(prism(quad, -height / 2, height / 2, T))
    return parts


def wire(points: Sequence[Sequence[float]], radius: float) -> list[trimesh.Trimesh]:
    """A bent wire of ``radius`` [m] along a polyline (3-D points [m]): one capsule per segment,
    so consecutive segments join smoothly at the bends."""
    pts = np.asarray(points, float)
    parts = []
    for p0, p1 in zip(pts[:-1], pts[1:]):
        d = p1 - p0
        length = float(np.linalg.norm(d))
        if length < 1e-6:
            continue
        cap = trimesh.creation.capsule(height=length, radius=radius, count=[10, 10])
        cap.apply_transform(make_T(_frame_z_along(d), (p0 + p1) / 2))
        parts.append(cap.convex_hull)
    return parts


def lattice_panel(size_u: float, size_v: float, bar: float, pitch: float, thickness: float,
                  T: np.ndarray) -> list[trimesh.Trimesh]:
    """A flat grid of square-section bars in the u-v plane (a frame plus inner bars every ~``pitch``),
    centred on the origin of ``T``; holes are about ``pitch - bar`` wide."""
    parts = []
    nu = max(1, int(round(size_u / pitch)))
    nv = max(1, int(round(size_v / pitch)))
    for i in range(nu + 1):  # bars along v at u positions
        u = -size_u / 2 + bar / 2 + i * (size_u - bar) / nu
        parts.append(box([bar, size_v, thickness], [u, 0.0, 0.0]))
    for j in range(nv + 1):  # bars along u at v positions, between the previous ones
        v = -size_v / 2 + bar / 2 + j * (size_v - bar) / nv
        parts.append(box([size_u - 2 * bar, bar, thickness], [0.0, v, 0.0]))
    for p in parts:
        p.apply_transform(T)
    return parts
