"""The report's Sweeps section: per-level tables, tracking-lost counts, figures, comparisons.

:func:`render` reads every sweep (a folder with ``manifest.json`` of ``kind: sweep`` and a
``sweep.parquet``) under ``runs_dir`` and returns an HTML fragment, already escaped, with
inline SVG figures (also written to ``fig_dir`` as SVG / PNG / PDF).

For each sweep, with the study's design read from its stored spec
(:func:`scararepro.sweeps.summaries.study_spec`):

* the design: what differs between replicates, the unit of analysis of every test, and the
  study's tracking-lost rule (:mod:`scararepro.core.exclusion`);
* the per-level table (:func:`scararepro.sweeps.summaries.summary_rows`, the CLI's rows):
  per variant and every grid / zip value, the trials, kept, lost (diverged) and error
  counts, the mean IAE of the kept trials with its 95 % bootstrap interval (never below 0)
  and the median;
* lost tracking as a result: where trials lost tracking, the counts per level of the
  compared factor and Fisher's exact test of each pair (unit: the trial), Holm-corrected;
* IAE against every numeric swept key (mean of the kept trials and its bootstrap band, one
  line per variant in the variant's registry colour, log axes where the values span more
  than :data:`LOG_SPAN`), with what each point pools named in the caption;
* **saturation / controller / robust-law comparisons** at the study's unit
  (:func:`scararepro.core.conditions.compare_levels`): n at that unit, the units excluded
  and why, the relative difference and its interval, the median paired ratio, d_z, Holm
  p-values, TOST, and the practical-difference decision at the margin; then sentences
  computed from these numbers, with the decision per value of each other swept key.
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from scararepro.core.conditions import (
    NO_PRACTICAL_DIFFERENCE,
    UnitComparison,
    compare_levels,
    compare_pair,
    unit_label,
)
from scararepro.core.exclusion import CountTest, count_test
from scararepro.core.stats import (
    BOOTSTRAP_METHOD,
    EQUIVALENCE_ALPHA,
    EQUIVALENCE_MARGIN,
    bootstrap_mean_ci,
    holm,
)
from scararepro.report.hardware_section import STUDY as HARDWARE_STUDY
from scararepro.report.stored import find_sweeps
from scararepro.sweeps import summaries as sm
from scararepro.sweeps.spec import SweepSpec

#: Metric compared in the sections (eq. 48).
METRIC = "IAE"
#: At least this many replicates per level for a comparison to be called conclusive.
MIN_REPLICATES = 30
#: A test with fewer units than this is flagged: its interval is wide, its verdict weak.
MIN_UNITS = 8
#: Axes are logarithmic where the positive values span at least this factor.
LOG_SPAN = 20.0
#: Holm-adjusted p below this is a difference "beyond noise".
ALPHA = 0.05
#: At most this many parameter figures per sweep (the rest are in the tables).
MAX_FIGURES = 6
#: Swept keys shown in the controller section's sensitivity plot.
ADAPTATION_GAINS = ("controller.gains.b3", "controller.gains.b4")
#: Units of the numeric swept keys drawn on an axis (docs/model.md); others say where to look.
SWEPT_UNITS = {
    "plant.payload.mass": "kg",
    "plant.noise.q_std": "rad",
    "plant.noise.dq_std": "rad/s",
    "plant.quantisation.q_step": "rad",
    "plant.quantisation.dq_step": "rad/s",
    "faults.rate": "per sample",
    "faults.hold_samples": "samples",
    "controller.gains.b2": "s/rad",
    "timing.T": "s",
    "timing.Ts": "s",
}
#: Interval drawn and tabulated for the mean IAE (never below 0; scararepro.core.stats).
CI_TEXT = f"95 % {BOOTSTRAP_METHOD}"


def axis_label(key: str) -> str:
    """Axis label of a swept key with its unit.

    >>> axis_label("plant.payload.mass"), axis_label("controller.gains.b3")
    ('plant.payload.mass [kg]', 'controller.gains.b3 [config units, docs/model.md]')
    """
    return f"{key} [{SWEPT_UNITS.get(key, 'config units, docs/model.md')}]"


RULE = (
    "Every test names its unit of analysis and n at that unit. Where replicates differ only "
    "by noise seeds, the unit is the condition (one mean per grid point and level; the "
    "replicates only make that mean precise) and the paired tests run across conditions. "
    f"Decision on the relative difference of {METRIC} (y/x \u2212 1) with margin "
    f"\u00b1{EQUIVALENCE_MARGIN:.0%}: \u201cno practical difference\u201d (similar accuracy) "
    f"when its {1 - 2 * EQUIVALENCE_ALPHA:.0%} interval lies inside the margin (TOST at "
    f"\u03b1 = {EQUIVALENCE_ALPHA}), whatever its p-value against 0; \u201clower\u201d or "
    "\u201chigher\u201d when it lies beyond the margin; otherwise inconclusive. A difference "
    f"is \u201cbeyond noise\u201d when the Holm-adjusted paired t-test p < {ALPHA} at that "
    "unit. Trials that lost tracking leave the accuracy statistics and are counted."
)


def _e(x: object) -> str:
    return html.escape(str(x), quote=True)


def _num(x: float, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "\u2013"
    return f"{x:.{digits}g}"


def _pct(x: float) -> str:
    return "\u2013" if not np.isfinite(x) else f"{100 * x:+.2f}\u202f%"


def _p(p: float) -> str:
    if not np.isfinite(p):
        return "\u2013"
    return "< 1e-4" if p < 1e-4 else f"{p:.3g}"


def _peq(p: float) -> str:
    """``p = 0.03`` or ``p < 1e-4`` for sentences."""
    txt = _p(p)
    return f"p {txt}" if txt.startswith("<") else f"p = {txt}"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], cls: str = "sweep") -> str:
    th = "".join(f"<th>{_e(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in rows)
    return (
        f'<div class="wide"><table class="{cls}"><thead><tr>{th}</tr></thead>'
        f"<tbody>{body}</tbody></table></div>"
    )


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", s).strip("-").lower() or "sweep"


# --------------------------------------------------------------------------- loading
def _swept(man: dict, df: pd.DataFrame) -> list[str]:
    return [k for k in man.get("sweep", {}).get("swept_keys", []) if k in df.columns]


def _numeric(df: pd.DataFrame, keys: Sequence[str]) -> list[str]:
    return [
        k for k in keys
        if pd.api.types.is_numeric_dtype(df[k]) and not pd.api.types.is_bool_dtype(df[k])
        and df[k].nunique() > 1
    ]  # fmt: skip


def _label_cols(df: pd.DataFrame, swept: Sequence[str]) -> list[str]:
    cats = [k for k in swept if k not in _numeric(df, swept) and df[k].nunique() > 1]
    return ["variant", *cats]


def _label(vals) -> str:
    vals = vals if isinstance(vals, tuple) else (vals,)
    return " / ".join(str(v) for v in vals)


# --------------------------------------------------------------------------- design
def sweep_spec(man: dict, df: pd.DataFrame) -> SweepSpec:
    """The stored spec of a sweep (:func:`scararepro.sweeps.summaries.study_spec`)."""
    return sm.study_spec(man, df)


def design_text(spec: SweepSpec, df: pd.DataFrame, conds: Sequence[str]) -> str:
    """What differs between replicates, the unit of the tests, and the exclusion rule."""
    reps = spec.replicates
    if spec.drawn_keys:
        what = "their seeds and seeded draws of " + ", ".join(spec.drawn_keys)
    else:
        what = "their noise seeds only"
    unit = unit_label(spec.analysis_unit, conds)  # type: ignore[arg-type]
    return (
        f"Design: {reps} replicate(s) per point, differing by {what}; unit of analysis of "
        f"every test: the {unit}. {sm.rule_text(spec)}"
    )


# --------------------------------------------------------------------------- figures
def _group_style(g: pd.DataFrame, by: str | None) -> dict:
    from scararepro.report.plots import variant_style

    if by == "saturation":
        return variant_style(str(g["saturation"].iloc[0]))
    if by == "controller":
        return variant_style(controller=str(g["controller"].iloc[0]))
    return {}


def _style_by(df: pd.DataFrame, labels: Sequence[str]) -> str | None:
    """Colour lines by saturation where it differs between the label groups, else by
    controller, else by position."""
    groups = df.groupby(list(labels), sort=True)
    if "saturation" in df and (groups["saturation"].nunique() <= 1).all():
        if df["saturation"].nunique() > 1:
            return "saturation"
    if "controller" in df and (groups["controller"].nunique() <= 1).all():
        if df["controller"].nunique() > 1:
            return "controller"
    return None


def _band_figure(
    df: pd.DataFrame, x: str, labels: Sequence[str], title: str,
    lost: np.ndarray | None = None,
):  # fmt: skip
    """Mean IAE of the kept trials and its 95 % bootstrap band against ``x``, one line per
    label group, in the registry colour of its saturation or controller; log axes where
    the values span :data:`LOG_SPAN` or more."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5, 3.8), layout="constrained")
    ax = fig.add_subplot()
    mask = np.zeros(len(df), bool) if lost is None else np.asarray(lost, bool)
    ok = df[(df["status"] == "ok").to_numpy() & ~mask]
    by = _style_by(df, labels)
    ys: list[float] = []
    for lab, g in ok.groupby(list(labels), sort=True):
        g = g[g[x].notna()]
        if g.empty:
            continue
        xs, m, lo, hi = [], [], [], []
        for xv, gg in g.groupby(x, sort=True):
            ci = bootstrap_mean_ci(gg[METRIC].to_numpy(float))
            xs.append(float(xv))  # type: ignore[arg-type]
            m.append(ci.mean)
            lo.append(ci.low if np.isfinite(ci.low) else ci.mean)
            hi.append(ci.high if np.isfinite(ci.high) else ci.mean)
        sty = _group_style(g, by)
        (line,) = ax.plot(xs, m, marker="o", ms=3, label=_label(lab), **sty)
        ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
        ys += m
    vals = df[x].dropna().to_numpy(float)
    if len(vals) and vals.min() > 0 and vals.max() / vals.min() >= LOG_SPAN:
        ax.set_xscale("log")
    pos = np.asarray([y for y in ys if np.isfinite(y) and y > 0])
    if pos.size and pos.max() / pos.min() >= LOG_SPAN:
        ax.set_yscale("log")
    unit = df["units"].dropna().iloc[0] if df["units"].notna().any() else ""
    ax.set_xlabel(axis_label(x))
    ax.set_ylabel(f"{METRIC} [{unit}\u00b7s]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    handles, labs = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labs, loc="outside lower center", ncols=min(3, len(labs)),
                   frameon=False)  # fmt: skip
    return fig


