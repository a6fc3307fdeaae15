"""Which perceived instance is which object, from one perception step to the next.

The robot has no object identities (the simulator's are for scoring only): a remembered object is a
table position. An instance within ``radius`` [m] (horizontally) of a remembered object is that object;
after a push the object is expected where the push should have moved it. The tracker keeps, per object,
the pushes it received and whether it was given up (the paper: at most 2 pushes per object, then it
counts as failed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TrackedObject:
    """An object the mission remembers: its expected centroid (world xy [m]) and its history."""

    key: int
    xy: np.ndarray
    #: where else it may be: after a push, where it was (a push can fail to move it) [m]
    xy_before_push: np.ndarray | None = None
    push_uncertainty: float = 0.0  # [m] how far from ``xy`` a pushed object may have ended up
    pushes: int = 0
    given_up: bool = False
    given_up_reason: str = ""  # push_limit | failures | no_action
    revived: int = 0  # times it was taken up again after being given up
    failed_attempts: int = 0
    failed_kinds: dict = field(default_factory=dict)  # grasp|suction -> failed attempts with that tool
    #: suction attempts on it in which no vacuum built although the cup reached its pose: a surface that
    #: does not seal (porous, woven). Kept when the object is taken up again.
    unsealed: int = 0
    seen: int = 0  # perception step it was last matched


@dataclass
class ObjectTracker:
    radius: float  # [m]
    objects: list[TrackedObject] = field(default_factory=list)
    step: int = 0
    _next_key: int = 0

    def update(self, centroids: dict[int, np.ndarray]) -> dict[int, TrackedObject]:
        """Match this step's instances (id -> world centroid) to remembered objects, greedily by distance;
        unmatched instances become new objects. Returns instance id -> tracked object."""
        self.step += 1
        pairs = []
        for iid, c in centroids.items():
            for k, obj in enumerate(self.objects):
                d = float(np.linalg.norm(np.asarray(c[:2]) - obj.xy))
                if obj.xy_before_push is not None:
                    d = min(max(d - obj.push_uncertainty, 0.0), float(np.linalg.norm(np.asarray(c[:2]) - obj.xy_before_push)))
                if d <= self.radius:
                    pairs.append((d, iid, k))
        pairs.sort()
        out: dict[int, TrackedObject] = {}
        used: set[int] = set()
        for _, iid, k in pairs:
            if iid in out or k in used:
                continue
            obj = self.objects[k]
            obj.xy = np.asarray(centroids[iid][:2], float).copy()
            obj.xy_before_push = None
            obj.push_uncertainty = 0.0
            obj.seen = self.step
            out[iid] = obj
            used.add(k)
        for iid, c in centroids.items():
            if iid not in out:
                obj = TrackedObject(self._next_key, np.asarray(c[:2], float).copy(), seen=self.step)
                self._next_key += 1
                self.objects.append(obj)
                out[iid] = obj
        return out

    def expect_moved(self, obj: TrackedObject, displacement_xy: np.ndarray) -> None:
        """After a push: the object should now lie ``displacement_xy`` [m] further (or, if the push did
        not move it, where it was)."""
        obj.xy_before_push = obj.xy.copy()
        d = np.asarray(displacement_xy, float)[:2]
        obj.xy = obj.xy + d
        obj.push_uncertainty = 0.5 * float(np.linalg.norm(d))  # a push may move it less (or slide it on)

    def give_up(self, obj: TrackedObject, reason: str) -> None:
        obj.given_up = True
        obj.given_up_reason = reason

    def revive(self, max_revivals: int = 1) -> list[TrackedObject]:
        """Take up again the objects of the latest step given up for lack of an action (at most
        ``max_revivals`` times each) or for failed attempts (once: each retry costs attempts), not those
        that used up their pushes: the scene around them has changed since. Returns them."""
        out = []
        for o in self.objects:
            limit = min(1, max_revivals) if o.given_up_reason == "failures" else max_revivals
            if o.seen == self.step and o.given_up and o.given_up_reason != "push_limit" and o.revived < limit:
                o.given_up, o.given_up_reason = False, ""
                o.revived += 1
                o.failed_attempts = 0
                o.failed_kinds = {}
                out.append(o)
        return out

    def active(self) -> list[TrackedObject]:
        """Objects seen in the latest step and not given up."""
        return [o for o in self.objects if o.seen == self.step and not o.given_up]
