"""Drawing a set of library objects for a random scene."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from robot.library.families import FAMILIES, FAMILY_NAMES, LibraryObject


def draw_objects(n: int, rng: np.random.Generator, weights: Mapping[str, float] | None = None) -> list[LibraryObject]:
    """``n`` objects named ``<kind>_<i>`` (i = 0..n-1 in draw order), families drawn with relative
    ``weights`` (family name -> weight; default equal), kinds uniformly within a family."""
    w = np.array([float((weights or {}).get(name, 1.0 if weights is None else 0.0)) for name in FAMILY_NAMES])
    if w.sum() <= 0:
        raise ValueError(f"family weights must not all be zero (families: {', '.join(FAMILY_NAMES)})")
    fam_idx = rng.choice(len(FAMILIES), size=n, p=w / w.sum())
    out = []
    for i, fi in enumerate(fam_idx):
        lib = FAMILIES[int(fi)].sample(rng, name=f"obj_{i}")
        out.append(lib.named(f"{lib.kind}_{i}"))
    return out
