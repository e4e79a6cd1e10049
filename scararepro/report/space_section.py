"""The report's section on the paper's unknowns (docs/model.md 7; issue 22).

Reads the stored design study (a sweep whose spec has ``design:``, e.g.
``configs/studies/unknowns.yaml``) and renders, per claim with a decisive quantity
(:func:`scararepro.sweeps.space.space_claims`): the share of the declared space where it
holds with its Clopper-Pearson interval (unit: the design point), the failing region, the
sensitivity indices and a map over the two most influential unknowns with the paper's ratio
marked; then the best-point search (design and the stored Nelder-Mead refinement).
:func:`analyse` returns the numbers, :func:`summary_texts` the verdict table's column and
:func:`render` the escaped HTML.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from scararepro.report.stored import find_sweeps
from scararepro.sweeps import space as sp

#: Where the section is in the report.
ANCHOR = "unknowns"
#: The refinement's file (scararepro.sweeps.refine.REFINE_FILE).
REFINE_FILE = "refine.json"


@dataclass
class ClaimSpace:
    """One claim over the declared space."""

    claim: str
    rule: str
    quantity: sp.Quantity
    share: sp.Share
    sensitivity: pd.DataFrame
    top: list[str]
    region: list[dict[str, Any]]
    values: pd.Series
    holds: pd.Series
    paper: float | None
    #: every quantity of the claim, per design point, and the paper's value of each
    ratios: dict[sp.Quantity, pd.Series] = field(default_factory=dict)
    paper_values: dict[str, float | None] = field(default_factory=dict)


@dataclass
class SpaceResult:
    """The analysed design study."""

    name: str
    folder: Path
    n_points: int
    variants: list[str]
    design: dict[str, Any]
    unknowns: pd.DataFrame
    claims: list[ClaimSpace]
    orders_hold: pd.Series
    distance: pd.Series
    ratios: dict[str, pd.Series]
    targets: dict[str, float]
    refine: dict[str, Any] | None = None
    lost: dict[str, int] = field(default_factory=dict)


def thresholds(claims: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """claim id -> threshold name -> value, from the registry (claims.yaml)."""
    out: dict[str, dict[str, float]] = {}
    for c in claims:
        th = c.get("thresholds") or {}
        out[str(c["id"])] = {k: float(v["value"]) for k, v in th.items() if "value" in v}
    return out


def paper_value(q: sp.Quantity, ref: dict[str, Any]) -> float | None:
    """The paper's own value of ratio ``q`` (both rows in one of its tables), or None."""
    if q.den is None:
        return None
    for table in ("table1", "table2"):
        rows = ref.get(table) or {}
        if q.num in rows and q.den in rows and q.metric in rows[q.num]:
            return float(rows[q.num][q.metric]) / float(rows[q.den][q.metric])
    return None


def _bounds(man: dict[str, Any], names: list[str]) -> dict[str, tuple[float, float, str]]:
    from scararepro.sweeps.unknowns import load_unknowns

    d = man["sweep"]["spec"]["design"]
    src = None if d.get("unknowns", "packaged") == "packaged" else d["unknowns"]
    try:
        space = load_unknowns(src)
    except Exception:  # the file moved: the design's own range  # noqa: BLE001
        space = None
    out = {}
    for n in names:
        u = space.unknowns.get(n) if space is not None else None
        if u is None or (u.values is None and (u.low is None or u.high is None)):
            out[n] = (0.0, 1.0, "linear")
        elif u.values is not None:
            out[n] = (min(u.values), max(u.values), "linear")
        else:
            assert u.low is not None and u.high is not None
            out[n] = (u.low, u.high, u.scale)
    return out


def find_design_study(runs_dir: Path) -> tuple[Path, dict, pd.DataFrame] | None:
    """The first stored sweep with a design over the unknowns, or None."""
    for d, man, df in find_sweeps(runs_dir):
        spec = (man.get("sweep") or {}).get("spec") or {}
        if spec.get("design") and "design_point" in df.columns:
            return d, man, df
    return None


