"""Where each verdict holds over the paper's unknowns: pure functions on a design study's table.

The study (``configs/studies/unknowns.yaml``) runs every variant of both paper experiments at
each point of a quasi-random design over ``scararepro/data/unknowns.yaml``. The unit of
analysis of everything here is the **design point** (one value of every unknown; the
variants at a point are paired on it).

* :func:`paired` — one row per design point: the unknowns' values and, per variant, IAE,
  ITAE, the chattering index and whether it kept tracking.
* :func:`ratio` — a decisive quantity ``metric(num) / metric(den)`` per point; a trial that
  lost tracking counts as the largest error (+inf), two lost trials give no ratio (NaN).
* :func:`share` — the share of the points where a claim holds, with the exact binomial
  (Clopper-Pearson) 95 % interval over the points where it could be decided.
* :func:`sensitivity` — given-data global sensitivity indices of a quantity to each unknown:
  RBD-FAST first-order indices (variance-based, Plischke's estimator that accepts any
  sample) and PAWN (moment-independent, Kolmogorov-Smirnov between conditional and
  unconditional distributions), both from SALib's ``analyze``; a Sobol' index proper needs a
  Saltelli design, which a plain quasi-random design is not. A ``(dummy)`` column, a random
  permutation of nothing the model reads, gives each index's noise floor: an unknown whose
  index is not above the dummy's is not shown to matter.
* :func:`fail_region` — per unknown, the share of failing points in each third of its
  range, strongest contrast first.
* :func:`orders_as_printed` and :func:`distance` — the best-point search's criteria:
  both tables' orders as printed, and the RMS of the log ratios to the paper's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

#: Column prefix of an unknown's value (scararepro.sweeps.unknowns.COLUMN_PREFIX).
PREFIX = "unknown:"
#: Statuses of a trial that kept tracking.
KEPT = ("ok",)
#: Per-variant values :func:`paired` keeps.
METRICS = ("IAE", "ITAE", "chatter_pct_u1", "chatter_pct_u2")
#: Name of the noise-floor column of :func:`sensitivity`.
DUMMY = "(dummy)"


@dataclass(frozen=True)
class Quantity:
    """A decisive quantity: ``metric`` of variant ``num`` over that of ``den`` (or one value)."""

    name: str
    num: str
    den: str | None = None
    metric: str = "IAE"

    @property
    def label(self) -> str:
        if self.den is None:
            return f"{self.metric}({self.num})"
        return f"{self.metric}({self.num}) / {self.metric}({self.den})"


def unknown_names(df: pd.DataFrame) -> list[str]:
    """The unknowns of a design study's table, in column order."""
    return [c[len(PREFIX) :] for c in df.columns if c.startswith(PREFIX)]


def paired(df: pd.DataFrame) -> pd.DataFrame:
    """One row per design point (index ``design_point``): ``unknown:<name>`` columns, then
    ``<variant>:<metric>`` and ``<variant>:kept`` (status ok) for every variant.

    ValueError when the table has no ``design_point`` column (not a design study) or when
    the variants at a point disagree on an unknown's value (not paired).
    """
    if "design_point" not in df.columns:
        raise ValueError("not a design study: the table has no design_point column")
    ucols = [c for c in df.columns if c.startswith(PREFIX)]
    first = df.groupby("design_point")[ucols]
    spread = (first.max() - first.min()).abs().to_numpy()
    if ucols and np.nanmax(spread, initial=0.0) > 0:
        raise ValueError("the variants at a design point differ in an unknown (not paired)")
    out = first.first()
    for v, g in df.groupby("variant", sort=False):
        g = g.set_index("design_point")
        for m in METRICS:
            if m in g.columns:
                out[f"{v}:{m}"] = pd.to_numeric(g[m], errors="coerce")
        out[f"{v}:kept"] = g["status"].isin(KEPT) & np.isfinite(
            pd.to_numeric(g["IAE"], errors="coerce")
        )
    out.index = out.index.astype(int)
    return out.sort_index()


