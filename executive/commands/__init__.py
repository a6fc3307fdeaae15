"""One module per ``pgs`` command family; each has ``register(subparsers)``.

To add a command, write ``executive/commands/<name>.py`` with a ``register`` function and add its
name to :data:`MODULES` (the order is the order in ``pgs --help``).
"""

MODULES = [
    "config",
    "model",
    "execute",
    "scene",
    "propose",
    "plan",
    "mission",
    "dataset",
    "train",
    "evaluate",
    "bench",
]
