"""After a design study's sweep: the best-point search's refinement (docs/model.md 7)."""

from __future__ import annotations

import sys
from pathlib import Path

from scararepro.sweeps.spec import Sweep


def paper_ratios():
    """``(targets, orders)`` of the best-point search, from the paper's Tables 1-2 as
    transcribed in reference-values.yaml."""
    from scararepro.report.reference import load_reference
    from scararepro.sweeps.space import paper_targets, printed_orders

    ref = load_reference()
    t1 = {k: float(v["IAE"]) for k, v in ref["table1"].items()}
    t2 = {k: float(v["IAE"]) for k, v in ref["table2"].items()}
    return paper_targets(t1, t2), printed_orders(t1, t2)


def refine_after_sweep(sw: Sweep, runs: Path, engine: str = "auto", quiet: bool = False) -> None:
    """Run the spec's ``design.refine`` once the design is stored (nothing without one)."""
    from scararepro.sweeps.refine import REFINE_FILE, refine_stored

    d = sw.spec.design
    if d is None or d.refine is None:
        return
    targets, orders = paper_ratios()
    doc = refine_stored(sw, runs, targets, orders, engine=engine)
    if doc is None or quiet:
        return
    if doc.get("status") != "ok":
        print(f"{sw.name}: best-point refinement: {doc.get('status')}", file=sys.stderr)
        return
    print(
        f"{sw.name}: best-point refinement (a search over the unknowns, not a tuning of the "
        f"paper scenario): {doc['evaluations']} evaluations, RMS log distance to the paper's "
        f"ratios {doc['start_distance']:.3g} -> {doc['best_distance']:.3g} "
        f"({Path(runs) / sw.name / REFINE_FILE})",
        file=sys.stderr,
        flush=True,
    )