def ratio(p: pd.DataFrame, q: Quantity) -> pd.Series:
    """``q`` at every design point. A lost trial is the largest error (+inf); NaN when both
    trials of a ratio were lost (undecidable), or for a single value of a lost trial."""
    num = p[f"{q.num}:{q.metric}"].where(p[f"{q.num}:kept"], np.inf).astype(float)
    if q.den is None:
        return num.where(p[f"{q.num}:kept"], np.nan)
    den = p[f"{q.den}:{q.metric}"].where(p[f"{q.den}:kept"], np.inf).astype(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num / den
    both = ~p[f"{q.num}:kept"] & ~p[f"{q.den}:kept"]
    return r.where(~both, np.nan)


@dataclass(frozen=True)
class Share:
    """``k`` of ``n`` decided points hold; ``excluded`` could not be decided."""

    k: int
    n: int
    excluded: int
    low: float
    high: float

    @property
    def value(self) -> float:
        return self.k / self.n if self.n else math.nan

    def text(self) -> str:
        """``holds on 37 % of the declared space [25 %, 50 %]`` (Clopper-Pearson 95 %)."""
        if not self.n:
            return "no decided design point"
        return (
            f"holds on {100 * self.value:.0f} % of the declared space "
            f"[{100 * self.low:.0f} %, {100 * self.high:.0f} %]"
        )


def share(holds: pd.Series | np.ndarray, level: float = 0.95) -> Share:
    """The share of design points where ``holds`` is true, NaN (undecided) left out and
    counted, with the exact Clopper-Pearson interval at ``level``.

    The interval treats the decided points as independent draws from the declared space;
    a scrambled Sobol' design covers it more evenly than independent draws, so the interval
    is conservative for the share of the space (not of the design).

    >>> s = share(np.array([1.0, 1.0, 0.0, np.nan]))
    >>> (s.k, s.n, s.excluded), round(s.low, 3), round(s.high, 3)
    ((2, 3, 1), 0.094, 0.992)
    """
    from scipy.stats import binomtest

    h = np.asarray(holds, dtype=float)
    ok = np.isfinite(h)
    k, n = int((h[ok] > 0.5).sum()), int(ok.sum())
    if n == 0:
        return Share(0, 0, int((~ok).sum()), math.nan, math.nan)
    ci = binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return Share(k, n, int((~ok).sum()), float(ci.low), float(ci.high))


def decided(cond: pd.Series, *quantities: pd.Series) -> pd.Series:
    """``cond`` as 1.0 / 0.0, NaN where any of ``quantities`` is NaN (undecidable)."""
    out = cond.astype(float)
    for q in quantities:
        out = out.where(q.notna(), np.nan)
    return out


def unit_cube(values: pd.DataFrame, bounds: Mapping[str, tuple[float, float, str]]) -> np.ndarray:
    """Each unknown's values mapped back to [0, 1] by its range (log ranges in log)."""
    cols = []
    for name in values.columns:
        lo, hi, scale = bounds[name]
        x = values[name].to_numpy(dtype=float)
        if scale == "log":
            x, lo, hi = np.log(x), math.log(lo), math.log(hi)
        cols.append((x - lo) / (hi - lo) if hi > lo else np.zeros_like(x))
    return np.column_stack(cols) if cols else np.empty((len(values), 0))


def sensitivity(x: np.ndarray, y: np.ndarray, names: Sequence[str], seed: int = 0) -> pd.DataFrame:
    """Given-data sensitivity of ``y`` to each column of ``x`` (points in [0, 1]^d).

    Rows: one per name and a last ``(dummy)`` row (a seeded uniform column the output does
    not depend on: the indices' noise floor). Columns: ``S1`` and ``S1_conf`` (RBD-FAST,
    SALib ``rbd_fast.analyze``, 10 harmonics, bootstrap 95 % half-width), ``pawn``
    (PAWN median KS statistic over up to 10 conditioning slices, at least 10 points each,
    SALib ``pawn.analyze``).
    Non-finite ``y`` are left out (a lost trial's infinite ratio has no variance).
    """
    from SALib.analyze import pawn, rbd_fast

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    rng = np.random.default_rng(seed)
    xd = np.column_stack([x, rng.uniform(size=len(x))])[ok]
    yd = y[ok]
    names = [*names, DUMMY]
    problem = {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}
    if len(yd) < 20 or float(np.std(yd)) == 0.0:
        nan = [math.nan] * len(names)
        return pd.DataFrame({"S1": nan, "S1_conf": nan, "pawn": nan}, index=names)
    m = max(1, min(10, len(yd) // 8))
    fast = rbd_fast.analyze(problem, xd, yd, M=m, num_resamples=100, seed=seed)
    # SALib's slice edges are np.arange(0, 1 + 1/S, 1/S): S must not overshoot 1 in floats
    fits = [k for k in (10, 8, 5, 4, 2) if np.arange(0, 1 + 1 / k, 1 / k).max() <= 1.0]
    slices = next((k for k in fits if k <= len(yd) // 10), 2)
    pw = pawn.analyze(problem, xd, yd, S=slices, seed=seed)
    return pd.DataFrame(
        {
            "S1": np.asarray(fast["S1"], dtype=float),
            "S1_conf": np.asarray(fast["S1_conf"], dtype=float),
            "pawn": np.asarray(pw["median"], dtype=float),
        },
        index=names,
    )


def most_influential(sens: pd.DataFrame, k: int = 2) -> list[str]:
    """The ``k`` unknowns with the largest PAWN index (the dummy row excluded)."""
    s = sens.drop(index=DUMMY, errors="ignore")["pawn"].dropna()
    return list(s.sort_values(ascending=False).index[:k])


def fail_region(values: pd.DataFrame, holds: pd.Series, bins: int = 3) -> list[dict[str, object]]:
    """Per unknown, the failing share in each of ``bins`` equal-count bins of its values,
    strongest contrast (largest minus smallest failing share) first.

    Each item: ``{"unknown", "edges" (bins + 1 values), "fail_share" (per bin), "n" (per
    bin), "contrast"}``. Undecided points (NaN) are left out.
    """
    ok = holds.notna()
    fails = 1.0 - holds[ok].astype(float)
    out: list[dict[str, object]] = []
    for name in values.columns:
        v = values.loc[ok, name].astype(float)
        if v.nunique() < 2:
            continue
        edges = np.unique(np.quantile(v, np.linspace(0, 1, bins + 1)))
        idx = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, len(edges) - 2)
        share_b, n_b = [], []
        for b in range(len(edges) - 1):
            sel = idx == b
            n_b.append(int(sel.sum()))
            share_b.append(float(fails[sel].mean()) if sel.any() else math.nan)
        fin = [s for s in share_b if not math.isnan(s)]
        out.append(
            {
                "unknown": name,
                "edges": [float(e) for e in edges],
                "fail_share": share_b,
                "n": n_b,
                "contrast": (max(fin) - min(fin)) if fin else 0.0,
            }
        )
    return sorted(out, key=lambda d: -float(d["contrast"]))  # type: ignore[arg-type]


def orders_as_printed(p: pd.DataFrame, orders: Sequence[Sequence[str]], metric: str = "IAE"):
    """1.0 where every order of ``orders`` (variants from lowest to highest ``metric``, as
    the paper prints them) comes out strictly as printed at the point; a lost trial counts
    as the largest error."""
    ok = pd.Series(True, index=p.index)
    for order in orders:
        vals = [p[f"{v}:{metric}"].where(p[f"{v}:kept"], np.inf).astype(float) for v in order]
        for a, b in zip(vals, vals[1:], strict=False):
            ok &= a < b
    return ok.astype(float)


def distance(p: pd.DataFrame, targets: Mapping[Quantity, float]) -> pd.Series:
    """RMS over ``targets`` of ``log(ours / paper's)`` per point (0: all ratios equal the
    paper's); +inf where a ratio is not finite (a lost trial)."""
    logs = []
    for q, target in targets.items():
        r = ratio(p, q).to_numpy(dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            logs.append(np.log(r / target))
    a = np.column_stack(logs)
    d = np.sqrt(np.mean(a**2, axis=1))
    d[~np.isfinite(d)] = np.inf
    return pd.Series(d, index=p.index)


@dataclass(frozen=True)
class SpaceClaim:
    """A claim with a decisive quantity: its quantities (the first is mapped) and its rule."""

    claim: str
    quantities: tuple[Quantity, ...]
    rule: str
    holds: Callable[[pd.DataFrame], pd.Series]


# The variants of the two paper experiments (configs/paper/*.yaml trial names).
SMC, GRNN, MLP = "nonadaptive_smc", "grnn_smc", "mlp_smc"
SAT, TANH, SIN_ATAN = "sat", "tanh", "sin_atan"


def space_claims(th: Mapping[str, Mapping[str, float]]) -> list[SpaceClaim]:
    """The claims of the registry with a decisive quantity, judged at one design point by
    the same rule and thresholds as at the paper scenario with n = 1 (``th``: claim id ->
    threshold name -> value, from claims.yaml): ``lower_by`` is ``ratio < 1 - margin``,
    ``within`` is ``|ratio - 1| < margin``, the chattering band is ``[low, high]`` %.
    """
    out: list[SpaceClaim] = []
    for cid, metric in (("table1-order", "IAE"), ("table1-itae-order", "ITAE")):
        if cid not in th:
            continue
        m = float(th[cid]["margin"])
        qs = (
            Quantity(f"{metric}:grnn/smc", GRNN, SMC, metric),
            Quantity(f"{metric}:mlp/smc", MLP, SMC, metric),
            Quantity(f"{metric}:grnn/mlp", GRNN, MLP, metric),
        )

        def t1(p: pd.DataFrame, qs=qs, m=m) -> pd.Series:
            rs = [ratio(p, q) for q in qs]
            return decided((rs[0] < 1 - m) & (rs[1] < 1 - m) & (rs[2] < 1 - m), *rs)

        out.append(SpaceClaim(
            cid, qs,
            f"{metric}: GRNN-SMC < MLP-SMC < the non-adaptive SMC, each pair lower by more "
            f"than {m:g} (ratio < {1 - m:g})", t1,
        ))  # fmt: skip
    if "table2-similar" in th:
        ms, m = float(th["table2-similar"]["margin_similar"]), float(th["table2-similar"]["margin"])
        qs = (
            Quantity("IAE:sat/sin_atan", SAT, SIN_ATAN),
            Quantity("IAE:tanh/sin_atan", TANH, SIN_ATAN),
            Quantity("IAE:tanh/sat", TANH, SAT),
        )

        def t2(p: pd.DataFrame, qs=qs, ms=ms, m=m) -> pd.Series:
            sat_s, tanh_s, tanh_sat = (ratio(p, q) for q in qs)
            similar = (1.0 / tanh_s - 1).abs() < ms
            sat_worst = (1.0 / sat_s < 1 - m) & (tanh_sat < 1 - m)
            return decided(similar & sat_worst, sat_s, tanh_s, tanh_sat)

        out.append(SpaceClaim(
            "table2-similar", qs,
            f"|IAE(sin_atan) / IAE(tanh) - 1| < {ms:g}, and IAE(tanh), IAE(sin_atan) both "
            f"below IAE(sat) by more than {m:g}", t2,
        ))  # fmt: skip
    if "alternative-saturation" in th:
        m = float(th["alternative-saturation"]["margin"])
        qs_alt = (
            Quantity("IAE:sin_atan/tanh", SIN_ATAN, TANH),
            Quantity("IAE:sin_atan/sat", SIN_ATAN, SAT),
        )

        def alt(p: pd.DataFrame, qs=qs_alt, m=m) -> pd.Series:
            ok = pd.Series(True, index=p.index)
            rs = []
            for q in qs:
                r = ratio(p, q)
                rs.append(r)
                other_lost = ~p[f"{q.den}:kept"]  # sin(atan) kept the arm where it did not
                ok &= (r <= 1 + m) & ((r >= 1 - m) | other_lost)
            return decided(ok, *rs)

        out.append(SpaceClaim(
            "alternative-saturation", qs_alt,
            f"IAE(sin_atan) within {m:g} of IAE(tanh) and of IAE(sat) (or the other lost "
            "tracking and sin(atan) did not)", alt,
        ))  # fmt: skip
    if "chattering" in th:
        lo, hi = float(th["chattering"]["low"]), float(th["chattering"]["high"])
        joint = 2 if int(th["chattering"].get("calibrated_joint", 1)) == 1 else 1
        q = Quantity(f"chatter_pct_u{joint}", GRNN, None, f"chatter_pct_u{joint}")

        def ch(p: pd.DataFrame, q=q, lo=lo, hi=hi) -> pd.Series:
            v = ratio(p, q)
            return decided((v >= lo) & (v <= hi), v)

        out.append(SpaceClaim(
            "chattering", (q,),
            f"GRNN-SMC's chattering index of joint {joint} within [{lo:g}, {hi:g}] %", ch,
        ))  # fmt: skip
    return out


def paper_targets(
    table1: Mapping[str, float], table2: Mapping[str, float]
) -> dict[Quantity, float]:
    """The paper's four ratios of the best-point search (IAE of Tables 1-2 as given, by row
    key): GRNN/SMC, MLP/SMC (Table 1), sat/sin(atan), tanh/sin(atan) (Table 2)."""
    return {
        Quantity("IAE:grnn/smc", GRNN, SMC): table1[GRNN] / table1[SMC],
        Quantity("IAE:mlp/smc", MLP, SMC): table1[MLP] / table1[SMC],
        Quantity("IAE:sat/sin_atan", SAT, SIN_ATAN): table2[SAT] / table2[SIN_ATAN],
        Quantity("IAE:tanh/sin_atan", TANH, SIN_ATAN): table2[TANH] / table2[SIN_ATAN],
    }


def printed_orders(table1: Mapping[str, float], table2: Mapping[str, float]) -> list[list[str]]:
    """Each table's rows from the lowest IAE to the highest, as the paper prints them."""
    return [sorted(t, key=lambda k: t[k]) for t in (table1, table2)]
