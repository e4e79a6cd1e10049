"""Tables, figures and a jinja2 template -> ``index.html`` and ``report.pdf``.

:func:`build_report` reads a results folder (layout of :mod:`scararepro.results.storage`), draws
Figures 2 and 4-13 (:mod:`scararepro.report.plots`), writes Tables 1-2, judges the paper's
claims and audits the printed paper (:mod:`scararepro.report.claims`). Output under ``OUT``::

    index.html               self-contained: inline SVG figures and CSS, nothing fetched
    report.pdf               the same content, rendered by WeasyPrint
    figures/figNN.{svg,png,pdf}
    tables/tableN.{csv,md,tex}
    report-manifest.json     every file above with its SHA-256, written last

A build first removes what an earlier build left (its HTML, PDF, figures, tables and
manifest), so the folder holds only this build's files; ``check_report`` verifies that
against the manifest.

Figure files are byte-deterministic (fixed SVG hash salt, no dates in the metadata) and
the HTML holds no timestamp, so two builds from the same results are identical.
matplotlib and WeasyPrint are imported inside the functions that need them, never by
``scararepro run``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from markupsafe import Markup

from scararepro import __version__
from scararepro.report import claims, registry
from scararepro.report.check import (
    FIGURES,
    HTML,
    MANIFEST,
    PDF,
    clean_report_dir,
    manifest_bytes,
)
from scararepro.report.figures import RC, FigureOut, inline_svg, save_figure, write_bytes
from scararepro.report.inputs import PAPER_SCENARIO, ClaimInputs, Run, Study
from scararepro.report.reference import load_reference, reference_row, source_text
from scararepro.report.stored import (
    ExperimentData,
    TrialData,
    find_sweeps,
    load_experiment_results,
    load_experiments,
)
from scararepro.results.paper_scenario import paper_scenario
from scararepro.sweeps.summaries import study_spec

#: Significant digits of the numbers shown in HTML, Markdown and LaTeX (CSV keeps all).
SIG_DIGITS = 6
#: Digits enough to show every printed paper value unchanged (the paper prints <= 8).
PAPER_DIGITS = 10


class PdfUnavailable(Exception):
    """WeasyPrint cannot be imported; the HTML report was written, the PDF was not."""


@dataclass(frozen=True)
class PaperExperiment:
    """How one of the paper's experiments maps onto figures and a table."""

    name: str
    title: str
    table: str
    figures: tuple[str, str, str, str, str]  # tip path, joints, error norm, control, hist
    control_trial: str  # trial drawn in the control-action figure
    config: str

    @property
    def table_number(self) -> str:
        return self.table.removeprefix("table")


PAPER_EXPERIMENTS = (
    PaperExperiment(
        "exp1-controllers",
        "Experiment 1: non-adaptive SMC, GRNN-SMC and MLP-SMC, all with sin(atan)",
        "table1",
        ("fig04", "fig05", "fig06", "fig07", "fig08"),
        "grnn_smc",
        "configs/paper/exp1-controllers.yaml",
    ),
    PaperExperiment(
        "exp2-saturations",
        "Experiment 2: GRNN-SMC with sat, tanh and sin(atan)",
        "table2",
        ("fig09", "fig10", "fig11", "fig12", "fig13"),
        "sin_atan",
        "configs/paper/exp2-saturations.yaml",
    ),
)


# ----------------------------------------------------------------------------- reading
def load_results(runs_dir: Path) -> tuple[dict[str, ExperimentData], list[ExperimentData]]:
    """The paper experiments found (by name, with series) and the other experiments."""
    return load_experiments(runs_dir, {p.name for p in PAPER_EXPERIMENTS})


# ----------------------------------------------------------------------------- formatting
def fmt_num(x: Any, digits: int = SIG_DIGITS) -> str:
    """A number with ``digits`` significant digits; '' for None, 'nan' for NaN.

    >>> fmt_num(424.76101234), fmt_num(None), fmt_num(3)
    ('424.761', '', '3')
    """
    if x is None:
        return ""
    if isinstance(x, bool) or not isinstance(x, int | float):
        return str(x)
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    return f"{x:.{digits}g}"


def fmt_value(x: Any) -> str:
    """A provenance value as a reader should see it: '—' if missing, 'yes'/'no' for booleans.

    >>> fmt_value(None), fmt_value(True), fmt_value(False), fmt_value([]), fmt_value("abc")
    ('—', 'yes', 'no', '—', 'abc')
    """
    if x is None or x == "" or x == [] or x == {}:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, list | tuple):
        return ", ".join(fmt_value(v) for v in x)
    return str(x)


def plain_math(s: str) -> str:
    """Inline TeX of a quoted claim as plain text (the paper's ``$\\text{tanh}(\\cdot)$``).

    >>> plain_math(r"an alternative of $\\text{tanh}(\\cdot)$ or $\\text{sat}(\\cdot)$")
    'an alternative of tanh(·) or sat(·)'
    """

    def text(m: re.Match) -> str:
        t = re.sub(r"\\text\{([^}]*)\}", r"\1", m.group(1)).replace(r"\cdot", "·")
        return t.replace("\\", "")

    return re.sub(r"\$([^$]+)\$", text, s)


