"""The entry point of a command-line module made of subcommands (``python -m service.simulation_cli``,
``python -m service.sweep_cli``): one parser, ``--version``, and the chosen subcommand's exit status."""

from __future__ import annotations

import argparse
from typing import Callable, Sequence

from .version import package_version


def run_subcommands(prog: str, description: str, register: Callable, argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default: the process's) with the subcommands ``register(subparsers)`` adds,
    and run the chosen one (its ``func``): its exit status."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    subparsers = parser.add_subparsers(dest="command", required=True)
    register(subparsers)
    args = parser.parse_args(argv)
    return args.func(args)
