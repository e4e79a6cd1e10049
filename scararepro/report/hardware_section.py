"""The hardware study's answer in the Table 2 section (docs/model.md 6.1; issue 14).

``configs/studies/hardware-realism.yaml`` runs Experiment 2 on plants with the unmodelled
effects of docs/model.md 2.3a-2.3e. This module applies the rule of docs/model.md 6.1 as
written, point by point:

* the paired ratios ``rho_sat = IAE(sat) / IAE(sin_atan)`` and ``rho_tanh =
  IAE(tanh) / IAE(sin_atan)``, with their 95 % t-intervals over the replicates;
* a trial *lost tracking* under the one rule of :mod:`scararepro.core.exclusion` (diverged,
  or its IAE above :data:`LOST_FACTOR` times the mean IAE of its saturation on the ideal
  plant, the study's stated reference point); a point with a lost trial gives no verdict;
* the paper's order holds where the interval of ``rho_sat`` lies above 1 and that of
  ``rho_tanh`` below 1;
* sat's corner costs accuracy where ``rho_sat``'s interval lies above 1, and raises
  chattering where sat's chattering index exceeds sin(atan)'s beyond the 95 % interval of
  the paired difference.

:func:`analyse` is pure (a DataFrame in, :class:`Point` rows out); :func:`render` reads the
stored sweep and returns escaped HTML.
"""

from __future__ import annotations

from dataclasses import dataclass
from html import escape
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from scararepro.core.exclusion import LOST_FACTOR, reference_iae, tracking_lost
from scararepro.core.stats import MeanCI, mean_ci
from scararepro.report.stored import find_sweeps

#: The study's sweep name (configs/studies/hardware-realism.yaml).
STUDY = "study-hardware-realism"
__all__ = ["LOST_FACTOR", "STUDY", "Point", "analyse", "answer", "render"]
#: The label of the ideal-plant point (the ``notes`` of the study's first zipped point).
IDEAL = "ideal plant"
SATS = ("sat", "tanh", "sin_atan")
CHATTER = ("chatter_pct_u1", "chatter_pct_u2")


@dataclass(frozen=True)
class Point:
    """The rule of docs/model.md 6.1 applied to one plant of the study."""

    label: str
    n_pairs: int
    lost: dict[str, int]
    rho_sat: MeanCI
    rho_tanh: MeanCI
    #: per joint: (sat's mean chattering index, sin(atan)'s, CI of the paired difference)
    chatter: tuple[tuple[float, float, MeanCI], ...]

    @property
    def tracking_lost(self) -> bool:
        return any(self.lost.values())

    @property
    def paper_order(self) -> bool | None:
        """True/False, or None where tracking was lost or too few pairs for an interval."""
        if self.tracking_lost or self.n_pairs < 2:
            return None
        return bool(self.rho_sat.low > 1.0 and self.rho_tanh.high < 1.0)

    @property
    def sat_costs_accuracy(self) -> bool | None:
        if self.tracking_lost or self.n_pairs < 2:
            return None
        return bool(self.rho_sat.low > 1.0)

    @property
    def sat_raises_chattering(self) -> bool | None:
        if self.tracking_lost or self.n_pairs < 2:
            return None
        return any(ci.low > 0.0 for _, _, ci in self.chatter)


def paper_ratios(ref: dict[str, Any]) -> tuple[float, float]:
    """``(rho_sat, rho_tanh)`` of the paper's Table 2 (from the packaged transcription)."""
    t2 = ref["table2"]
    base = float(t2["sin_atan"]["IAE"])
    return float(t2["sat"]["IAE"]) / base, float(t2["tanh"]["IAE"]) / base


def analyse(df: pd.DataFrame) -> list[Point]:
    """Apply the rule to the study's tidy table (one row per trial; columns ``notes``,
    ``saturation``, ``seed``, ``status``, ``IAE`` and the chattering indices)."""
    ref = reference_iae(df, {"notes": IDEAL}, ["saturation"])
    df = df.assign(__lost__=tracking_lost(df["status"], df["IAE"].astype(float), ref))
    out = []
    for label in dict.fromkeys(df["notes"]):  # the study's order
        g = df[df["notes"] == label]
        lost = {s: int(g.loc[g["saturation"] == s, "__lost__"].sum()) for s in SATS}
        wide = g[g["status"] == "ok"].pivot_table(
            index="seed",
            columns="saturation",
            values=["IAE", *CHATTER],
            aggfunc="first",
            dropna=False,
        )
        iae_cols = [("IAE", s) for s in SATS if ("IAE", s) in wide.columns]
        # a seed counts if its IAE is stored for every saturation; a chattering index may be
        # n/a (an empty window) without dropping the seed's IAE ratios
        wide = wide.dropna(axis=0, how="any", subset=iae_cols) if len(wide) else wide
        have = len(wide) and all(("IAE", s) in wide.columns for s in SATS)
        if have:
            base = wide[("IAE", "sin_atan")].to_numpy(float)
            rs = mean_ci(wide[("IAE", "sat")].to_numpy(float) / base)
            rt = mean_ci(wide[("IAE", "tanh")].to_numpy(float) / base)
            ch = tuple(
                (
                    float(wide[(c, "sat")].mean()),
                    float(wide[(c, "sin_atan")].mean()),
                    mean_ci(
                        wide[(c, "sat")].to_numpy(float) - wide[(c, "sin_atan")].to_numpy(float)
                    ),
                )
                for c in CHATTER  # an empty chattering window stores none: no such column
                if (c, "sat") in wide.columns and (c, "sin_atan") in wide.columns
            )
            n = len(wide)
        else:
            rs = rt = mean_ci([])
            ch = ()
            n = 0
        out.append(Point(str(label), n, lost, rs, rt, ch))
    return out