def csv_num(x: Any) -> str:
    """A number written so that it parses back to the identical float."""
    if x is None:
        return ""
    if isinstance(x, float):
        return repr(x)
    return str(x)


_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
        "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
        "^": r"\textasciicircum{}", "<": r"\textless{}", ">": r"\textgreater{}"}  # fmt: skip


def tex_escape(s: str) -> str:
    r"""Escape LaTeX specials.

    >>> tex_escape("a_b & 5%")
    'a\\_b \\& 5\\%'
    """
    return "".join(_TEX.get(c, c) for c in s)


def md_escape(s: str) -> str:
    """Escape Markdown table specials (``| \\ * _``) and HTML (``< > &``)."""
    s = s.replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*").replace("_", "\\_")
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


# ----------------------------------------------------------------------------- tables
#: (key, header) of Tables 1 and 2, in order; numbers from metrics.json and the paper.
TABLE_COLUMNS = (
    ("trial", "trial"),
    ("source", "source"),
    ("status", "status"),
    ("controller", "controller"),
    ("saturation", "saturation"),
    ("units", "error units"),
    ("T", "T [s]"),
    ("Ts", "Ts [s]"),
    ("IAE", "IAE (ours)"),
    ("paper_IAE", "IAE (paper)"),
    ("IAE_ratio", "IAE / ref (ours)"),
    ("paper_IAE_ratio", "IAE / ref (paper)"),
    ("ITAE", "ITAE (ours)"),
    ("paper_ITAE", "ITAE (paper)"),
    ("ITAE_ratio", "ITAE / ref (ours)"),
    ("paper_ITAE_ratio", "ITAE / ref (paper)"),
    ("ITAE_over_IAE", "ITAE / IAE (ours)"),
    ("paper_ITAE_over_IAE", "ITAE / IAE (paper)"),
)
_TEXT_COLUMNS = {"trial", "source", "status", "controller", "saturation", "units"}
#: Columns holding the paper's printed values, shown with every digit printed.
_PRINTED_COLUMNS = {"paper_IAE", "paper_ITAE"}
#: Columns that, when one value holds for every row that ran, move from the shown table
#: (HTML, Markdown, LaTeX) to its caption; the CSV keeps every column.
_CAPTION_WHEN_CONSTANT = ("source", "controller", "saturation", "units", "T", "Ts")


@dataclass
class TableData:
    """A paper table beside ours: ``rows`` are dicts keyed by :data:`TABLE_COLUMNS`."""

    key: str
    title: str
    reference_row: str
    rows: list[dict[str, Any]]
    caption: str = ""

    def constant(self) -> dict[str, Any]:
        """The :data:`_CAPTION_WHEN_CONSTANT` columns with one value in every row that has
        one (a "not run" row has none), by key."""
        out = {}
        for k in _CAPTION_WHEN_CONSTANT:
            vals = {row.get(k) for row in self.rows} - {None, ""}
            if len(vals) == 1:
                out[k] = vals.pop()
        return out

    def columns(self) -> list[tuple[str, str]]:
        """``(key, header)`` of the shown table: :data:`TABLE_COLUMNS` less the constant ones."""
        const = self.constant()
        return [(k, h) for k, h in TABLE_COLUMNS if k not in const]

    def constant_text(self) -> str:
        """Caption sentence naming the columns moved out of the shown table, or ''."""
        const = self.constant()
        if not const:
            return ""
        heads = dict(TABLE_COLUMNS)
        parts = [f"{heads[k]} {fmt_num(v) if not isinstance(v, str) else v}"
                 for k, v in const.items()]  # fmt: skip
        return f"The same in every row (columns of the CSV): {', '.join(parts)}."

    def headers(self) -> list[str]:
        return [h for _, h in self.columns()]

    def numeric(self) -> list[bool]:
        """Whether each shown column holds numbers (right-aligned)."""
        return [k not in _TEXT_COLUMNS for k, _ in self.columns()]

    def cells(self, row: dict[str, Any]) -> list[str]:
        """Display text of a row: paper values as printed, ours to SIG_DIGITS digits."""
        out = []
        for k, _ in self.columns():
            v = row.get(k)
            if k in _TEXT_COLUMNS:
                out.append("" if v is None else str(v))
            else:
                out.append(fmt_num(v, PAPER_DIGITS if k in _PRINTED_COLUMNS else SIG_DIGITS))
        return out

    def to_csv(self) -> str:
        lines = [",".join(k for k, _ in TABLE_COLUMNS)]
        for r in self.rows:
            vals = []
            for k, _ in TABLE_COLUMNS:
                v = csv_num(r.get(k)) if k not in _TEXT_COLUMNS else str(r.get(k, ""))
                if any(c in v for c in ',"\n\r'):
                    v = '"' + v.replace('"', '""') + '"'
                vals.append(v)
            lines.append(",".join(vals))
        return "\n".join(lines) + "\n"

    def to_markdown(self) -> str:
        out = [f"**{md_escape(self.title)}**", "", md_escape(self.caption), ""]
        out.append("| " + " | ".join(md_escape(h) for h in self.headers()) + " |")
        out.append("|" + "|".join("---" if k in _TEXT_COLUMNS else "--:" for k, _ in self.columns())
                   + "|")  # fmt: skip
        for r in self.rows:
            out.append("| " + " | ".join(md_escape(c) for c in self.cells(r)) + " |")
        return "\n".join(out) + "\n"

    def to_latex(self) -> str:
        spec = "".join("l" if k in _TEXT_COLUMNS else "r" for k, _ in self.columns())
        out = [
            "% generated by scararepro report; requires \\usepackage{booktabs}",
            "\\begin{table}[ht]",
            "\\centering\\scriptsize",
            f"\\caption{{{tex_escape(self.title)}. {tex_escape(self.caption)}}}",
            f"\\label{{tab:{self.key}}}",
            f"\\begin{{tabular}}{{{spec}}}",
            "\\toprule",
            " & ".join(tex_escape(h) for h in self.headers()) + " \\\\",
            "\\midrule",
        ]
        for r in self.rows:
            out.append(" & ".join(tex_escape(c) for c in self.cells(r)) + " \\\\")
        out += ["\\bottomrule", "\\end{tabular}", "\\end{table}"]
        return "\n".join(out) + "\n"


