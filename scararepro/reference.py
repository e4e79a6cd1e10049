"""The paper's printed numbers, read from ``reference-values.yaml`` (never retyped in code).

The file lives in the shared folder beside the paper, ``<repo>/../shared/paper/``. Set the
environment variable ``SCARAREPRO_REFERENCE`` to use another copy. A missing or damaged
file raises :class:`ReferenceValuesError` (a :class:`~scararepro.storage.ResultsError`)
whose message is one line naming the file and what was expected.

Examples
--------
>>> ref = load_reference()
>>> sorted(ref["table1"]) == ["grnn_smc", "mlp_smc", "nonadaptive_smc"]
True
>>> reference_row(ref, "table2", "sat")["IAE"] > 0
True
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from scararepro.storage import ResultsError

#: Environment variable that overrides the location of the reference file.
ENV_VAR = "SCARAREPRO_REFERENCE"

#: Top-level keys the report needs, and the type each must have.
REQUIRED_KEYS: dict[str, type] = {
    "table1": dict,
    "table2": dict,
    "claims": list,
    "paper_inconsistencies": list,
}


class ReferenceValuesError(ResultsError):
    """``reference-values.yaml`` is missing or does not have the expected shape."""


def repo_root() -> Path:
    """The source tree holding the package (``scararepro/..``)."""
    return Path(__file__).resolve().parent.parent


def default_path() -> Path:
    """``$SCARAREPRO_REFERENCE`` if set, else ``<repo>/../shared/paper/reference-values.yaml``."""
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env)
    return repo_root().parent / "shared" / "paper" / "reference-values.yaml"


def _number(v: Any) -> float | None:
    """A float from a YAML value. YAML 1.1 reads ``1.4233e4`` (no exponent sign) as a string.

    >>> _number("1.4233e4"), _number(2), _number("x")
    (14233.0, 2.0, None)
    """
    if isinstance(v, bool):
        return None
    if isinstance(v, int | float):
        return float(v)
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return None
    return None


def load_reference(path: Path | None = None) -> dict[str, Any]:
    """Read and check the paper's reference values.

    Parameters
    ----------
    path : the YAML file; :func:`default_path` when None.

    Returns
    -------
    The parsed mapping. ``table1`` and ``table2`` map a row key to ``{IAE, ITAE}``
    (converted to floats; units as printed, which the paper does not state); ``claims`` is a list of
    ``{id, text}``; ``paper_inconsistencies`` a list of strings.
    """
    path = Path(path) if path is not None else default_path()
    if not path.is_file():
        raise ReferenceValuesError(
            f"{path}: paper reference values missing (set {ENV_VAR} to its location)"
        )
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ReferenceValuesError(f"{path}: cannot read as YAML ({first})") from None
    if not isinstance(data, dict):
        raise ReferenceValuesError(f"{path}: expected a mapping at top level")
    for key, typ in REQUIRED_KEYS.items():
        if not isinstance(data.get(key), typ):
            raise ReferenceValuesError(f"{path}: key {key!r} missing or not a {typ.__name__}")
    for table in ("table1", "table2"):
        for row, vals in data[table].items():
            nums = {k: _number(vals.get(k)) if isinstance(vals, dict) else None
                    for k in ("IAE", "ITAE")}  # fmt: skip
            if None in nums.values():
                raise ReferenceValuesError(
                    f"{path}: {table}.{row}: expected numbers IAE and ITAE, got {vals!r}"
                )
            data[table][row] = {**vals, **nums}
    for i, claim in enumerate(data["claims"]):
        if not (isinstance(claim, dict) and isinstance(claim.get("id"), str)):
            raise ReferenceValuesError(f"{path}: claims[{i}]: expected a mapping with an 'id'")
    data["_path"] = str(path)
    return data


def reference_row(ref: Mapping[str, Any], table: str, row: str) -> dict[str, float] | None:
    """``{"IAE": ..., "ITAE": ...}`` of one printed row as floats, or None if absent."""
    vals = ref.get(table, {}).get(row)
    if vals is None:
        return None
    return {"IAE": float(vals["IAE"]), "ITAE": float(vals["ITAE"])}
