"""The ``probdet`` command line: one sub-command per module in :mod:`probdet.commands`.

Each command module defines ``NAME``, ``HELP``, ``add_arguments(parser)``, ``run(args) -> int``,
and the registry of its paths: ``INPUTS`` (argument names of the paths it reads) and ``OUTPUTS``
(:class:`~probdet.io.outputs.Output`, the paths it writes; empty for a command that writes
nothing). Every output is checked by :func:`~probdet.io.outputs.guard_outputs` before the command
runs. Bad input (:class:`~probdet.errors.InputError`) and a failed file operation (``OSError``)
print one line and exit with status 2. Ctrl-C exits with status 130 and writes nothing more, even
when the interrupt was swallowed by a ctypes callback (:mod:`probdet.io.interrupt`).
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Sequence

from probdet import __version__
from probdet.errors import InputError
from probdet.io import interrupt
from probdet.io.outputs import guard_outputs

__all__ = ["main", "COMMANDS"]

# What argparse reads as a negative number (a value) rather than an option: its own pattern knows
# "-5" and "-0.5" but not "-1e300" or "-inf", which it then reports as a missing value ("expected one
# argument") instead of letting the command say what is wrong with the number. No option of ours
# looks like a number, so nothing else changes.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)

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
        p = sub.add_parser(
            mod.NAME,
            help=mod.HELP,
            description=getattr(mod, "DESCRIPTION", mod.HELP),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        mod.add_arguments(p)
        p._negative_number_matcher = _NEGATIVE_NUMBER  # argparse's attribute (module comment above)
        p.set_defaults(_run=mod.run, _module=mod)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``probdet`` console command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 0
    mod = args._module
    with interrupt.handling():
        try:
            guard_outputs(args, command=mod.NAME, inputs=mod.INPUTS, outputs=mod.OUTPUTS)
            status = int(args._run(args) or 0)
            interrupt.check()  # a Ctrl-C swallowed after the last write still ends in 130
            return status
        except InputError as exc:
            print(f"probdet {args.command}: error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"probdet {args.command}: interrupted", file=sys.stderr)
            return 130
        except OSError as exc:
            print(f"probdet {args.command}: error: {_os_error_line(exc)}", file=sys.stderr)
            return 2


def _os_error_line(exc: OSError) -> str:
    """``path: problem`` of a failed file operation, on one line."""
    problem = exc.strerror or str(exc) or type(exc).__name__
    names = [str(n) for n in (exc.filename, exc.filename2) if n is not None]
    return ": ".join([*names, problem]).replace("\n", " ")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