def status_text(m: Mapping[str, Any] | None) -> str:
    """``ok``, ``diverged at 1.23 s`` or ``not run``."""
    if m is None:
        return "not run"
    if m.get("status") == "ok":
        return "ok"
    at = m.get("diverged_at")
    return "diverged" + (f" at {at:g} s" if isinstance(at, int | float) else "")


def build_table(spec: PaperExperiment, exp: ExperimentData, ref: Mapping[str, Any]) -> TableData:
    """Our IAE/ITAE beside the paper's, with unit-free ratios to the reference row.

    Rows: the paper's rows in print order (``not run`` when we have no such trial), then
    any other trial of the experiment. Ratios are left empty for rows (or a reference row)
    that did not finish (status not ok): a truncated integral is not comparable.
    """
    key = claims.RATIO_REFERENCE[spec.table]
    printed = ref[spec.table]
    names = list(printed) + [t.name for t in exp.trials if t.name not in printed]
    ours = exp.metrics
    ok = {n: m for n, m in ours.items() if m.get("status") == "ok"}
    r_iae = claims.ratios({n: m["IAE"] for n, m in ok.items()}, key)
    r_itae = claims.ratios({n: m["ITAE"] for n, m in ok.items()}, key)
    p_iae = claims.ratios({n: float(v["IAE"]) for n, v in printed.items()}, key)
    p_itae = claims.ratios({n: float(v["ITAE"]) for n, v in printed.items()}, key)
    rows = []
    for n in names:
        m = ours.get(n)
        p = reference_row(ref, spec.table, n)
        row: dict[str, Any] = {"trial": n, "status": status_text(m)}
        if m is not None:
            row.update(
                source=m.get("source", "sim"), controller=m.get("controller", ""),
                saturation=m.get("saturation", ""), units=m.get("units", ""),
                T=m.get("T"), Ts=m.get("Ts"), IAE=m["IAE"], ITAE=m["ITAE"],
                ITAE_over_IAE=m.get("ITAE_over_IAE"),
            )  # fmt: skip
        if p is not None:
            row.update(paper_IAE=p["IAE"], paper_ITAE=p["ITAE"],
                       paper_ITAE_over_IAE=p["ITAE"] / p["IAE"])  # fmt: skip
        row["IAE_ratio"] = r_iae.get(n)
        row["ITAE_ratio"] = r_itae.get(n)
        row["paper_IAE_ratio"] = p_iae.get(n)
        row["paper_ITAE_ratio"] = p_itae.get(n)
        rows.append(row)
    units = sorted({str(m.get("units")) for m in ours.values()})
    t_vals = sorted({fmt_num(m.get("T")) for m in ours.values()})
    ts_vals = sorted({fmt_num(m.get("Ts")) for m in ours.values()})
    caption = (
        f"Ours: experiment {spec.name}, errors in {', '.join(units)}, T = {', '.join(t_vals)} s, "
        f"Ts = {', '.join(ts_vals)} s; IAE in [unit s], ITAE in [unit s^2] (eq. 48). "
        f"Paper: printed values (units, T and Ts not given). Ratios are to the {key} row "
        f"(unit-free, so comparable with the paper's). Numbers to {SIG_DIGITS} significant "
        "digits; the CSV holds them in full."
    )
    tab = TableData(spec.table, f"Table {spec.table_number}: {spec.title}", key, rows, caption)
    if tab.constant_text():
        tab.caption = f"{caption} {tab.constant_text()}"
    return tab


def joint_count(exp: ExperimentData) -> int:
    """The number of joints of ``exp``'s trials (``max_abs_e<i>`` in their metrics; 2 on the
    SR-800)."""
    n = 2
    for t in exp.trials:
        while f"max_abs_e{n + 1}" in t.metrics:
            n += 1
    return n


def metrics_table(exp: ExperimentData) -> tuple[list[str], list[list[str]]]:
    """Headers and cells of the metrics table of a non-paper experiment: one ``max|e_i|``
    and one chattering column per joint (n columns on an n-joint arm)."""
    n = joint_count(exp)
    joints = range(1, n + 1)
    heads = ["trial", "source", "status", "controller", "saturation", "units", "T [s]",
             "IAE", "ITAE", *(f"max|e{i}|" for i in joints),
             *(f"chatter u{i} %" for i in joints)]  # fmt: skip
    keys = ["controller", "saturation", "units", "T", "IAE", "ITAE",
            *(f"max_abs_e{i}" for i in joints), *(f"chatter_pct_u{i}" for i in joints)]  # fmt: skip
    rows = []
    for t in exp.trials:
        rows.append([t.name, t.source, status_text(t.metrics)]
                    + [_metric_cell(k, t.metrics.get(k)) for k in keys])  # fmt: skip
    return heads, rows


