"""The paper's printed numbers, read from ``reference-values.yaml`` (never retyped in code).

The file ships inside the package, ``scararepro/data/reference-values.yaml`` (read with
:mod:`importlib.resources`, so it works from any install). Set the environment variable
``SCARAREPRO_REFERENCE`` to the path of another copy to use that one instead. A missing or damaged
file raises :class:`ReferenceValuesError` (a :class:`~scararepro.results.storage.ResultsError`)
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

import hashlib
import os
from collections.abc import Mapping
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import yaml

from scararepro.results.storage import ResultsError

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


#: The packaged copy, relative to the package.
PACKAGED = "data/reference-values.yaml"


def packaged_path() -> Traversable:
    """The copy shipped in the package, ``scararepro/data/reference-values.yaml``."""
    return resources.files("scararepro").joinpath(PACKAGED)


def default_path() -> Path | Traversable:
    """``$SCARAREPRO_REFERENCE`` if set, else the packaged copy (:func:`packaged_path`)."""
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env)
    return packaged_path()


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


def load_reference(path: Path | Traversable | None = None) -> dict[str, Any]:
    """Read and check the paper's reference values.

    Parameters
    ----------
    path : path
        The YAML file; :func:`default_path` when None.

    Returns
    -------
    dict
        The parsed mapping. ``table1`` and ``table2`` map a row key to ``{IAE, ITAE}``
        (converted to floats; units as printed, which the paper does not state); ``claims`` is
        a list of ``{id, text}``; ``paper_inconsistencies`` a list of strings.
    """
    path = default_path() if path is None else Path(path) if isinstance(path, str) else path
    if not path.is_file():
        why = (
            f"${ENV_VAR} names this file; unset it to use the packaged copy"
            if os.environ.get(ENV_VAR)
            else "the package is incomplete; reinstall scararepro"
        )
        raise ReferenceValuesError(f"{path}: paper reference values missing ({why})")
    try:
        raw = path.read_bytes()
        data = yaml.safe_load(raw.decode("utf-8"))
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
    data["_sha256"] = hashlib.sha256(raw).hexdigest()
    data["_packaged"] = str(path) == str(packaged_path())
    return data


def source_text(ref: Mapping[str, Any]) -> str:
    """Where the paper's values came from, as the report's header says it: ``packaged copy,
    sha256 ...`` (no path of the reader's machine), or the file ``$SCARAREPRO_REFERENCE``
    named, with its sha256.

    >>> source_text({"_path": "/x/reference-values.yaml", "_sha256": "ab" * 32, "_packaged": True})
    'packaged copy (scararepro/data/reference-values.yaml), sha256 abababababab…'
    """
    digest = str(ref.get("_sha256", ""))
    short = f"sha256 {digest[:12]}…" if digest else "sha256 unknown"
    if ref.get("_packaged"):
        return f"packaged copy (scararepro/data/reference-values.yaml), {short}"
    return f"{ref.get('_path', '?')} (${ENV_VAR}), {short}"


def reference_row(ref: Mapping[str, Any], table: str, row: str) -> dict[str, float] | None:
    """``{"IAE": ..., "ITAE": ...}`` of one printed row as floats, or None if absent."""
    vals = ref.get(table, {}).get(row)
    if vals is None:
        return None
    return {"IAE": float(vals["IAE"]), "ITAE": float(vals["ITAE"])}


#: The packaged claims beyond the table claims (issue 16), relative to the package.
CLAIMS = "data/claims.yaml"


def load_claims(path: Path | Traversable | None = None) -> list[dict[str, Any]]:
    """Read the packaged claims file: quoted texts, rules and thresholds written beforehand.

    Parameters
    ----------
    path : path, optional
        The YAML file; ``scararepro/data/claims.yaml`` when None.

    Returns
    -------
    list of dict
        One ``{id, where, text, rule, thresholds, depends_on, registered, changes}`` per
        claim, in the file's order; ``thresholds`` maps a name to ``{value, unit, reason}``.
        ``text`` may be absent for a claim quoted in reference-values.yaml (the registry,
        :mod:`scararepro.report.registry`, takes it from there).

    Raises
    ------
    ReferenceValuesError
        The file is missing, not YAML, or an entry lacks ``id``, ``text`` or ``rule``.
    """
    path = resources.files("scararepro").joinpath(CLAIMS) if path is None else path
    path = Path(path) if isinstance(path, str) else path
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ReferenceValuesError(f"{path}: cannot read the claims ({first})") from None
    items = data.get("claims") if isinstance(data, dict) else None
    if not isinstance(items, list):
        raise ReferenceValuesError(f"{path}: expected a top-level list 'claims'")
    for i, c in enumerate(items):
        if not (
            isinstance(c, dict)
            and all(isinstance(c.get(k), str) for k in ("id", "rule"))
            and isinstance(c.get("text", ""), str)
        ):
            raise ReferenceValuesError(f"{path}: claims[{i}]: expected id, text and rule")
        for key, kind in (("thresholds", dict), ("depends_on", list), ("changes", list),
                          ("registered", dict)):  # fmt: skip
            if not isinstance(c.setdefault(key, kind()), kind):
                raise ReferenceValuesError(
                    f"{path}: claims[{i}] ({c['id']}): {key} must be a {kind.__name__}"
                )
    return items