def _figure_html(fig, fig_dir: Path, fid: str, caption: str) -> str:
    from scararepro.report.figures import inline_svg, save_figure

    svg = save_figure(fig, fig_dir, fid)
    return (
        f'<figure class="sweep" id="{_e(fid)}">{inline_svg(svg, fid)}'
        f"<figcaption>{_e(caption)}</figcaption></figure>"
    )


# --------------------------------------------------------------------------- tables
def level_table(df: pd.DataFrame, spec: SweepSpec, lost: np.ndarray,
                keys: Sequence[str] | None = None) -> str:  # fmt: skip
    """The per-level table (the CLI's rows) as HTML, headed by what each row pools."""
    keys = list(keys) if keys is not None else sm.group_keys(spec, df)
    unit = df["units"].dropna().iloc[0] if df["units"].notna().any() else ""
    rows = [
        [_label(r.group), str(r.trials), str(r.kept), str(r.lost), str(r.diverged),
         str(r.errors), f"{_num(r.mean.mean)} [{_num(r.mean.low)}, {_num(r.mean.high)}]"
         if r.mean.n >= 2 else _num(r.mean.mean), _num(r.median)]
        for r in sm.summary_rows(df, spec, lost, keys)
    ]  # fmt: skip
    head = [" / ".join(keys), "trials", "kept", "lost", "of which diverged", "error",
            f"mean {METRIC} ({unit}\u00b7s) [{CI_TEXT}]", f"median {METRIC}"]  # fmt: skip
    others = [k for k in sm.group_keys(spec, df) if k not in keys and k != "variant"]
    also = f"; also pooled over {', '.join(others)}" if others else ""
    note = (
        f'<p class="note">{_e(METRIC)} of the {_e(sm.KEPT)}, per {_e(" / ".join(keys))}, '
        f"{_e(sm.pooled_over(spec, df) + also)}.</p>"
    )
    return note + _table(head, rows)