def _metric_cell(key: str, v: Any) -> str:
    """A metrics-table cell: ``n/a`` for a number not stored or not finite (a chattering
    window of one sample, docs/model.md "Metrics").

    >>> _metric_cell("chatter_pct_u1", None), _metric_cell("IAE", 2.5), _metric_cell("units", "deg")
    ('n/a', '2.5', 'deg')
    """
    if key in ("controller", "saturation", "units"):
        return fmt_num(v)
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return fmt_num(v)


# ----------------------------------------------------------------------------- figures
def _variants(exp: ExperimentData):
    from scararepro.report.plots import Variant

    out = []
    for t in exp.trials:
        assert t.series is not None
        series = t.series
        for i in (1, 2):  # a log without an observer stores NaN compensation
            c = f"delta_hat{i}"
            if c in series and not series[c].notna().any():
                series = series.drop(columns=c)
        out.append(Variant(t.name, series, t.units, t.status, t.metrics.get("diverged_at"),
                           t.source, t.metrics.get("saturation"),
                           t.metrics.get("controller")))  # fmt: skip
    return out


def control_trial(spec: PaperExperiment, exp: ExperimentData) -> TrialData | None:
    """The trial drawn in the control figure: the spec's, else the first GRNN, else the first."""
    t = exp.trial(spec.control_trial)
    if t is None:
        t = next((x for x in exp.trials if x.metrics.get("controller") == "grnn"), None)
    return t or (exp.trials[0] if exp.trials else None)


def hist_tail_text(variants) -> str:
    """Caption text of the histograms: the x-range rule and the samples left out per panel."""
    from scararepro.report import plots

    lo, hi = plots.HIST_PERCENTILES
    k = plots.HIST_FENCE_IQR
    tails = "; ".join(
        f"{trial} {e}: {r.below} below, {r.above} above"
        for trial, e, r in plots.hist_tails(variants)
    )
    n = sorted({r.n for _, _, r in plots.hist_tails(variants)})
    return (
        f"Each panel's x-range is the {lo:g}\u2013{hi:g} % percentile range of its samples, "
        f"narrowed "
        f"to the quartiles \u2213 {k:g} IQR (Tukey's far-out fences), so the initial transient "
        f"does not squeeze the distribution into a few bins; samples outside it are not drawn "
        f"({tails}; of {', '.join(map(str, n))} samples per panel)."
    )


def difference_base(spec: PaperExperiment, exp: ExperimentData) -> str | None:
    """The trial the difference panels of Figs. 4-6 and 9-11 subtract: the table's ratio
    reference (:data:`scararepro.report.claims.RATIO_REFERENCE`), when it ran to the end and
    another trial is there to compare; else None (no difference panels)."""
    key = claims.RATIO_REFERENCE[spec.table]
    t = exp.trial(key)
    if t is None or t.status != "ok" or len(exp.trials) < 2:
        return None
    return key


def experiment_figures(
    spec: PaperExperiment, exp: ExperimentData, fig_dir: Path
) -> list[FigureOut]:
    """Draw and save the five figures of one paper experiment."""
    from scararepro.report import plots

    variants = _variants(exp)
    if not variants:
        return []
    all_src = [f"{exp.name}/{v.trial}" for v in variants]
    units = sorted({v.units for v in variants})
    u = ", ".join(units)
    ctl = control_trial(spec, exp)
    assert ctl is not None
    ctl_v = next(v for v in variants if v.trial == ctl.name)
    f_path, f_joint, f_norm, f_ctl, f_hist = spec.figures
    deci = (f"Lines drawn with at most {plots.MAX_POINTS} points per series "
            "(minimum and maximum of each bucket of samples).")  # fmt: skip
    base = difference_base(spec, exp)
    if base is None:
        d_path = d_joint = d_norm = ""
    else:
        others = "each other variant"
        rng = (f"Difference panels: y-range the {plots.DIFF_PERCENTILES[0]:g}\u2013"
               f"{plots.DIFF_PERCENTILES[1]:g} % percentiles of their samples.")  # fmt: skip
        d_path = (f" Lower panel: {others}'s tip distance from the reference point at the same "
                  f"time [mm] minus {base}'s (the ratio reference of Table "
                  f"{spec.table_number}); below zero is nearer the reference. {rng}")  # fmt: skip
        d_joint = (f" Lower panels: {others}'s q1 and q2 minus {base}'s [{u}] (equal to the "
                   f"error difference, the reference being the same). {rng}")  # fmt: skip
        d_norm = (f" Middle: {others}'s ||e|| minus {base}'s [{u}]. Bottom: its running IAE "
                  f"ratio IAE(t) / IAE(t) of {base} [-], IAE(t) the integral of eq. (48) up "
                  f"to t, drawn once {base}'s IAE(t) exceeds "
                  f"{plots.RATIO_START_FRACTION:g} of its final value; its value at the end "
                  f"is the IAE ratio of Table {spec.table_number}. {rng}")  # fmt: skip
    items = [
        (f_path, "Tip path", plots.fig_tip_path(variants, against=base),
         "Cartesian tip path (x, y) [m] followed with each variant (solid) and the "
         "reference path (dashed), from forward kinematics of the joint angles." + d_path,
         all_src),
        (f_joint, "Joint tracking", plots.fig_joint_tracking(variants, against=base),
         f"Joint angles q1 (top) and q2 (bottom) [{u}] of each variant (solid) and the "
         f"reference (dashed) against time. {deci}" + d_joint, all_src),
        (f_norm, "Error norm", plots.fig_error_norm(variants, against=base),
         f"Error norm ||e|| = sqrt(e1^2 + e2^2) [{u}] against time for each variant. {deci}"
         + d_norm, all_src),
        (f_ctl, "Control actions", plots.fig_control(ctl_v),
         f"Control actions u1 (top) and u2 (bottom) and the neural compensation delta_hat "
         f"(eq. 19) of trial {ctl.name} ({ctl.metrics.get('controller', '?')} + "
         f"{ctl.metrics.get('saturation', '?')}). {deci}", [f"{exp.name}/{ctl.name}"]),
        (f_hist, "Error distributions", plots.fig_error_hist(variants),
         f"Histograms of e1 (left) and e2 (right) [{u}] over all samples, one row per "
         f"variant ({plots.HIST_BINS} bins). {hist_tail_text(variants)}", all_src),
    ]  # fmt: skip
    out = []
    for fid, title, fig, caption, src in items:
        svg = save_figure(fig, fig_dir, fid)
        out.append(FigureOut(fid, int(fid[3:]), title, caption, src, inline_svg(svg, fid)))
    return out


