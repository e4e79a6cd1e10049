"""The numbers the docs quote come from commands that this test runs, to the printed digits.

``docs/logs.md`` quotes the IAE of the example ``configs/examples/hardware-vs-sim.yaml``
(the logged trial and its simulated twin) and their relative difference. The test runs
that example, as the doc tells a user to, and compares each quoted number with the
computed one rounded to the digits the doc prints. When the simulation changes on
purpose, update the numbers in the doc from this test's message.

The doc is found from the repository root (``docs/logs.md``, or a ``logs.md`` shipped
inside the package), so the check follows the file if it moves.
"""

from __future__ import annotations

import json
import re
from decimal import Decimal
from pathlib import Path

import pytest
from conftest import REPO

EXAMPLE = REPO / "configs" / "examples" / "hardware-vs-sim.yaml"
QUOTE = re.compile(
    r"Measured:\s+IAE\s+(?P<log>[0-9.]+)\s+\(log,\s+100\s+Hz\)\s+vs\s+(?P<twin>[0-9.]+)\s+"
    r"deg·s\s+\(twin,\s+1\s+kHz\),\s+relative\s+difference\s+(?P<rel>[0-9.eE+-]+)"
)


def logs_doc() -> Path:
    root = REPO
    found = [root / "docs" / "logs.md", *sorted((root / "scararepro").rglob("logs.md"))]
    for p in found:
        if p.is_file():
            return p
    pytest.fail(f"logs.md not found under {root} (docs/ or the package)")


def as_printed(value: float, printed: str) -> str:
    """``value`` with as many decimals (or significant digits, for 1e-6 forms) as ``printed``."""
    if "e" in printed.lower():
        mant = printed.lower().split("e")[0]
        sig = len(mant.replace(".", "").lstrip("0")) or 1
        return f"{value:.{sig - 1}e}"
    decimals = -Decimal(printed).as_tuple().exponent  # type: ignore[operator]
    return f"{value:.{decimals}f}"


def test_logs_doc_quotes_the_numbers_the_example_gives(tmp_path):
    from scararepro.config import load_experiment
    from scararepro.results.runner import run_experiment

    doc = logs_doc()
    m = QUOTE.search(doc.read_text(encoding="utf-8"))
    assert m, f"{doc}: the 'Measured: IAE ... (log, 100 Hz) vs ... (twin, 1 kHz)' sentence"
    run_experiment(load_experiment(EXAMPLE), tmp_path)
    iae = {
        t: json.loads((tmp_path / "hardware-vs-sim" / t / "metrics.json").read_text())["IAE"]
        for t in ("logged", "twin")
    }
    rel = abs(iae["logged"] - iae["twin"]) / iae["twin"]
    computed = {
        "log": as_printed(iae["logged"], m["log"]),
        "twin": as_printed(iae["twin"], m["twin"]),
        "rel": as_printed(rel, m["rel"]),
    }
    quoted = {k: m[k] for k in computed}
    assert float(quoted["log"]) == float(computed["log"]), (doc, quoted, computed)
    assert float(quoted["twin"]) == float(computed["twin"]), (doc, quoted, computed)
    assert float(quoted["rel"]) == float(computed["rel"]), (doc, quoted, computed)


def test_as_printed():
    assert as_printed(5.755521538862948, "5.94156") == "5.75552"
    assert float(as_printed(4.07e-6, "6e-6")) == 4e-6
