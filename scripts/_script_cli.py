"""Argument parsing shared by the scripts: one-line errors with exit code 2, the module docstring
as description and epilog, and argument types (a positive length, a positive number, integers
>= 1 and >= 0).  (Not a script itself.)"""
from __future__ import annotations

import argparse
import math


class OneLineParser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit code 2."""

    def error(self, message: str):  # noqa: D102
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())}\n")


def parser_from_doc(prog: str, doc: str) -> OneLineParser:
    """A parser whose description is the first paragraph of ``doc`` and epilog the rest (verbatim)."""
    parts = doc.split("\n\n")
    return OneLineParser(prog=prog, description=parts[0], formatter_class=argparse.RawDescriptionHelpFormatter,
                         epilog="\n\n".join(parts[1:]))


def positive_length(text: str) -> float:
    """``argparse`` type: a finite length > 0 in metres."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive length in metres, got {text}")
    return v


def positive_number(text: str) -> float:
    """``argparse`` type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return v


def int_at_least(minimum: int):
    """``argparse`` type factory: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {text}")
        return v

    return parse
