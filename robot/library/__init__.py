"""The object library: procedurally made objects (trimesh primitives, revolutions, extrusions, bent
wires, lattices) in families that differ in what grasp and suction can do with them.

``FAMILIES`` lists them (``pgs objects`` prints the table, ``pgs objects --render DIR`` draws a sheet);
``draw_objects(n, rng, weights)`` draws ``n`` objects for a random scene. Every size, mass and friction
is drawn from the ``np.random.Generator`` passed in; collision shapes are exact unions of convex parts
(see ``robot.library.shapes``), so the physics and the camera see the same object.
"""

from robot.library.families import FAMILIES, FAMILY_NAMES, Family, Kind, LibraryObject, family
from robot.library.draw import draw_objects

__all__ = ["FAMILIES", "FAMILY_NAMES", "Family", "Kind", "LibraryObject", "draw_objects", "family"]