def answer(points: list[Point], paper: tuple[float, float]) -> list[str]:
    """The sentences of the answer, computed from ``points``."""
    holds = [p for p in points if p.paper_order]
    judged = [p for p in points if p.paper_order is not None]
    lost = [p for p in points if p.tracking_lost]
    s = []
    if holds:
        s.append(
            f"The paper's order (tanh < sin(atan) < sat) holds at {len(holds)} of the "
            f"{len(judged)} judged points: "
            + "; ".join(
                f"{p.label} (sat/sin(atan) {_ci(p.rho_sat)}, tanh/sin(atan) {_ci(p.rho_tanh)})"
                for p in holds
            )
            + f". The paper's ratios are {paper[0]:.3f} and {paper[1]:.3f}."
        )
    else:
        s.append(
            f"No tested effect produces the paper's order (tanh < sin(atan) < sat): at none of "
            f"the {len(judged)} judged points is sat/sin(atan) above 1 and tanh/sin(atan) below 1 "
            f"beyond the replicate scatter (the paper's ratios: {paper[0]:.3f} and "
            f"{paper[1]:.3f})."
        )
    costs = [p.label for p in points if p.sat_costs_accuracy]
    s.append(
        "sat's hard corner costs accuracy (sat/sin(atan) above 1) at: "
        + (", ".join(costs) if costs else "no judged point")
        + "."
    )
    raises = [
        f"{p.label} ("
        + ", ".join(
            f"u{j + 1} {a:.2f} % against {b:.2f} %"
            for j, (a, b, ci) in enumerate(p.chatter)
            if ci.low > 0.0
        )
        + ")"
        for p in points
        if p.sat_raises_chattering
    ]
    s.append(
        "sat raises the chattering index beyond sin(atan)'s (the paired difference's 95% "
        "interval above 0) at: " + ("; ".join(raises) if raises else "no judged point") + "."
    )
    lowers = [
        p.label
        for p in points
        if p.sat_raises_chattering is not None and any(ci.high < 0.0 for _, _, ci in p.chatter)
    ]
    s.append(
        "sat lowers the chattering index below sin(atan)'s (the interval below 0, on some "
        "joint) at: " + (", ".join(lowers) if lowers else "no judged point") + "."
    )
    if lost:
        s.append(
            f"Tracking was lost (diverged, or IAE above {LOST_FACTOR:g} times the ideal plant's) "
            f"at {len(lost)} points, which give no verdict: "
            + ", ".join(
                f"{p.label} ({', '.join(f'{k} {v}' for k, v in p.lost.items() if v)})" for p in lost
            )
            + "."
        )
    return s


def _ci(c: MeanCI) -> str:
    if not np.isfinite(c.mean):
        return "—"
    if not np.isfinite(c.low):
        return f"{c.mean:.4f}"
    return f"{c.mean:.4f} [{c.low:.4f}, {c.high:.4f}]"


def _yes(v: bool | None) -> str:
    return "—" if v is None else ("yes" if v else "no")


def table_html(points: list[Point]) -> str:
    head = [
        "plant", "pairs", "lost (sat/tanh/sin(atan))", "sat / sin(atan) [95% t-CI]",
        "tanh / sin(atan) [95% t-CI]", "paper's order", "chatter u1 % sat / sin(atan)",
        "chatter u2 % sat / sin(atan)",
    ]  # fmt: skip
    rows = []
    for p in points:
        ch = [f"{a:.2f} / {b:.2f}" for a, b, _ in p.chatter] or ["—", "—"]
        rows.append([
            p.label, str(p.n_pairs), "/".join(str(p.lost[s]) for s in SATS), _ci(p.rho_sat),
            _ci(p.rho_tanh), _yes(p.paper_order), *ch,
        ])  # fmt: skip
    th = "".join(f"<th>{escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return (
        f'<div class="wide"><table class="sweep"><thead><tr>{th}</tr></thead>'
        f"<tbody>{body}</tbody></table></div>"
    )


