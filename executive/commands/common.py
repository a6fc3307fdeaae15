"""What every ``pgs`` command shares: common flags, config loading and the exit-status exceptions."""

from __future__ import annotations

import argparse
from pathlib import Path

from executive.config import PgsConfig, load_config

EXIT_BAD_INPUT = 2
EXIT_UNREACHABLE = 3


class UsageError(Exception):
    """Bad input from the user (file, flag or value); the message is one line. Exit status 2."""


class CommandFailed(Exception):
    """An expected failure the user asked about (no IK, no path): exit status 3 with the stage and reason."""


def add_common(p: argparse.ArgumentParser, out: bool = False, out_required: bool = False) -> None:
    """``--config``, ``--seed`` and optionally ``--out`` on a sub-command."""
    p.add_argument("--config", type=Path, default=None, help="YAML file overriding the shipped defaults")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    if out:
        p.add_argument("--out", type=Path, required=out_required, default=None if out_required else Path("out"),
                       help="output directory")


def config_from_args(args) -> PgsConfig:
    return load_config(args.config)