def lost_tests(
    df: pd.DataFrame, factor: str, lost: np.ndarray, keys: Sequence[str]
) -> list[tuple[str, str, str, CountTest]]:
    """Fisher's exact test of the lost-tracking counts of each pair of ``factor`` levels, at
    each value of each key in ``keys`` where some trial lost tracking (pooled over the other
    keys), and over the whole sweep. Rows ``(where, a, b, CountTest)``."""
    d = df.assign(__lost__=lost)
    levels = sorted(d[factor].dropna().unique(), key=str)
    if len(levels) < 2 or not d["__lost__"].any():
        return []
    cells: list[tuple[str, pd.DataFrame]] = [("whole sweep", d)]
    for k in keys:
        for v, g in d.groupby(k, sort=True):
            if g["__lost__"].any():
                cells.append((f"{k} = {v}", g))
    out = []
    for where, g in cells:
        for i, a in enumerate(levels):
            for b in levels[i + 1 :]:
                ga = g[(g[factor] == a) & (g["status"] != "error")]
                gb = g[(g[factor] == b) & (g["status"] != "error")]
                t = count_test(int(ga["__lost__"].sum()), len(ga), int(gb["__lost__"].sum()),
                               len(gb))  # fmt: skip
                out.append((where, str(a), str(b), t))
    return out