def arm_figures(exp: ExperimentData, fig_dir: Path, first: int) -> list[FigureOut]:
    """Joint tracking (one panel per joint) and the error norm of an n-joint experiment
    (a ``robot:`` arm), numbered from ``first``; ``exp`` must carry its series."""
    from scararepro.report import plots

    variants = _variants(exp)
    if not variants:
        return []
    n = joint_count(exp)
    src = [f"{exp.name}/{v.trial}" for v in variants]
    u = ", ".join(sorted({v.units for v in variants}))
    items = [
        ("Joint tracking", plots.fig_joint_tracking(variants, joints=n),
         f"Joint angles q1 (top) to q{n} (bottom) [{u}] of each trial (solid) and the "
         "reference (dashed) against time."),
        ("Error norm", plots.fig_error_norm(variants, joints=n),
         f"Error norm ||e|| = sqrt(e1^2 + ... + e{n}^2) [{u}] against time for each trial."),
    ]  # fmt: skip
    out = []
    for k, (title, fig, caption) in enumerate(items):
        fid = f"fig{first + k:02d}"
        svg = save_figure(fig, fig_dir, fid)
        out.append(FigureOut(fid, first + k, f"{exp.name}: {title}", caption, src,
                             inline_svg(svg, fid)))  # fmt: skip
    return out


def saturation_figure(fig_dir: Path) -> FigureOut:
    """Fig. 2 from the saturation registry."""
    from scararepro.core.saturation import DESCRIPTIONS, SATURATIONS
    from scararepro.report import plots

    fig = plots.fig_saturations(SATURATIONS)
    svg = save_figure(fig, fig_dir, "fig02")
    desc = "; ".join(f"{k}: {DESCRIPTIONS.get(k) or k}" for k in SATURATIONS)
    return FigureOut(
        "fig02", 2, "Saturation functions",
        f"The saturation functions of the control law (eq. 12) on [-{plots.SAT_X_RANGE:g}, "
        f"{plots.SAT_X_RANGE:g}], from the registry scararepro.core.saturation.SATURATIONS "
        f"({desc}). No trial data.",
        [], inline_svg(svg, "fig02"),
    )  # fmt: skip


def log_twins(exp: ExperimentData) -> list[tuple[TrialData, TrialData]]:
    """``(logged trial, simulation twin)`` pairs of ``exp``: each log trial with the first
    simulated trial (in the experiment's order) of the same controller and saturation."""
    sims = [t for t in exp.trials if t.source == "sim"]
    out = []
    for t in exp.trials:
        if t.source != "log":
            continue
        key = (t.metrics.get("controller"), t.metrics.get("saturation"))
        twin = next((s for s in sims if (s.metrics.get("controller"),
                                         s.metrics.get("saturation")) == key), None)  # fmt: skip
        if twin is not None:
            out.append((t, twin))
    return out


