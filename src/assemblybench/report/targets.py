"""The model targets of the default run, checked on the run's own metrics.

The result tables give numbers; this table says which of the run's claims they meet, so
that no reader has to work it out and no hand-written sentence about them can go stale.
GT part order, the report's split:

* AssemblyDyno's static PA is at least ``PA_FLOOR`` (40 %);
* ... and at least ``BASELINE_FACTOR`` (3) times the better sanity baseline's;
* w/o text's static PA is below AssemblyDyno's (the paper's text ablation);
* AssemblyDyno's simulated SR is above w/o trajectory's and above ManualPA's (the
  paper's main claim: predicted trajectories beat the heuristic one in simulation).

"Met" reads the point values. "Resolved" says whether the run's test assemblies are
enough to tell: a threshold is resolved when AssemblyDyno's 95 % bootstrap interval over
assemblies lies on one side of it; a comparison of PA when the paired interval of the
difference (same assemblies, ``seeds.paired_assemblies``) excludes 0; a comparison of
simulated SR when the exact sign test on the assemblies that only one of the two assembled
gives p below 5 %. One training each: the seeds study (target ``seeds``) makes the same
comparisons over several training seeds.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..metrics.stats import bootstrap_interval
from . import paper_numbers as paper
from .results import aggregate, per_assembly
from .seeds import paired_assemblies

PA_FLOOR = 0.40
BASELINE_FACTOR = 3.0
SETTING = "gt_order"
REFERENCE = "assemblydyno"
COLUMNS = ["Target", "Paper", "Measured", "Met", "Resolved at 95 %"]
MetricsTables = dict[tuple[str, str], pd.DataFrame]


def _pct(value: float) -> str:
    return f"{100 * value:.1f} %"


def _points(value: float) -> str:
    return f"{100 * value:+.1f}"


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _row(target: str, paper_text: str, measured: str, met: str, resolved: str) -> dict:
    return dict(zip(COLUMNS, (target, paper_text, measured, met, resolved)))


def _not_run(target: str, paper_text: str, missing: list[str]) -> dict:
    return _row(target, paper_text, f"not run: {', '.join(missing)}", "n/a", "n/a")


def _paper(variant: str, metric: str) -> float | None:
    return paper.MAIN.get((SETTING, variant), {}).get(metric)


def _paper_against(metric: str, first: str, second: str) -> str:
    """The paper's `metric` of two variants, "<first> % against <second> %"; "-" if it has either not."""
    a, b = _paper(first, metric), _paper(second, metric)
    return f"{a:.2f} % against {b:.2f} %" if a is not None and b is not None else "-"


def _missing(metrics: MetricsTables, *variants: str) -> list[str]:
    """The variants of `variants` that the run has no METRICS table of."""
    return [v for v in variants if (v, SETTING) not in metrics]


def _pa_interval(frame: pd.DataFrame, level: float, n_resamples: int, seed: int) -> tuple[float, float]:
    values = per_assembly(frame, "pa").to_numpy()
    return bootstrap_interval(values, level, n_resamples, seed) if len(values) else (math.nan, math.nan)


