"""``pgs config show``: the effective configuration."""

from __future__ import annotations

from executive.commands.common import add_common, config_from_args
from executive.config import dump_config


def cmd_show(args) -> int:
    print(dump_config(config_from_args(args)), end="")
    return 0


def register(sub) -> None:
    p = sub.add_parser("config", help="show the effective configuration")
    csub = p.add_subparsers(dest="subcommand", metavar="SUBCOMMAND")
    q = csub.add_parser("show", help="print the effective config as YAML")
    add_common(q)
    q.set_defaults(func=cmd_show)
