"""The ``pgs`` command line.

Every command accepts ``--config FILE`` and ``--seed N``; commands that write files take ``--out DIR``.
Bad input ends with one line on stderr (``pgs: error: ...``) and a non-zero exit status:
2 for bad arguments, configs and files, 3 for unreachable targets and failed plans.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from executive.commands import MODULES
from executive.commands.common import EXIT_BAD_INPUT, EXIT_UNREACHABLE, CommandFailed, UsageError
from executive.config import ConfigError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pgs", description="Push-Grasp-Suction: clear cluttered tables with a dual-arm YuMi.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in MODULES:
        importlib.import_module(f"executive.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 0 if args.command is None else EXIT_BAD_INPUT
    try:
        return int(func(args) or 0)
    except (ConfigError, UsageError) as e:
        print(f"pgs: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CommandFailed as e:
        print(f"pgs: failed: {e}", file=sys.stderr)
        return EXIT_UNREACHABLE
    except BrokenPipeError:  # output piped into `head` and the like
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