def log_twin_figures(exp: ExperimentData, fig_dir: Path, first: int) -> list[FigureOut]:
    """One figure per :func:`log_twins` pair of ``exp`` (with series), numbered from ``first``:
    q, e and u of the log over its twin, and their differences."""
    from scararepro.report import plots

    variants = {v.trial: v for v in _variants(exp)}
    out = []
    for k, (log, twin) in enumerate(log_twins(exp)):
        lv, sv = variants[log.name], variants[twin.name]
        fig = plots.fig_log_vs_sim(lv, sv)
        fid = f"fig{first + k:02d}"
        svg = save_figure(fig, fig_dir, fid)
        caption = (
            f"Logged trial {log.name} (black, dashed) over its simulation twin {twin.name} "
            f"(solid; the first simulated trial with the same controller and saturation, "
            f"{twin.metrics.get('controller', '?')} + {twin.metrics.get('saturation', '?')}): "
            f"joint angles q, errors e [{lv.units}] and control actions u [{plots.U_UNIT}], "
            "joint 1 left, joint 2 right, each with the difference log - twin below it (the "
            "twin interpolated linearly onto the log's sample times, over the time both "
            f"cover). IAE: log {fmt_num(log.metrics.get('IAE'))}, twin "
            f"{fmt_num(twin.metrics.get('IAE'))} [{lv.units}·s]."
        )
        out.append(FigureOut(fid, first + k, f"{exp.name}: {log.name} against {twin.name}",
                             caption, [f"{exp.name}/{log.name}", f"{exp.name}/{twin.name}"],
                             inline_svg(svg, fid)))  # fmt: skip
    return out


# ----------------------------------------------------------------------------- docs
#: Where the report writes its copy of the packaged ``docs/model.md`` (relative to out_dir).
MODEL_DOC = "docs/model.md"


def model_doc_text() -> str | None:
    """The packaged ``docs/model.md`` (``scararepro/data/docs``), or None if unreadable."""
    from scararepro.packaged import doc_text

    try:
        return doc_text("model.md")
    except (OSError, UnicodeDecodeError):
        return None


def _md() -> Any:
    """The markdown renderer of quoted docs: CommonMark + tables, raw HTML escaped; every
    table in its own horizontal scroll box (``div.wide``), as the report's own tables are,
    so that a wide table never makes the page scroll sideways (renderer rules on the
    ``table_open`` / ``table_close`` tokens, not a rewrite of the HTML).

    >>> _md().render("| a |\\n|---|\\n| 1 |\\n").splitlines()[:2]
    ['<div class="wide"><table>', '<thead>']
    """
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": False}).enable("table")

    def table_open(renderer, tokens, idx, options, env) -> str:
        return '<div class="wide">' + renderer.renderToken(tokens, idx, options, env)

    def table_close(renderer, tokens, idx, options, env) -> str:
        return renderer.renderToken(tokens, idx, options, env).rstrip("\n") + "</div>\n"

    md.add_render_rule("table_open", table_open)
    md.add_render_rule("table_close", table_close)
    return md


def _opening(md: Any, body: str) -> str:
    """The markdown of a section's opening: every block up to its first paragraph (a formula
    before it stays), plus the block that paragraph introduces when it ends with a colon.

    Blocks are found with the parser's own block map, so code and tables stay whole.
    """
    lines = body.splitlines()
    blocks = [t for t in md.parse(body) if t.level == 0 and t.map and t.nesting >= 0]
    for i, tok in enumerate(blocks):
        if tok.type != "paragraph_open":
            continue
        stop = tok.map[1]
        if lines[stop - 1].rstrip().endswith(":") and i + 1 < len(blocks):
            stop = blocks[i + 1].map[1]
        return "\n".join(lines[blocks[0].map[0] : stop])
    return ""


def model_doc_sections(path: Path | None = None) -> list[dict[str, Any]]:
    """``##`` / ``###`` sections of ``docs/model.md``, each with its opening, as HTML.

    The opening is the section's first prose block, whole (never cut), plus the block it
    introduces when it ends with a colon (a list, a table or a formula), rendered by a
    CommonMark parser (markdown-it-py), so backticks and emphasis read as they should.

    Parameters
    ----------
    path : Path, optional
        A markdown file; the packaged ``docs/model.md`` when None.

    Returns
    -------
    list of dict
        ``{level, heading, html}`` per section (``level`` is "2" or "3";
        ``heading`` and ``html`` are safe markup); empty when the file is absent.
    """
    if path is None:
        text = model_doc_text()
        if text is None:
            return []
    elif not path.is_file():
        return []
    else:
        text = path.read_text(encoding="utf-8", errors="replace")
    md = _md()
    heads = list(re.finditer(r"^(#{2,3})\s+(.+?)\s*$", text, flags=re.M))
    out = []
    for k, m in enumerate(heads):
        end = heads[k + 1].start() if k + 1 < len(heads) else len(text)
        quote = _opening(md, text[m.end() : end])
        out.append(
            {
                "level": str(len(m.group(1))),
                "heading": Markup(md.renderInline(m.group(2))),  # noqa: S704 - HTML escaped
                "html": Markup(md.render(quote)) if quote else Markup(""),  # noqa: S704
            }
        )
    return out


# ----------------------------------------------------------------------------- assembly
def _sweep_html(runs_dir: Path, fig_dir: Path):
    """The Sweeps section (:func:`scararepro.report.sweep_section.render`), already escaped HTML."""
    from scararepro.report import sweep_section as report_sweep

    return Markup(report_sweep.render(runs_dir, fig_dir))  # noqa: S704 - escaped by render


def _space_html(runs_dir: Path, fig_dir: Path, ref) -> tuple[Markup, dict[str, str]]:
    """The unknowns section (:mod:`scararepro.report.space_section`) and the verdict table's
    "over the declared space" texts by claim id."""
    from scararepro.report import space_section
    from scararepro.report.reference import load_claims

    res = space_section.analyse(runs_dir, ref, load_claims())
    html = Markup(space_section.render(res, fig_dir))  # noqa: S704 - escaped by render
    return html, space_section.summary_texts(res)


