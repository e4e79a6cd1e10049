"""Choosing trials of an experiment by name (``run --trial NAME``) or pattern (``run -k``).

The selection is the union of the named trials and of those whose name matches the pattern.
A pattern with a glob character (``*?[``) is matched as a glob (:func:`fnmatch.fnmatchcase`),
otherwise as a substring; both are case-sensitive.

>>> select_names(["smc", "grnn_smc", "mlp_smc"], ["smc"], "grnn")
['smc', 'grnn_smc']
>>> select_names(["smc", "grnn_smc"], [], "*_smc")
['grnn_smc']
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from fnmatch import fnmatchcase


class SelectionError(Exception):
    """A ``--trial`` or ``-k`` that selects nothing. ``str()`` is one line."""


def matches(pattern: str, name: str) -> bool:
    """True if ``name`` matches ``pattern`` (glob if it has ``*?[``, else substring)."""
    if any(c in pattern for c in "*?["):
        return fnmatchcase(name, pattern)
    return pattern in name


def select_names(names: Sequence[str], wanted: Sequence[str], pattern: str | None) -> list[str]:
    """The names chosen by ``wanted`` and ``pattern``, in the experiment's order.

    Raises :class:`SelectionError` for a wanted name that is not a trial, or a pattern that
    matches no trial.
    """
    for w in wanted:
        if w not in names:
            close = difflib.get_close_matches(w, list(names), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SelectionError(f"--trial {w!r}: no such trial{hint} (trials: {', '.join(names)})")
    if pattern is not None and not any(matches(pattern, n) for n in names):
        raise SelectionError(f"-k {pattern!r}: matches no trial (trials: {', '.join(names)})")
    return [n for n in names if n in wanted or (pattern is not None and matches(pattern, n))]