def lost_html(df: pd.DataFrame, factor: str, lost: np.ndarray, keys: Sequence[str]) -> str:
    rows = lost_tests(df, factor, lost, keys)
    if not rows:
        return ""
    adj = holm([t.p for *_, t in rows])
    body = [
        [where, f"{b} vs {a}", f"{t.lost_b}/{t.n_b}", f"{t.lost_a}/{t.n_a}",
         _p(t.p), _p(adj[i])]
        for i, (where, a, b, t) in enumerate(rows)
    ]  # fmt: skip
    others = ", ".join(keys) if keys else "nothing"
    return (
        "<h4>Lost tracking</h4>"
        f"<p>Lost tracking is a result in its own right: counts per {_e(factor)} at each "
        f"value where it occurred (pooled over the other keys: {_e(others)}) and Fisher's "
        f"exact test of each pair (unit: the trial, one draw of what the replicates vary), "
        f"Holm-corrected over the {len(rows)} tests.</p>"
        + _table(
            ["where", "pair (y vs x)", "lost y", "lost x", "p (Fisher)", "p (Fisher, Holm)"], body
        )  # fmt: skip
    )


# --------------------------------------------------------------------------- comparisons
def _ranges(values: Sequence[float], ok: Sequence[bool]) -> str:
    """Where ``ok`` holds, as text over the sorted values (``all``, ``none``, or a list)."""
    pairs = sorted(zip(values, ok, strict=True))
    good = [v for v, o in pairs if o]
    if not good:
        return "at none of its values"
    if len(good) == len(pairs):
        return f"at every value ({_num(pairs[0][0])} to {_num(pairs[-1][0])})"
    # contiguous runs of the sorted values
    runs, cur = [], []
    for v, o in pairs:
        if o:
            cur.append(v)
        elif cur:
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    txt = ", ".join(_num(r[0]) if len(r) == 1 else f"{_num(r[0])} to {_num(r[-1])}" for r in runs)
    return f"only at {txt} (of {_num(pairs[0][0])} to {_num(pairs[-1][0])})"


def similarity_sentence(
    c: UnitComparison, per: Sequence[tuple[str, Sequence[float], Sequence[bool]]]
) -> str:
    """The "similar accuracy" sentence of one pair, from the test across all units and the
    per-value decisions.

    ``c`` is a :class:`scararepro.core.conditions.UnitComparison` over the whole sweep;
    ``per`` holds, for each numeric condition key, its values and whether "no practical
    difference" holds at each. The sentence says "over the whole sweep" only when it holds
    across all units and at every value of every key; otherwise it names where it holds.
    """
    t = c.test
    nums = (
        f"relative difference {_pct(t.rel_mean)} [{_pct(t.rel_low)}, {_pct(t.rel_high)}], "
        f"median ratio {_num(c.median_ratio)}, TOST {_peq(t.p_tost)}, n = {c.n} "
        f"{'conditions' if c.unit == 'condition' else 'replicate pairs'}"
    )
    if c.n_excluded:
        nums += f" ({c.n_excluded} excluded: lost tracking or missing)"
    everywhere = all(all(oks) for _, _, oks in per)
    nowhere = not any(any(oks) for _, _, oks in per)
    where = "; ".join(f"over {k} it holds {_ranges(vals, oks)}" for k, vals, oks in per)
    if c.equivalent and everywhere:
        scope = "every kept condition" if c.n_excluded else "the whole sweep"
        head = f"similar accuracy holds over {scope} ({nums})"
        each = ", ".join(f"{k} ({_num(min(v))} to {_num(max(v))})" for k, v, _ in per)
        tail = f" and at every value of {each}" if per else ""
    elif c.equivalent:
        head = f"similar accuracy holds across the sweep's units ({nums}), but not at every value"
        tail = f": {where}"
    else:
        verdict = {"lower": "lower beyond the margin", "higher": "higher beyond the margin"}.get(
            c.decision, "inconclusive"
        )
        head = f"similar accuracy is not shown over the whole sweep ({verdict}; {nums})"
        if per and not nowhere:
            tail = f"; per value: {where}"
        else:
            tail = f", nor at any single value ({where})" if per else ""
    return f"{c.b} vs {c.a}: {head}{tail}"


