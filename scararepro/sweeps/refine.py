"""The best-point search's local refinement: Nelder-Mead from the design point closest to the
paper's ratios (docs/model.md 7).

A search over the unknowns, reported as such: it never changes the paper-scenario configs.
The objective is :func:`scararepro.sweeps.space.distance` (RMS of ``log(ours / paper's)``
over the four ratios); an evaluation runs every variant of the study at one point. The
unknowns moved are the ``dims`` continuous ones with the largest PAWN index of the distance
over the design (integer, stepped and discrete unknowns stay at the start point's values:
a simplex does not move on a lattice). The result is stored as ``refine.json`` in the
study's folder, written whole (temporary file and rename) holding the folder's lock.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from scararepro.config import TrialConfig, set_path
from scararepro.sweeps import space as sp
from scararepro.sweeps.spec import Sweep, get_path
from scararepro.sweeps.unknowns import Space, fill_elements, load_unknowns, to_point

#: File of the refinement's result in the study's folder.
REFINE_FILE = "refine.json"


def _space(sw: Sweep) -> Space:
    d = sw.spec.design
    assert d is not None
    src = None if d.unknowns == "packaged" else Path(sw.source_path).parent / d.unknowns
    space = load_unknowns(src)
    chosen = [n for n in (d.only or space.names) if n not in d.exclude]
    return space.subset(chosen)


def _bounds(space: Space) -> dict[str, tuple[float, float, str]]:
    out = {}
    for n, u in space.unknowns.items():
        if u.values is not None:
            out[n] = (min(u.values), max(u.values), "linear")
        else:
            assert u.low is not None and u.high is not None
            out[n] = (u.low, u.high, u.scale)
    return out


def _continuous(space: Space) -> list[str]:
    return [
        n
        for n, u in space.unknowns.items()
        if u.values is None and not u.integer and u.step is None
    ]


def evaluate(
    sw: Sweep, values: Mapping[str, float], space: Space, engine: str = "auto"
) -> pd.DataFrame:
    """Run every variant of ``sw`` at ``values`` (one design point); its paired row."""
    from scararepro.core import loop
    from scararepro.results import records

    point = to_point(space, values)
    rows = []
    seen: set[str] = set()
    for st in sw.trials:
        if st.variant in seen:
            continue
        seen.add(st.variant)
        d = st.config.model_dump(mode="json")
        for k, v in point.items():
            set_path(d, k, fill_elements(v, get_path(d, k)))
        cfg = TrialConfig.model_validate(d)
        try:
            res, used = loop.run(cfg, engine=engine)
            m = records.sim_record(cfg, res, used)
        except Exception as exc:  # an error counts as a lost trial
            m = records.error_record(cfg, f"{type(exc).__name__}: {exc}")
        rows.append({"design_point": 0, "variant": st.variant, **m,
                     **{f"{sp.PREFIX}{n}": v for n, v in values.items()}})  # fmt: skip
    df = pd.DataFrame(rows)
    for c in ("IAE", "ITAE", "chatter_pct_u1", "chatter_pct_u2"):
        if c not in df:
            df[c] = np.nan
    return sp.paired(df)


def refine(
    sw: Sweep,
    table: pd.DataFrame,
    targets: Mapping[sp.Quantity, float],
    orders: Sequence[Sequence[str]],
    *,
    evaluations: int,
    dims: int,
    seed: int = 0,
    engine: str = "auto",
) -> dict[str, Any]:
    """Nelder-Mead over ``dims`` unknowns from the design point closest to ``targets``.

    Returns the JSON document of ``refine.json``: the start (design point, distance), the
    unknowns moved, every evaluation's distance, and the best point's values, ratios,
    distance and whether both tables' orders come out as printed there.
    """
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    space = _space(sw)
    p = sp.paired(table)
    dist = sp.distance(p, targets)
    finite = dist[np.isfinite(dist)]
    if finite.empty:
        return {"status": "no design point with finite ratios", "evaluations": 0}
    start = int(finite.idxmin())
    names = [n for n in space.names if f"{sp.PREFIX}{n}" in p.columns]
    vals = p[[f"{sp.PREFIX}{n}" for n in names]]
    vals.columns = names
    bounds = _bounds(space)
    x = sp.unit_cube(vals, bounds)
    sens = sp.sensitivity(x[np.isfinite(dist.to_numpy())], finite.to_numpy(), names, seed=seed)
    cont = [n for n in sp.most_influential(sens, len(names)) if n in _continuous(space)]
    moved = cont[:dims]
    base_vals = {n: float(vals[n].to_numpy(dtype=float)[vals.index.get_loc(start)]) for n in names}
    u0 = sp.unit_cube(vals.loc[[start], moved], bounds)[0]
    history: list[dict[str, Any]] = []

    def at(u: np.ndarray) -> dict[str, float]:
        out = dict(base_vals)
        for n, ui in zip(moved, np.clip(u, 0.0, 1.0 - 1e-12), strict=True):
            out[n] = space.unknowns[n].value(float(ui))
        return out

    def objective(u: np.ndarray) -> float:
        v = at(u)
        row = evaluate(sw, v, space, engine)
        d = float(sp.distance(row, targets).iloc[0])
        history.append({"values": v, "distance": d if math.isfinite(d) else None,
                        "row": row})  # fmt: skip
        return d if math.isfinite(d) else 1e6

    step = 0.1
    simplex = np.vstack([u0, *[np.clip(u0 + step * e, 0, 1) if u0[i] + step <= 1
                               else np.clip(u0 - step * e, 0, 1)
                               for i, e in enumerate(np.eye(len(moved)))]])  # fmt: skip
    if moved:
        minimize(
            objective, u0, method="Nelder-Mead",
            options={"maxfev": evaluations, "initial_simplex": simplex, "xatol": 1e-3,
                     "fatol": 1e-4},
        )  # fmt: skip
    best = min(
        (h for h in history if h["distance"] is not None),
        key=lambda h: h["distance"],
        default=None,
    )
    doc: dict[str, Any] = {
        "status": "ok",
        "method": "Nelder-Mead (scipy.optimize.minimize), initial simplex 0.1 of the unit cube",
        "start_design_point": start,
        "start_distance": float(dist[start]),
        "moved": moved,
        "evaluations": len(history),
        "budget": evaluations,
        "distances": [h["distance"] for h in history],
        "seconds": round(time.perf_counter() - t0, 2),
    }
    if best is not None and best["distance"] < float(dist[start]):
        row = best["row"]
        doc.update(
            best_distance=best["distance"],
            best_values=best["values"],
            best_ratios={q.name: float(sp.ratio(row, q).iloc[0]) for q in targets},
            best_orders_as_printed=bool(sp.orders_as_printed(row, orders).iloc[0]),
        )
    else:
        start_row = p.loc[[start]]
        doc.update(
            best_distance=float(dist[start]),
            best_values=base_vals,
            best_ratios={q.name: float(sp.ratio(start_row, q).iloc[0]) for q in targets},
            best_orders_as_printed=bool(sp.orders_as_printed(start_row, orders).iloc[0]),
            note="no evaluation came closer than the start point",
        )
    return json.loads(json.dumps(doc, default=float))


def refine_stored(
    sw: Sweep,
    out_dir: Path,
    targets: Mapping[sp.Quantity, float],
    orders: Sequence[Sequence[str]],
    engine: str = "auto",
) -> dict[str, Any] | None:
    """Run the spec's ``design.refine`` on the stored table of ``sw`` under ``out_dir``;
    store ``refine.json`` (holding the folder's lock). None when the spec asks for none
    or the table is incomplete. A stored result of the same table and settings is reused."""
    from scararepro.digest import file_sha256
    from scararepro.results.storage import read_json, results_lock, write_json
    from scararepro.sweeps.run import SWEEP_TABLE

    d = sw.spec.design
    if d is None or d.refine is None:
        return None
    sdir = Path(out_dir) / sw.name
    with results_lock(sdir):
        table_path = sdir / SWEEP_TABLE
        if not table_path.is_file():
            return None
        table = pd.read_parquet(table_path)
        if len(table) != len(sw.trials):
            return None
        key = {
            "table_sha256": file_sha256(table_path),
            "settings": d.refine.model_dump(mode="json"),
            "targets": {q.name: v for q, v in targets.items()},
        }
        f = sdir / REFINE_FILE
        if f.is_file():
            try:
                old = read_json(f)
            except Exception:  # a damaged file is recomputed  # noqa: BLE001
                old = {}
            if old.get("key") == key:
                return old
        doc = refine(
            sw, table, targets, orders, evaluations=d.refine.evaluations,
            dims=d.refine.unknowns, seed=d.seed, engine=engine,
        )  # fmt: skip
        doc["key"] = key
        write_json(f, doc)
        return doc
