"""The ``autoseg-sim`` command line.

Each sub-command lives in its own module under ``autoseg_sim.commands`` and
exposes ``add_parser(subparsers)``, which registers the command and sets
``func`` to a callable taking the parsed arguments.  Heavy libraries are
imported inside the command, so ``autoseg-sim --help`` is fast.

Exit codes: 0 success, 2 bad input (one-line message), 1 internal error.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from .errors import InputError, StageError

#: Sub-command modules in the order ``--help`` lists them.
COMMANDS = ("scenes", "export_scene", "inspect", "segment", "plan", "simulate", "run", "sweep", "export_program",
            "view", "config")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="autoseg-sim",
        description="Turn a car-body surface mesh into spray-painting robot trajectories and prove them in simulation.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"autoseg-sim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"autoseg_sim.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"autoseg_sim.commands.{name}":
                continue  # command not built yet
            raise
        mod.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = bool(os.environ.get("AUTOSEG_SIM_DEBUG"))
    try:
        rc = args.func(args)
        return int(rc or 0)
    except InputError as exc:
        if debug:
            raise
        print(f"autoseg-sim: error: {exc}", file=sys.stderr)
        return 2
    except StageError as exc:
        if debug:
            raise
        print(f"autoseg-sim: internal error in {exc} (set AUTOSEG_SIM_DEBUG=1 for the traceback)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("autoseg-sim: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last line of defence of a CLI
        if debug:
            raise
        msg = " ".join(str(exc).split())
        print(f"autoseg-sim: internal error: {type(exc).__name__}: {msg} (set AUTOSEG_SIM_DEBUG=1 for the traceback)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