def _conditions(df: pd.DataFrame, factor: str, swept: Sequence[str]) -> list[str]:
    own = {"saturation": "saturation.kind", "controller": "controller.kind"}.get(factor)
    # keys zipped with a dotted factor (controller.robust.sigma with controller.robust.kind)
    # are part of its levels, not conditions
    family = factor.rsplit(".", 1)[0] + "." if "." in factor else None
    conds = [
        k for k in swept
        if k != own and k != factor and not (family and k.startswith(family))
        and k in df.columns and df[k].nunique() > 1
    ]  # fmt: skip
    # compare within a variant only when variants are not themselves the levels (the paper
    # configs make each saturation, or each controller, its own base trial)
    if factor != "variant" and df.groupby("variant")[factor].nunique().max() > 1:
        if df["variant"].nunique() > 1:
            conds.insert(0, "variant")
    return conds


def _chatter_columns(df: pd.DataFrame) -> list[str]:
    """The per-joint chattering index columns (2 on the SR-800, n on a described arm)."""
    cols = [c for c in df.columns if re.fullmatch(r"chatter_pct_u\d+", str(c))]
    return sorted(cols, key=lambda c: int(c.rsplit("u", 1)[1]))


def _chattering(df: pd.DataFrame, swept: Sequence[str], spec: SweepSpec, lost: np.ndarray) -> str:
    """The saturations' chattering index per joint (docs/model.md 1, ``chatter_pct_u<i>``):
    the same paired comparisons at the study's unit as the IAE's, one Holm family per
    joint, with the same margin and decision rule. The paper's claim: sat chatters more."""
    conds = _conditions(df, "saturation", swept)
    kw = {"conditions": conds, "unit": spec.analysis_unit, "lost": np.asarray(lost, bool),
          "pair_on": ["seed"]}  # fmt: skip
    rows: list[list[str]] = []
    more: list[str] = []  # joints where sat chatters more than a smooth saturation
    fewer: list[str] = []
    label = ""
    for col in _chatter_columns(df):
        joint = col.rsplit("u", 1)[1]
        for c in compare_levels(df, "saturation", col, **kw):  # type: ignore[arg-type]
            t = c.test
            label = c.label
            rows.append([
                joint, f"{c.b} vs {c.a}", str(c.n),
                f"{_pct(t.rel_mean)} [{_pct(t.rel_low)}, {_pct(t.rel_high)}]",
                _num(c.median_ratio), _p(c.p_t_holm), c.decision,
            ])  # fmt: skip
            if "sat" in (c.a, c.b) and c.decision in ("lower", "higher"):
                sat_up = (c.decision == "higher") == (c.b == "sat")
                side = more if sat_up else fewer
                if joint not in side:
                    side.append(joint)
    if not rows:
        return ""
    head = ["joint", "pair (y vs x)", "n (units)", "rel. diff y/x\u22121 [95% t-CI]",
            "median ratio y/x", "p (t, Holm)", "decision"]  # fmt: skip
    said = (
        "sat's chattering index is higher than a smooth saturation's, beyond the margin, on "
        f"joint(s) {', '.join(more)}"
        if more else "sat's chattering index is nowhere higher than a smooth saturation's "
        "beyond the margin"
    )  # fmt: skip
    if fewer:
        said += f"; it is lower on joint(s) {', '.join(fewer)}"
    return (
        "<h4>Chattering comparison</h4>"
        '<p class="note">The chattering index per joint (100 P99|u_i \u2212 movavg(u_i)| / '
        "max|u_i| after the metrics' chatter_skip; docs/model.md 1) per saturation, compared "
        f"as the IAE is: unit the {_e(label)}, one Holm family of pairs per joint, decision "
        f"with the \u00b1{EQUIVALENCE_MARGIN:.0%} margin.</p>"
        + _table(head, rows)
        + f"<p>{_e(said)}. Paper claim: the chattering of sat is higher than that of the "
        "smooth saturations.</p>"
    )