def _differences(paper: dict[str, ExperimentData], ref) -> list[str]:
    """Sentences naming each row where our unit-free numbers differ from the paper's."""
    out = []
    ours = {s.table: paper[s.name].metrics for s in PAPER_EXPERIMENTS if s.name in paper}
    for r in claims.paper_itae_over_iae(ref, ours):
        if r.our_ratio is not None and abs(r.our_ratio - r.paper_ratio) > (
            claims.RATIO_DIFF_TOL * r.paper_ratio
        ):
            out.append(
                f"Table {r.table.removeprefix('table')}, {r.row}: ITAE / IAE is "
                f"{fmt_num(r.our_ratio)} s here (T = {fmt_num(r.our_T)} s) and "
                f"{fmt_num(r.paper_ratio)} s in the paper (see the audit)."
            )
    for spec in PAPER_EXPERIMENTS:
        exp = paper.get(spec.name)
        if exp is None:
            continue
        for d in claims.ratio_differences(spec.table, exp.metrics, ref):
            base = claims.RATIO_REFERENCE[spec.table]
            out.append(
                f"Table {spec.table_number}, {d.row}: {d.metric} / {base}"
                f" is {fmt_num(d.ours)} here and {fmt_num(d.paper)} in the paper "
                f"(differs by more than {claims.RATIO_DIFF_TOL:.0%})."
            )
        for t in exp.trials:
            if t.status != "ok":
                out.append(f"{spec.name}/{t.name} diverged ({t.metrics.get('reason')}).")
    return out


#: Studies whose stored series the claim rules read (the others: their tables only).
SERIES_STUDIES = (
    "study-exact-model", "study-long-run", "study-smoothness", "study-initial-error",
    "study-low-pass",
)  # fmt: skip


def _runs(exp: ExperimentData | None) -> dict[str, Run]:
    if exp is None:
        return {}
    return {t.name: Run(t.name, t.metrics, t.config, t.series) for t in exp.trials}


def _scenario(exps: Sequence[ExperimentData | None]) -> str:
    """ "paper scenario", or the name of the modified scenario of Experiment 1 or 2."""
    from scararepro.results.paper_scenario import paper_scenario

    diffs = []
    for e in exps:
        if e is None:
            continue
        chk = paper_scenario(e.manifest)
        if not chk.is_paper:
            diffs.append(f"{e.name}: {'; '.join(chk.differences)}")
    if not diffs:
        return PAPER_SCENARIO
    text = " | ".join(diffs)
    return "modified scenario (" + (text if len(text) <= 240 else text[:237] + "...") + ")"


def claim_inputs(
    runs_dir: Path, e1: ExperimentData | None, e2: ExperimentData | None
) -> ClaimInputs:
    """What the claim rules read from ``runs_dir``: Experiments 1 and 2 (with series), every
    sweep's table, and the series of :data:`SERIES_STUDIES`."""
    studies = {}
    for d, man, df in find_sweeps(runs_dir):
        name = str(man.get("experiment", d.name))
        swept = tuple(man.get("sweep", {}).get("swept_keys", []))
        runs: tuple[Run, ...] = ()
        if name in SERIES_STUDIES:
            ex = load_experiment_results(d, with_series=True)
            runs = tuple(Run(t.name, t.metrics, t.config, t.series) for t in ex.trials)
        studies[name] = Study(name, df, swept, runs, study_spec(man, df))
    return ClaimInputs(_runs(e1), _runs(e2), studies, _scenario([e1, e2]))


