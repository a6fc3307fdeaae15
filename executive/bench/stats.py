"""Aggregating benchmark records into groups: a mean and its spread over runs."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable


@dataclass(frozen=True)
class Stat:
    """Mean, sample standard deviation (0 for one value), minimum, maximum and count of a quantity over runs."""

    mean: float
    std: float
    min: float
    max: float
    n: int

    @classmethod
    def of(cls, values: Iterable[float | None]) -> "Stat | None":
        """The statistics of the defined values (None where a run has none, e.g. time per pick without picks)."""
        xs = [float(v) for v in values if v is not None]
        if not xs:
            return None
        mean = sum(xs) / len(xs)
        std = math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
        return cls(mean, std, min(xs), max(xs), len(xs))

    def format(self, scale: float = 1.0, digits: int = 1, of: int | None = None) -> str:
        """``mean ± std`` times ``scale``; ``(k of n runs)`` when only k of ``of`` runs have a value."""
        text = f"{self.mean * scale:.{digits}f}"
        if self.n > 1:
            text += f" ± {self.std * scale:.{digits}f}"
        if of is not None and self.n < of:
            text += f" ({self.n} of {of} runs)"
        return text

    def as_dict(self) -> dict:
        return {"mean": self.mean, "std": self.std, "min": self.min, "max": self.max, "n": self.n}


def fmt(stat: Stat | None, scale: float = 1.0, digits: int = 1, of: int | None = None) -> str:
    return "—" if stat is None else stat.format(scale, digits, of)