def _comparison(
    df: pd.DataFrame, factor: str, swept: Sequence[str], title: str, claim: str,
    spec: SweepSpec | None = None, lost: np.ndarray | None = None,
) -> tuple[str, list[UnitComparison]]:  # fmt: skip
    """HTML of one comparison section and its comparisons at the study's unit."""
    spec = spec or SweepSpec()
    mask = np.zeros(len(df), bool) if lost is None else np.asarray(lost, bool)
    conds = _conditions(df, factor, swept)
    unit = spec.analysis_unit
    levels = sorted(df[factor].dropna().unique(), key=str)
    units = df["units"].dropna().iloc[0] if df["units"].notna().any() else ""
    kw = {"conditions": conds, "unit": unit, "lost": mask, "pair_on": ["seed"]}
    parts = [f"<h4>{_e(title)}</h4>"]
    parts.append(level_table(df, spec, mask, [factor]))
    comps = compare_levels(df, factor, METRIC, **kw) if len(levels) >= 2 else []  # type: ignore[arg-type]
    prow = []
    for c in comps:
        t = c.test
        prow.append([
            f"{c.b} vs {c.a}", c.label, str(c.n), str(c.n_excluded),
            f"{_pct(t.rel_mean)} [{_pct(t.rel_low)}, {_pct(t.rel_high)}]", _num(c.median_ratio),
            _num(t.d_z, 3), _p(c.p_t_holm), _p(c.p_wilcoxon_holm), _p(t.p_tost), c.decision,
        ])  # fmt: skip
    if comps:
        parts.append(
            _table(
                ["pair (y vs x)", "unit", "n (units)", "excluded", "rel. diff y/x\u22121 "
                 "[95% t-CI]", "median ratio y/x", "d_z", "p (t, Holm)", "p (W, Holm)",
                 f"p (TOST \u00b1{EQUIVALENCE_MARGIN:.0%})", "decision"],
                prow,
            )
        )  # fmt: skip
        ex = [e for c in comps for e in c.excluded]
        shown = "; ".join(f"{e.label}: {e.reason}" for e in ex[:12])
        more = f"; and {len(ex) - 12} more" if len(ex) > 12 else ""
        parts.append(
            f'<p class="note">Unit: the {_e(comps[0].label)}; '
            + (
                f"each unit is the mean of its {comps[0].replicates} or more replicates. "
                if unit == "condition"
                else "pairs matched on seed within each condition. "
            )  # fmt: skip
            + f"{len(comps)} pairwise comparisons form the Holm family. "
            + (f"Excluded units: {_e(shown + more)}." if ex else "No unit was excluded.")
            + "</p>"
        )

    sent = []
    if len(levels) < 2 or not comps:
        sent.append(f"No comparison: {factor} does not vary, or no complete pairs.")
    else:
        for c in comps:
            t = c.test
            beyond = (
                f"the difference is beyond noise (Holm {_peq(c.p_t_holm)}, n = {c.n})"
                if c.p_t_holm < ALPHA
                else f"the difference is not beyond noise (Holm {_peq(c.p_t_holm)}, n = {c.n})"
            )
            per: list[tuple[str, list[float], list[bool]]] = []
            for k in conds:
                if k == "variant" or not pd.api.types.is_numeric_dtype(df[k]):
                    continue
                vals, oks = [], []
                for v in sorted(df[k].dropna().unique()):
                    at = (df[k] == v).to_numpy()
                    kk = {**kw, "conditions": [x for x in conds if x != k], "lost": mask[at]}
                    sub = compare_pair(df[at], factor, c.a, c.b, METRIC, **kk)  # type: ignore[arg-type]
                    if sub.n >= 2:
                        vals.append(float(v))
                        oks.append(sub.decision == NO_PRACTICAL_DIFFERENCE)
                if vals:
                    per.append((k, vals, oks))
            s = similarity_sentence(c, per) + f"; {beyond}, d_z = {_num(t.d_z, 3)}."
            sent.append(s)
        sent.append(f"Paper claim: {claim}")
        n_min = min(c.n for c in comps)
        if n_min < MIN_UNITS:
            sent.append(
                f"Caution: {n_min} units ({comps[0].label}) in the smallest test, fewer than "
                f"the {MIN_UNITS} this report asks for; its interval is wide and the verdict "
                "weak."
            )
        n_rep = df.groupby(factor)["seed"].nunique().min() if len(df) else 0
        if n_rep < MIN_REPLICATES:
            sent.append(
                f"Caution: {n_rep} replicates per level, fewer than the {MIN_REPLICATES} this "
                "report asks for; the intervals are wide and the verdicts preliminary."
            )
    parts.append("".join(f"<p>{_e(s)}</p>" for s in sent))
    parts.append(lost_html(df, factor, mask, [k for k in conds if k != "variant"]))
    _ = units
    return "".join(parts), comps


