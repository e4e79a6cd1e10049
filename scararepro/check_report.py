"""CI check that a built report holds every figure and table file.

Usage::

    python -m scararepro.check_report reports [--no-pdf]

Exits 0 when every expected file exists and is non-empty; otherwise prints one line per
missing file on stderr and exits 1 (2 when the folder itself does not exist). Imports
nothing heavy, so it runs in a fraction of a second.

Examples
--------
>>> expected_files(pdf=False)[:3]
['index.html', 'figures/fig02.svg', 'figures/fig02.png']
>>> len(expected_files())  # index + pdf + 11 figures x 3 + 2 tables x 3
41
"""

from __future__ import annotations

import sys
from pathlib import Path

#: Figure ids, as in the paper (Fig. 1 is a photograph of the arm, Fig. 3 a block diagram).
FIGURES = ("fig02", "fig04", "fig05", "fig06", "fig07", "fig08",
           "fig09", "fig10", "fig11", "fig12", "fig13")  # fmt: skip
FIGURE_FORMATS = ("svg", "png", "pdf")
TABLES = ("table1", "table2")
TABLE_FORMATS = ("csv", "md", "tex")
HTML = "index.html"
PDF = "report.pdf"


def expected_files(pdf: bool = True) -> list[str]:
    """Paths, relative to the report folder, of every file a full report contains."""
    out = [HTML] + ([PDF] if pdf else [])
    out += [f"figures/{f}.{x}" for f in FIGURES for x in FIGURE_FORMATS]
    out += [f"tables/{t}.{x}" for t in TABLES for x in TABLE_FORMATS]
    return out


def missing_files(report_dir: Path, pdf: bool = True) -> list[str]:
    """Expected files that are absent or empty under ``report_dir``."""
    report_dir = Path(report_dir)
    return [
        rel
        for rel in expected_files(pdf)
        if not (report_dir / rel).is_file() or (report_dir / rel).stat().st_size == 0
    ]


def main(argv: list[str] | None = None) -> int:
    """Command-line entry; returns the exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    pdf = "--no-pdf" not in args
    args = [a for a in args if a != "--no-pdf"]
    if len(args) != 1:
        print("usage: python -m scararepro.check_report REPORT_DIR [--no-pdf]", file=sys.stderr)
        return 2
    report_dir = Path(args[0])
    if not report_dir.is_dir():
        print(f"error: {report_dir}: no such report folder", file=sys.stderr)
        return 2
    missing = missing_files(report_dir, pdf)
    for rel in missing:
        print(f"missing: {report_dir / rel}", file=sys.stderr)
    if missing:
        print(f"error: {report_dir}: {len(missing)} report file(s) missing", file=sys.stderr)
        return 1
    print(f"{report_dir}: all {len(expected_files(pdf))} report files present")
    return 0


if __name__ == "__main__":  # pragma: no cover - exercised through subprocess in tests
    sys.exit(main())
