"""Command-line options that several subcommands share, defined once."""

from __future__ import annotations

import argparse


def add_overrides(
    p: argparse.ArgumentParser, help: str = "override a scenario key (repeatable)"
) -> None:
    """``--set SECTION.KEY=VALUE`` (repeatable) into ``args.overrides``."""
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help=help,
    )