def build_report(runs_dir: Path, out_dir: Path, pdf: bool = True) -> Path:
    """Build the report of ``runs_dir`` under ``out_dir``; return the path of ``index.html``.

    Raises
    ------
    ResultsError : the results folder (or the paper's reference values) is missing or damaged.
    PdfUnavailable : ``pdf`` was requested but WeasyPrint cannot be imported (the HTML and
        every figure and table are written first).
    """
    import jinja2
    import matplotlib

    runs_dir, out_dir = Path(runs_dir), Path(out_dir)
    paper, other = load_results(runs_dir)  # first: a missing folder is named as such
    ref = load_reference()
    fig_dir, tab_dir = out_dir / "figures", out_dir / "tables"
    clean_report_dir(out_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    tab_dir.mkdir(parents=True, exist_ok=True)

    sections = []
    with matplotlib.rc_context(RC):  # type: ignore[arg-type]
        fig2 = saturation_figure(fig_dir)
        for spec in PAPER_EXPERIMENTS:
            exp = paper.get(spec.name)
            sec: dict[str, Any] = {"spec": spec, "exp": exp, "figures": [], "table": None,
                                   "scenario": None}  # fmt: skip
            if exp is not None:
                chk = paper_scenario(exp.manifest)
                sec["scenario"] = chk
                tab = build_table(spec, exp, ref)
                if not chk.is_paper:  # the banner travels with the table's files too
                    tab.caption = f"{chk.banner()} {tab.caption}"
                write_bytes(tab_dir / f"{spec.table}.csv", tab.to_csv().encode())
                write_bytes(tab_dir / f"{spec.table}.md", tab.to_markdown().encode())
                write_bytes(tab_dir / f"{spec.table}.tex", tab.to_latex().encode())
                sec["table"] = tab
                sec["figures"] = experiment_figures(spec, exp, fig_dir)
                if not chk.is_paper:
                    for f in sec["figures"]:
                        f.caption = f"Not the paper scenario ({'; '.join(chk.differences)}). " + (
                            f.caption
                        )
            sections.append(sec)
        sweep_html = _sweep_html(runs_dir, fig_dir)
        from scararepro.report import hardware_section

        hardware_html = Markup(  # noqa: S704 - escaped by render
            hardware_section.render(runs_dir, ref, fig_dir)
        )
        space_html, space_shares = _space_html(runs_dir, fig_dir, ref)
    modified = [sec["scenario"] for sec in sections
                if sec["scenario"] is not None and not sec["scenario"].is_paper]  # fmt: skip

    e1 = paper.get("exp1-controllers")
    e2 = paper.get("exp2-saturations")
    verdicts = registry.evaluate(claim_inputs(runs_dir, e1, e2))
    ours_by_table = {s.table: paper[s.name].metrics for s in PAPER_EXPERIMENTS if s.name in paper}
    cond47 = [
        (f"{e.name}", row)
        for e in (*paper.values(), *other)
        for c in e.manifest.get("resolved_config") or []
        if isinstance(c, dict)
        for row in claims.condition47_for_config(c)
    ]
    other_figures: dict[str, list[FigureOut]] = {}
    number = 14  # after the paper's Figures 2, 4-13
    with matplotlib.rc_context(RC):  # type: ignore[arg-type]
        for e in other:
            figs: list[FigureOut] = []
            if joint_count(e) > 2:  # an n-joint arm: its own per-joint figures
                full = load_experiment_results(e.dir, with_series=True)
                figs = arm_figures(full, fig_dir, number)
            elif log_twins(e):  # a logged trial beside its simulation twin
                full = load_experiment_results(e.dir, with_series=True)
                figs = log_twin_figures(full, fig_dir, number)
            if figs:
                other_figures[e.name] = figs
                number += len(figs)
    docs = model_doc_sections()
    doc_text = model_doc_text()
    if doc_text is not None:  # the link points at a copy beside index.html: works installed
        (out_dir / MODEL_DOC).parent.mkdir(parents=True, exist_ok=True)
        write_bytes(out_dir / MODEL_DOC, doc_text.encode("utf-8"))
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(Path(__file__).parent / "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["num"] = fmt_num
    env.filters["value"] = fmt_value
    env.filters["plain_math"] = plain_math
    env.globals["status_text"] = status_text
    env.globals["zip"] = zip
    html = env.get_template("report.html.j2").render(
        version=__version__,
        ref=ref,
        reference_source=source_text(ref),
        runs_dir=str(runs_dir),
        fig2=fig2,
        sections=sections,
        verdicts=verdicts,
        ratio_rows=claims.paper_itae_over_iae(ref, ours_by_table),
        duplicates=claims.duplicated_rows(ref),
        skew=claims.skew_audit(),
        cond47=cond47,
        differences=_differences(paper, ref),
        docs=docs,
        docs_link=MODEL_DOC if doc_text is not None else None,
        sweep_html=sweep_html,
        hardware_html=hardware_html,
        space_html=space_html,
        space_shares=space_shares,
        modified=modified,
        other=[(e, *metrics_table(e)) for e in other],
        other_figures=other_figures,
        experiments=[*paper.values(), *other],
        claims_mod=claims,
        paper_specs=PAPER_EXPERIMENTS,
        metrics_table=metrics_table,
        css=Markup(  # noqa: S704 - our own stylesheet, trusted; escaping would break it
            (Path(__file__).parent / "templates" / "report.css").read_text(encoding="utf-8")
        ),
    )
    index = out_dir / HTML
    write_bytes(index, html.encode("utf-8"))
    try:
        if pdf:
            write_pdf(html, out_dir / PDF, base_url=out_dir)
    finally:  # also without the PDF: the manifest lists what this build did write
        write_bytes(out_dir / MANIFEST, manifest_bytes(out_dir, f"scararepro {__version__}"))
    return index


def write_pdf(html: str, path: Path, base_url: Path | None = None) -> None:
    """Render ``html`` to ``path`` with WeasyPrint (raises PdfUnavailable if absent)."""
    try:
        import weasyprint
    except (ImportError, OSError) as exc:  # OSError: WeasyPrint present but pango missing
        raise PdfUnavailable(
            f"report.pdf not written: WeasyPrint cannot be imported ({exc}); install the "
            "'pdf' extra (pip install -e '.[pdf]') or pass --no-pdf"
        ) from None
    import logging

    logging.getLogger("weasyprint").setLevel(logging.ERROR)
    logging.getLogger("fontTools").setLevel(logging.ERROR)
    blob = weasyprint.HTML(string=html, base_url=str(base_url or path.parent)).write_pdf()
    assert blob is not None
    write_bytes(path, blob)


__all__: Sequence[str] = (
    "FIGURES",
    "PAPER_EXPERIMENTS",
    "PdfUnavailable",
    "build_report",
    "build_table",
    "load_results",
)