def _controller_factor(df: pd.DataFrame) -> str:
    per = df.groupby("controller")["variant"].nunique()
    return "controller" if len(per) and per.max() == 1 else "variant"


# --------------------------------------------------------------------------- entry point
def _weight_drift(df: pd.DataFrame, labels: Sequence[str], swept: Sequence[str],
                  lost: np.ndarray) -> str:  # fmt: skip
    """Median largest weight norms per variant and fault level: does a bounded law drift less?"""
    keys = [*labels, *[k for k in swept if k.startswith("faults.") and k not in labels]]
    d = df.assign(__lost__=lost)
    rows = []
    for lab, g in d.groupby(keys, sort=False):  # the study's order
        ok = g[(g["status"] == "ok") & ~g["__lost__"]]
        rows.append([
            _label(lab), str(len(g)), str(int(g["__lost__"].sum())),
            _num(float(ok["w_norm_a_max"].median())) if len(ok) else "",
            _num(float(ok["w_norm_b_max"].median())) if len(ok) else "",
        ])  # fmt: skip
    head = [" / ".join(keys), "trials", "lost", "median max ||W_a||", "median max ||W_B||"]
    return (
        "<h4>Weight drift</h4><p>The paper argues that the bounded sin(atan) keeps the neural "
        "weights from drifting under communication faults. Largest norms of the observer's "
        "weights over each kept trial, median over replicates; trials that lost tracking are "
        "counted, not included.</p>" + _table(head, rows)
    )


