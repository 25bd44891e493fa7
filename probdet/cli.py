"""The ``probdet`` command line: one sub-command per module in :mod:`probdet.commands`.

Each command module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``.
Bad input (:class:`~probdet.errors.InputError`) prints one line and exits with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from probdet import __version__
from probdet.errors import InputError

__all__ = ["main", "COMMANDS"]

# module names under probdet.commands, in the order --help lists them
COMMANDS = (
    "camera",
    "calibrate",
    "calibrate_board",
    "birdseye",
    "convert",
    "detect",
    "evaluate",
    "simulate",
    "partner",
    "evaluate_partner",
    "run",
    "compare",
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="probdet",
        description="Probabilistic people detection for mobile robots with a hyperbolic-mirror "
                    "omnidirectional camera: the paper's deterministic baseline and a Kalman / "
                    "evidence-grid extension, with simulator, scoring and experiments.",
    )
    parser.add_argument("--version", action="version", version=f"probdet {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod_name in COMMANDS:
        mod = importlib.import_module(f"probdet.commands.{mod_name}")
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``probdet`` console command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args._run(args) or 0)
    except InputError as exc:
        print(f"probdet {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"probdet {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
