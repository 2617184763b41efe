"""'Did you mean' hints for misspelt names."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def did_you_mean(word: str, candidates: Iterable[str]) -> str | None:
    """``"did you mean 'x'?"`` for the closest candidate, or None when none is close. A name
    that is a whole part of exactly one candidate (``model`` of ``onnx_model``) is meant before
    one a letter away (``mode``)."""
    names = list(candidates)
    holding = [c for c in names if len(split := c.replace("-", "_").split("_")) > 1 and word in split]
    close = holding if len(holding) == 1 else difflib.get_close_matches(word, names, n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'?" if close else None