def render(runs_dir: Path, fig_dir: Path) -> str:
    """The Sweeps section of the report as an escaped HTML fragment (figures inline)."""
    import matplotlib

    from scararepro.report.figures import RC

    sweeps = find_sweeps(runs_dir)
    if not sweeps:
        return (
            f"<p>No sweep results under {_e(runs_dir)} (run <code>scararepro sweep</code> or "
            "<code>make studies</code>).</p>"
        )
    fig_dir = Path(fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    out = [f"<p>{_e(RULE)}</p>"]
    with matplotlib.rc_context(RC):  # type: ignore[arg-type]
        for d, man, df in sweeps:
            name = str(man.get("experiment", d.name))
            if ((man.get("sweep") or {}).get("spec") or {}).get("design"):
                out.append(
                    f"<h3>{_e(name)}</h3><p>A design over the paper's unknowns: its analysis "
                    'is the section <a href="#unknowns">Where each verdict holds</a>.</p>'
                )
                continue
            sid = f"sweep-{_slug(name)}"
            swept = _swept(man, df)
            spec = sweep_spec(man, df)
            lost = sm.lost_mask(df, spec)
            counts = df["status"].value_counts()
            out.append(f'<h3 id="{_e(sid)}">{_e(name)}</h3>')
            if man.get("description"):
                out.append(f"<p>{_e(man['description'])}</p>")
            if man.get("overrides"):
                sets = ", ".join(f"--set {o}" for o in man["overrides"])
                out.append(
                    f'<p class="banner" role="note"><strong>Modified study: {_e(name)} was run '
                    f"with {_e(sets)}; its tables, figures and verdicts describe that "
                    "scenario.</strong></p>"
                )
            out.append(
                f"<p>{len(df)} trials: ok {int(counts.get('ok', 0))}, diverged "
                f"{int(counts.get('diverged', 0))}, error {int(counts.get('error', 0))}; "
                f"lost tracking {int(lost.sum())}"
                f"{'' if man.get('complete') else ' (incomplete: the sweep was interrupted)'}"
                f". Swept: {_e(', '.join(swept) or 'nothing (replicates only)')}.</p>"
            )
            cases = "notes" in swept  # a zipped `notes` axis: labelled cases, not a grid
            conds = [k for k in sm.group_keys(spec, df) if k != "variant"]
            out.append(f'<p class="note">{_e(design_text(spec, df, conds))}</p>')
            labels = ["variant", "notes"] if cases else _label_cols(df, swept)
            if cases:
                out.append(
                    '<p class="note">Labelled cases (a zipped <code>notes</code> axis): one row '
                    "per case; the keys each case sets are in the study file. "
                    + (
                        'Its analysis is in the <a href="#hardware-study">Table 2 section</a>.'
                        if name == HARDWARE_STUDY
                        else ""
                    )
                    + "</p>"
                )
                out.append(level_table(df, spec, lost, ["variant", "notes"]))
            else:
                out.append(level_table(df, spec, lost))
            numeric = _numeric(df, swept)
            # an axis to draw along has a value in every trial; a zipped `notes` axis names
            # labelled cases (the hardware study), whose keys are not axes
            axes = [k for k in numeric if k not in ADAPTATION_GAINS and df[k].notna().all()]
            if "notes" in swept:
                axes = []
            pooled = sm.pooled_over(spec, df)
            for i, x in enumerate(axes[:MAX_FIGURES]):
                others = [k for k in conds if k != x]
                fig = _band_figure(df, x, labels, f"{name}: {METRIC} vs {x}", lost)
                what = f"{pooled}" + (
                    f", and pooled over {', '.join(others)} (per-level values in the table)"
                    if others else ""
                )  # fmt: skip
                out.append(_figure_html(
                    fig, fig_dir, f"{sid}-{i + 1}",
                    f"{name}: mean {METRIC} of the {sm.KEPT} against {x}, per "
                    f"{' / '.join(labels)}; {what}. Band: the {CI_TEXT}, which stays within "
                    f"the samples' range (IAE >= 0). Colours and line styles are the "
                    f"variants' in every figure.",
                ))  # fmt: skip
            if cases:
                continue  # pooling over unlike plants would compare nothing
            if df["saturation"].nunique() > 1:
                html_s, _ = _comparison(
                    df, "saturation", swept, "Saturation comparison",
                    "tanh and sin(atan) give similar errors; sat gives the largest.", spec, lost,
                )  # fmt: skip
                out.append(html_s)
            if df["saturation"].nunique() > 1 and _chatter_columns(df):
                out.append(_chattering(df, swept, spec, lost))
            if df["controller"].nunique() > 1:
                html_c, _ = _comparison(
                    df, _controller_factor(df), swept, "Controller comparison",
                    "highest error with the nonadaptive SMC, lowest with GRNN-SMC, MLP between.",
                    spec, lost,
                )  # fmt: skip
                out.append(html_c)
            robust = "controller.robust.kind"
            if robust in df and df[robust].nunique() > 1:
                html_r, _ = _comparison(
                    df, robust, swept, "Robust adaptation comparison",
                    "the bounded sin(atan) laws (29)-(30) keep the weights bounded without a "
                    "robust modification (kind none).", spec, lost,
                )  # fmt: skip
                out.append(html_r)
            drift_keys = any(k.startswith(("faults.", "controller.robust.")) for k in swept)
            if "w_norm_a_max" in df and drift_keys:
                out.append(_weight_drift(df, labels, swept, lost))
            gains = [k for k in ADAPTATION_GAINS if k in numeric]
            for j, x in enumerate(gains):
                fig = _band_figure(df, x, labels, f"{name}: sensitivity of {METRIC} to {x}", lost)
                others = [k for k in conds if k != x]
                out.append(_figure_html(
                    fig, fig_dir, f"{sid}-gain{j + 1}",
                    f"{name}: sensitivity of {METRIC} to the adaptation gain {x} (mean of the "
                    f"{sm.KEPT}; band: the {CI_TEXT}), per variant; {pooled}"
                    + (f", and pooled over {', '.join(others)}" if others else "") + ".",
                ))  # fmt: skip
    return "\n".join(out)