def load_study(runs_dir: Path) -> pd.DataFrame | None:
    """The study's stored table, or None if it has not been run."""
    for d, man, df in find_sweeps(runs_dir):
        if man.get("experiment") == STUDY or d.name == STUDY:
            return df
    return None


#: File name (under the report's ``figures/``) of the study's figure.
FIGURE_ID = "hardware-study"


def ratio_rows(points: list[Point]) -> list[Any]:
    """The rows :func:`scararepro.report.plots.fig_hardware_ratios` draws, one a plant."""
    from scararepro.report.plots import RatioRow

    return [
        RatioRow(
            p.label,
            {s: (c.mean, c.low, c.high) for s, c in (("sat", p.rho_sat), ("tanh", p.rho_tanh))},
            verdict=p.paper_order is not None,
        )
        for p in points
    ]


def figure_html(points: list[Point], paper: tuple[float, float], fig_dir: Path) -> str:
    """The study's figure (saved as ``figures/hardware-study.{svg,png,pdf}``) as HTML."""
    from scararepro.report.figures import inline_svg, save_figure
    from scararepro.report.plots import fig_hardware_ratios

    fig = fig_hardware_ratios(ratio_rows(points), {"sat": paper[0], "tanh": paper[1]})
    svg = save_figure(fig, fig_dir, FIGURE_ID)
    caption = (
        "Hardware study: at each plant (one row, the study's order) the paired IAE ratios "
        "sat / sin(atan) and tanh / sin(atan) [-], mean over the replicate pairs (marker) "
        "with its 95 % t-interval (bar); hollow markers: no verdict at that plant (tracking "
        "lost, or fewer than two pairs); a triangle at the edge: a ratio outside the range, "
        "which is set by the plants with a verdict, the paper's ratios and 1. Vertical lines: "
        "the paper's ratios from its Table 2 "
        f"({paper[0]:.3f} and {paper[1]:.3f}, the packaged transcription) in the saturation's "
        "colour, and 1 (black). The paper's order holds where the sat bar lies right of 1 and "
        f"the tanh bar left of it. Files: figures/{FIGURE_ID}.svg, .png, .pdf."
    )
    return (
        f'<figure class="sweep" id="fig-{FIGURE_ID}">{inline_svg(svg, FIGURE_ID)}'
        f"<figcaption>{escape(caption)}</figcaption></figure>"
    )


def drawn_keys(runs_dir: Path) -> list[str]:
    """The config keys the study's replicate design draws (empty: noise seeds only)."""
    for d, man, _df in find_sweeps(runs_dir):
        if man.get("experiment") == STUDY or d.name == STUDY:
            spec = (man.get("sweep") or {}).get("spec") or {}
            return list((spec.get("replicate_design") or {}).get("draws") or {})
    return []


def unit_text(drawn: list[str]) -> str:
    """What the intervals are over, from the replicate design.

    >>> unit_text([]).endswith("not repetitions of the experiment.")
    True
    """
    if not drawn:
        return (
            "the replicates differ only by noise seeds, so the intervals measure the noise "
            "scatter at that plant, not repetitions of the experiment."
        )
    return (
        "the replicates redraw the noise and, by the study's replicate design (docs/sweeps.md), "
        + ", ".join(drawn)
        + ": the intervals are over repetitions of the experiment at that plant."
    )


def render(runs_dir: Path, ref: dict[str, Any], fig_dir: Path | None = None) -> str:
    """The hardware study's answer as escaped HTML (a note if the study has not run); with
    ``fig_dir``, its figure too (:func:`figure_html`)."""
    title = '<h3 id="hardware-study">What makes Table 2 come out as printed? (hardware study)</h3>'
    df = load_study(runs_dir)
    if df is None:
        return (
            f'{title}<p class="note">The hardware study ({escape(STUDY)}) is not in '
            f"<code>{escape(str(runs_dir))}</code>: run <code>scararepro sweep "
            "configs/studies/hardware-realism.yaml</code>.</p>"
        )
    points = analyse(df)
    paper = paper_ratios(ref)
    rule = (
        "Rule (docs/model.md 6.1, fixed before the study ran): the paper's order holds at a "
        "plant when the 95% t-interval of the paired ratio sat/sin(atan) lies above 1 and that "
        "of tanh/sin(atan) below 1; a plant where any trial diverged or exceeded "
        f"{LOST_FACTOR:g} times its saturation's ideal-plant IAE gives no verdict (the one "
        "tracking-lost rule, docs/sweeps.md). Unit of the intervals: the replicate pair at one "
        "plant (n in the 'pairs' column); " + unit_text(drawn_keys(runs_dir))
    )
    sents = "".join(f"<p>{escape(x)}</p>" for x in answer(points, paper))
    fig = figure_html(points, paper, fig_dir) if fig_dir is not None and points else ""
    return f'{title}<p class="note">{escape(rule)}</p>{sents}{table_html(points)}{fig}'
