"""The backend registry: names to factories, so ``robot.backend`` in the config picks one.

Factories are named as ``"module:Class"`` strings and imported on first use, so listing the names
(which config validation does) costs nothing. A third-party backend registers itself with
:func:`register_backend` before the config is loaded.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from executive.config import PgsConfig
    from robot.backends.base import ArmBackend
    from robot.world import World

_REGISTRY: dict[str, str | Callable[..., Any]] = {
    "mujoco": "robot.backends.mujoco_backend:MujocoBackend",
    "kinematic": "robot.backends.kinematic_backend:KinematicBackend",
}


class UnknownBackend(ValueError):
    """A backend name that is not registered; the message lists the valid ones."""


def backend_names() -> tuple[str, ...]:
    """The registered names, in registration order."""
    return tuple(_REGISTRY)


def register_backend(name: str, factory: str | Callable[..., Any]) -> None:
    """Register ``factory(world, cfg) -> ArmBackend`` (or its ``"module:Class"`` path) as ``name``."""
    if not name or not name.isidentifier():
        raise ValueError(f"backend name must be an identifier, got {name!r}")
    _REGISTRY[name] = factory


def _resolve(name: str) -> Callable[..., Any]:
    if name not in _REGISTRY:
        raise UnknownBackend(f"unknown backend {name!r} (valid: {', '.join(backend_names())})")
    factory = _REGISTRY[name]
    if isinstance(factory, str):
        module, _, attr = factory.partition(":")
        factory = getattr(importlib.import_module(module), attr)
        _REGISTRY[name] = factory
    return factory


def make_backend(name: str, world: "World", cfg: "PgsConfig | None" = None) -> "ArmBackend":
    """The backend ``name`` driving ``world`` (``cfg`` defaults to the world's config)."""
    return _resolve(name)(world, cfg if cfg is not None else world.cfg)