def analyse(
    runs_dir: Path, ref: dict[str, Any], claims: list[dict[str, Any]]
) -> SpaceResult | None:
    """The design study under ``runs_dir`` analysed (None when there is none)."""
    found = find_design_study(runs_dir)
    if found is None:
        return None
    d, man, df = found
    p = sp.paired(df)
    names = sp.unknown_names(df)
    vals = p[[f"{sp.PREFIX}{n}" for n in names]].astype(float)
    vals.columns = names
    x = sp.unit_cube(vals, _bounds(man, names))
    seed = int(man["sweep"]["spec"]["design"].get("seed", 0))
    out: list[ClaimSpace] = []
    for c in sp.space_claims(thresholds(claims)):
        variants = {c.quantities[0].num, *(q.den for q in c.quantities if q.den)}
        if not all(f"{v}:kept" in p.columns for v in variants):
            continue
        q = c.quantities[0]
        v = sp.ratio(p, q)
        with np.errstate(invalid="ignore", divide="ignore"):
            y = np.log(v.to_numpy(dtype=float)) if q.den is not None else v.to_numpy(float)
            sens = sp.sensitivity(x, y, names, seed=seed)
        h = c.holds(p)
        out.append(ClaimSpace(
            c.claim, c.rule, q, sp.share(h), sens, sp.most_influential(sens, 2),
            sp.fail_region(vals, h), v, h, paper_value(q, ref),
            {qq: sp.ratio(p, qq) for qq in c.quantities},
            {qq.name: paper_value(qq, ref) for qq in c.quantities},
        ))  # fmt: skip
    t1 = {k: float(r["IAE"]) for k, r in ref["table1"].items()}
    t2 = {k: float(r["IAE"]) for k, r in ref["table2"].items()}
    targets = sp.paper_targets(t1, t2)
    have = all(f"{v}:kept" in p.columns for q in targets for v in (q.num, q.den))
    orders = sp.orders_as_printed(p, sp.printed_orders(t1, t2)) if have else pd.Series(dtype=float)
    dist = sp.distance(p, targets) if have else pd.Series(dtype=float)
    ratios = {q.name: sp.ratio(p, q) for q in targets} if have else {}
    refine = None
    f = d / REFINE_FILE
    if f.is_file():
        try:
            refine = json.loads(f.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            refine = None
    lost = {
        v: int((~p[f"{v}:kept"]).sum())
        for v in sorted({c.split(":")[0] for c in p.columns if c.endswith(":kept")})
    }
    return SpaceResult(
        str(man.get("experiment", d.name)), d, len(p), sorted(df["variant"].unique()),
        man["sweep"]["spec"]["design"], vals, out, orders, dist, ratios,
        {q.name: v for q, v in targets.items()}, refine, lost,
    )  # fmt: skip


def summary_texts(res: SpaceResult | None) -> dict[str, str]:
    """claim id -> "holds on X % of the declared space [lo %, hi %]" for the verdict table."""
    if res is None:
        return {}
    return {c.claim: c.share.text() for c in res.claims}


# --------------------------------------------------------------------------- rendering
def _e(x: object) -> str:
    return escape(str(x))


def _f(x: float | None, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—" if x is None or math.isnan(x) else "∞"
    return f"{x:.{digits}g}"


def _region_text(region: list[dict[str, Any]]) -> str:
    if not region or float(region[0]["contrast"]) < 0.2:
        return "no unknown separates failing from holding points (contrast below 20 points)"
    r = region[0]
    edges, shares = r["edges"], r["fail_share"]
    parts = [
        f"{_f(edges[i])}–{_f(edges[i + 1])}: fails on {100 * s:.0f} %"
        for i, s in enumerate(shares)
        if not math.isnan(s)
    ]
    return f"by {r['unknown']} (thirds of its design values): " + "; ".join(parts)


def _map_figure(res: SpaceResult, c: ClaimSpace):
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    a, b = (c.top + [n for n in res.unknowns.columns if n not in c.top])[:2]
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    v = c.values.to_numpy(dtype=float)
    fin = np.isfinite(v) & (v > 0 if c.quantity.den is not None else np.isfinite(v))
    vmin, vmax = (float(np.min(v[fin])), float(np.max(v[fin]))) if fin.any() else (0.5, 2.0)
    if c.paper is not None:
        vmin, vmax = min(vmin, c.paper), max(vmax, c.paper)
    norm = LogNorm(vmin, vmax) if c.quantity.den is not None and vmin > 0 else Normalize(vmin, vmax)
    xs, ys = res.unknowns[a].to_numpy(), res.unknowns[b].to_numpy()
    hold = c.holds.to_numpy(dtype=float) > 0.5
    sc = None
    for mask, marker, label in ((hold & fin, "o", "holds"), (~hold & fin, "X", "fails")):
        if mask.any():
            sc = ax.scatter(
                xs[mask], ys[mask], c=v[mask], norm=norm, cmap="viridis", marker=marker, s=42,
                edgecolors="k", linewidths=0.4, label=label,
            )  # fmt: skip
    lost = ~fin
    if lost.any():
        ax.scatter(xs[lost], ys[lost], marker="s", facecolors="none", edgecolors="r", s=42,
                   label="lost tracking (no value)")  # fmt: skip
    if sc is not None:
        cb = fig.colorbar(sc, ax=ax)
        cb.set_label(c.quantity.label)
        if c.paper is not None:
            cb.ax.axhline(c.paper, color="r", linewidth=2)
            cb.ax.text(1.05, c.paper, " paper", color="r", va="center",
                       transform=cb.ax.get_yaxis_transform())  # fmt: skip
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{c.claim}: {c.quantity.label}")
    return fig, a, b


def render(res: SpaceResult | None, fig_dir: Path) -> str:
    """The section as escaped HTML (a pointer to the study when it was not run)."""
    import matplotlib

    from scararepro.report.figures import RC, inline_svg, save_figure

    if res is None:
        return (
            "<p>The design study over the paper's unknowns was not run (<code>scararepro sweep "
            "configs/studies/unknowns.yaml</code>; docs/model.md 7).</p>"
        )
    d = res.design
    lost = ", ".join(f"{v} {n}" for v, n in res.lost.items() if n) or "none"
    out = [
        f"<p>Every verdict of this report is computed at one guessed operating point. "
        f"<code>{_e(res.name)}</code> runs every variant of both paper experiments "
        f"({_e(', '.join(res.variants))}) at each of <strong>{res.n_points}</strong> points of a "
        f"{_e(d.get('method', 'sobol'))} design (seed {_e(d.get('seed', 0))}) over the "
        f"{res.unknowns.shape[1]} unknowns declared in "
        f"<code>scararepro/data/unknowns.yaml</code>; ranges and reasons in docs/model.md 7. "
        f"The unit of analysis is the design point; the variants are paired on it. "
        f"Lost tracking (counted as the largest error): {_e(lost)}.</p>",
        '<div class="wide"><table class="sweep"><thead><tr><th>claim</th><th>judged at a '
        "point by</th><th>holds on (95 % Clopper-Pearson)</th><th>decided / undecided"
        "</th><th>most influential (PAWN)</th><th>where it fails</th></tr></thead><tbody>",
    ]
    for c in res.claims:
        s = c.share
        share = f"{100 * s.value:.0f} % [{100 * s.low:.0f} %, {100 * s.high:.0f} %]" if s.n else "—"
        out.append(
            f'<tr><td><a href="#claim-{_e(c.claim)}">{_e(c.claim)}</a></td><td>{_e(c.rule)}</td>'
            f'<td class="num">{_e(share)}</td><td class="num">{s.n} / {s.excluded}</td>'
            f"<td>{_e(', '.join(c.top))}</td><td>{_e(_region_text(c.region))}</td></tr>"
        )
    out.append("</tbody></table></div>")
    out.append(_quantities_html(res))
    if res.claims:
        dummy = {c.claim: c.sensitivity.loc[sp.DUMMY] for c in res.claims}
        out.append(
            "<p>Sensitivity of each claim's first quantity (the log of a ratio) to each "
            "unknown: RBD-FAST first-order index S1 (variance-based) and PAWN (moment-"
            "independent), both given-data estimators from SALib (docs/model.md 7 says why "
            "not Sobol' indices proper). The <em>(dummy)</em> row is a column the model never "
            "reads: an index not above the dummy's is within this design's noise.</p>"
        )
        head = "".join(f"<th>{_e(c.claim)}<br>S1 / PAWN</th>" for c in res.claims)
        out.append(f'<div class="wide"><table class="sweep"><thead><tr><th>unknown</th>{head}'
                   "</tr></thead><tbody>")  # fmt: skip
        for n in [*res.unknowns.columns, sp.DUMMY]:
            cells = []
            for c in res.claims:
                r = c.sensitivity.loc[n]
                above = n != sp.DUMMY and r["pawn"] > dummy[c.claim]["pawn"]
                txt = f"{_f(r['S1'], 2)} / {_f(r['pawn'], 2)}"
                cells.append(
                    f'<td class="num">{"<strong>" + txt + "</strong>" if above else txt}</td>'
                )
            out.append(f"<tr><td>{_e(n)}</td>{''.join(cells)}</tr>")
        out.append("</tbody></table></div>")
        out.append("<p>Bold: PAWN above the dummy's.</p>")
    fig_dir = Path(fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context(RC):  # type: ignore[arg-type]
        import matplotlib.pyplot as plt

        for i, c in enumerate(res.claims):
            fig, a, b = _map_figure(res, c)
            fid = f"unknowns-map-{i + 1}"
            svg = save_figure(fig, fig_dir, fid)
            plt.close(fig)
            paper = f"; red line: the paper's own ratio {_f(c.paper, 4)}" if c.paper else ""
            out.append(
                f'<figure class="sweep" id="{_e(fid)}">{inline_svg(svg, fid)}<figcaption>'
                f"{_e(c.claim)}: {_e(c.quantity.label)} at each design point over {_e(a)} and "
                f"{_e(b)}, the two unknowns with the largest PAWN index (every other unknown "
                f"varies too); circles: the claim holds, crosses: it fails, red squares: lost "
                f"tracking{_e(paper)}.</figcaption></figure>"
            )
    out.append(_best_html(res))
    return "\n".join(out)


def _quantities_html(res: SpaceResult) -> str:
    """Each decisive ratio over the space: its median, the share of points below 1 (with the
    Clopper-Pearson interval) and the paper's own value."""
    rows, seen = [], set()
    for c in res.claims:
        for q, v in c.ratios.items():
            if q.name in seen or q.den is None:
                continue
            seen.add(q.name)
            below = sp.share(sp.decided(v < 1.0, v))
            fin = v[np.isfinite(v)]
            med = float(fin.median()) if len(fin) else math.nan
            rows.append(
                f'<tr><td>{_e(q.label)}</td><td class="num">{_f(med, 4)}</td>'
                f'<td class="num">{100 * below.value:.0f} % [{100 * below.low:.0f} %, '
                f'{100 * below.high:.0f} %]</td><td class="num">{_f(c.paper_values.get(q.name), 4)}'
                "</td></tr>"
            )
    if not rows:
        return ""
    return (
        "<p>The decisive ratios themselves, over the design points (a lost trial the largest "
        "error; both lost: left out):</p>"
        '<div class="wide"><table class="sweep"><thead><tr><th>ratio</th><th>median</th>'
        "<th>below 1 on (95 % Clopper-Pearson)</th><th>paper</th></tr></thead><tbody>"
        + "".join(rows)
        + "</tbody></table></div>"
    )


def _best_html(res: SpaceResult) -> str:
    if res.distance.empty:
        return "<p>The best-point search needs every variant of both experiments.</p>"
    both = res.orders_hold[res.orders_hold > 0.5].index.tolist()
    fin = res.distance[np.isfinite(res.distance)]
    out = [
        '<h3 id="unknowns-best">Is there a reasonable setting that gives the paper\'s tables?</h3>',
        f"<p>A search over the unknowns, reported as such: it never changes the paper-scenario "
        f"configs. Design points where Table 1's order and Table 2's order both come out as "
        f"printed: <strong>{len(both)} of {len(res.orders_hold)}</strong>"
        + (f" (points {_e(', '.join(map(str, both[:20])))})" if both else "")
        + ".</p>",
    ]
    if fin.empty:
        out.append("<p>No design point gives finite ratios.</p>")
        return "\n".join(out)
    best = int(fin.idxmin())
    rows = []
    refine = res.refine if (res.refine or {}).get("status") == "ok" else None
    for name, paper in res.targets.items():
        ours = float(res.ratios[name][best])
        ref_best = (refine or {}).get("best_ratios", {}).get(name)
        rows.append(
            f'<tr><td>{_e(name)}</td><td class="num">{_f(paper, 4)}</td>'
            f'<td class="num">{_f(ours, 4)}</td>'
            + (f'<td class="num">{_f(ref_best, 4)}</td>' if refine else "")
            + "</tr>"
        )
    head = "<th>after refinement</th>" if refine else ""
    out.append(
        f"<p>Closest design point to the paper's four ratios: point {best}, RMS of "
        f"log(ours / paper's) {_f(float(fin[best]))} (0 would be all four equal).</p>"
        f'<div class="wide"><table class="sweep"><thead><tr><th>ratio</th><th>paper</th>'
        f"<th>design point {best}</th>{head}</tr></thead><tbody>{''.join(rows)}</tbody>"
        "</table></div>"
    )
    if refine:
        moved = ", ".join(refine.get("moved", []))
        vals = refine.get("best_values", {})
        out.append(
            f"<p>Local refinement: {_e(refine.get('method', 'Nelder-Mead'))}, from the closest "
            f"design point (point {refine.get('start_design_point')}), moving the "
            f"{len(refine.get('moved', []))} continuous unknowns with the largest PAWN index of "
            f"the distance ({_e(moved)}), the others fixed; {refine.get('evaluations')} "
            f"evaluations of a budget of {refine.get('budget')} (each: every variant once). RMS "
            f"log distance {_f(refine.get('start_distance'))} → "
            f"<strong>{_f(refine.get('best_distance'))}</strong>; both tables' orders as "
            f"printed there: <strong>{'yes' if refine.get('best_orders_as_printed') else 'no'}"
            f"</strong>. Values: "
            + _e(
                ", ".join(
                    f"{k} = {_f(float(v), 4)}"
                    for k, v in vals.items()
                    if k in (refine.get("moved") or [])
                )
            )  # fmt: skip
            + ".</p>"
        )
    else:
        out.append("<p>No local refinement stored (spec <code>design.refine</code>).</p>")
    return "\n".join(out)