def targets_table(metrics: MetricsTables, level: float = 0.95, n_resamples: int = 1000, seed: int = 0) -> pd.DataFrame:
    """One row per target (``COLUMNS``); a target whose variants were not run says so."""
    label = paper.label
    ref = metrics.get((REFERENCE, SETTING))
    rows = []

    target = f"{label(REFERENCE)} static PA at least {100 * PA_FLOOR:.0f} %"
    paper_pa = _paper(REFERENCE, "pa")
    paper_text = f"{paper_pa:.2f} %" if paper_pa is not None else "-"
    if ref is None:
        rows.append(_not_run(target, paper_text, [REFERENCE]))
    else:
        pa = aggregate(ref)["pa"]
        lo, hi = _pa_interval(ref, level, n_resamples, seed)
        met = pa >= PA_FLOOR
        rows.append(_row(target, paper_text, f"{_pct(pa)} [{100 * lo:.1f}, {100 * hi:.1f}]", _yes(met),
                         _yes(lo >= PA_FLOOR if met else hi < PA_FLOOR)))

    target = f"{label(REFERENCE)} static PA at least {BASELINE_FACTOR:g}x the better sanity baseline"
    baselines = [(b, aggregate(metrics[(b, SETTING)])["pa"]) for b in paper.SANITY_BASELINES if (b, SETTING) in metrics]
    if ref is None or not baselines:
        rows.append(_not_run(target, "-", _missing(metrics, REFERENCE, *paper.SANITY_BASELINES)))
    else:
        best, best_pa = max(baselines, key=lambda b: b[1])
        pa = aggregate(ref)["pa"]
        lo, hi = _pa_interval(ref, level, n_resamples, seed)
        bar = BASELINE_FACTOR * best_pa
        ratio = f"{pa / best_pa:.1f}x" if best_pa > 0 else "inf x"
        met = pa >= bar
        rows.append(_row(target, "-", f"{_pct(pa)} = {ratio} {label(best)} ({_pct(best_pa)})", _yes(met),
                         _yes(lo >= bar if met else hi < bar)))

    rows.append(_pa_comparison(metrics, "wo_text", level, n_resamples, seed))
    for other in ("wo_trajectory", "manualpa"):
        rows.append(_sim_sr_comparison(metrics, other, level))
    return pd.DataFrame(rows, columns=COLUMNS)


def _pa_comparison(metrics: MetricsTables, other: str, level: float, n_resamples: int, seed: int) -> dict:
    """`other`'s static PA below the reference's, paired over the assemblies both were scored on."""
    label = paper.label
    target = f"{label(other)} static PA below {label(REFERENCE)}"
    paper_text = _paper_against("pa", other, REFERENCE)
    missing = _missing(metrics, REFERENCE, other)
    if missing:
        return _not_run(target, paper_text, missing)
    runs = [(0, v, metrics[(v, SETTING)]) for v in (REFERENCE, other)]
    pair = paired_assemblies(runs, REFERENCE, SETTING, level, n_resamples, seed).iloc[0]
    diff, lo, hi = pair["pa_diff"], pair["pa_diff_lo"], pair["pa_diff_hi"]
    measured = (f"{_pct(aggregate(metrics[(other, SETTING)])['pa'])} against {_pct(aggregate(metrics[(REFERENCE, SETTING)])['pa'])}; "
                f"{label(REFERENCE)} - {label(other)} {_points(diff)} points [{_points(lo)}, {_points(hi)}] "
                f"over {int(pair['n_pairs'])} assemblies")
    return _row(target, paper_text, measured, _yes(diff > 0), _yes(lo > 0 or hi < 0))


def _sim_sr_comparison(metrics: MetricsTables, other: str, level: float) -> dict:
    """The reference's simulated SR above `other`'s, over the assemblies both were simulated on."""
    label = paper.label
    target = f"{label(REFERENCE)} sim SR above {label(other)}"
    paper_text = _paper_against("sim_sr", REFERENCE, other)
    missing = _missing(metrics, REFERENCE, other)
    if missing:
        return _not_run(target, paper_text, missing)
    a = per_assembly(metrics[(REFERENCE, SETTING)], "sim_sr")
    b = per_assembly(metrics[(other, SETTING)], "sim_sr")
    a, b = a.align(b, join="inner")
    if a.empty:
        return _row(target, paper_text, "not simulated", "n/a", "n/a")
    runs = [(0, v, metrics[(v, SETTING)]) for v in (REFERENCE, other)]
    pair = paired_assemblies(runs, REFERENCE, SETTING, level).iloc[0]
    only_ref, only_other, p = int(pair["sim_sr_only_reference"]), int(pair["sim_sr_only_model"]), pair["sim_sr_sign_p"]
    n = len(a)
    measured = (f"{int(np.sum(a.to_numpy() == 1))} of {n} assemblies against {int(np.sum(b.to_numpy() == 1))} of {n}; "
                f"assembled by {label(REFERENCE)} only {only_ref}, by {label(other)} only {only_other}, sign test p = {p:.2f}")
    return _row(target, paper_text, measured, _yes(only_ref > only_other), _yes(p < 1 - level))
