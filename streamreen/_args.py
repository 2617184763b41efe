"""Argument types for command-line options, shared by the core's commands and plugins'."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def at_least(minimum: float, kind: type = float) -> Callable[[str], float]:
    """An argparse ``type`` reading a ``kind`` (int or float) of at least ``minimum``: a bad
    value is a usage error (exit 2) before the command starts."""
    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {'a whole number' if kind is int else 'a number'}, found {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected at least {minimum:g}, found {text}")
        return value

    return parse
