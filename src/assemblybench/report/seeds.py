"""Training seeds of the main comparison: how far a model's metrics move from one training to the next.

One training per variant cannot tell a difference between two variants from the spread
of the training itself. The seeds study (target ``seeds``) trains the variants of the
main comparison again with other seeds and scores every model in one setting:

* ``seed_table``: one row per (variant, seed): static PA (with its bootstrap interval over
  assemblies), SR and SCD, simulated PA and SR where the setting was simulated, and the
  share of starts inside the parts placed before them where it was measured;
* ``seed_summary``: per variant the mean and the sample standard deviation over its seeds,
  the simulated successes pooled over the seeds (k of n simulated assemblies: at a few
  successes a count says more than a mean and sd of percentages), and against a reference
  variant the paired differences (same seed, same test assemblies): their mean and in how
  many seeds the reference is ahead;
* ``paired_assemblies``: against the reference, every (seed, test assembly) the two share
  as one pair: the mean paired difference of PA and sim PA with a percentile-bootstrap
  interval over the pairs, and the simulated successes of one model but not the other with
  an exact two-sided sign test on them (more pairs than seeds, so narrower than the seeds'
  spread where the models differ assembly by assembly);
* ``paper_gap_power``: what those pairs can resolve: the smallest true mean difference that a
  paired comparison of that many pairs, with that spread, finds at 80 % power, and how many
  pairs the paper's own gap between the two rows would need (a gap of 1.5 points, as the
  paper's text ablation, is far below what a few hundred pairs resolve);
* ``seeds_markdown`` and ``seeds_figure``: the tables and the figure for people.
"""

from __future__ import annotations

import math
from pathlib import Path
from statistics import NormalDist

import numpy as np
import pandas as pd

from ..metrics.stats import bootstrap_interval
from .generalisation import summarise, write_figure
from .paper_numbers import MAIN
from .results import per_assembly

SIMULATED = ("sim_pa", "sim_sr", "start_intersects")  # the last: starts inside placed parts (metrics.start_clearance)
COMPARED = ("pa", "sim_pa", "sim_sr")  # the metrics the summary and the figure show
POWER = 0.8  # the chance of finding a true gap that paper_gap_power sizes the pairs for


def _aggregate(metrics: pd.DataFrame, setting: str, name: str) -> float:
    """An aggregate row (no assembly, part, step, k or category) of `metrics`, NaN when absent."""
    m = metrics[(metrics.setting == setting) & (metrics.metric == name)]
    m = m[m.assembly_id.isna() & m.part_id.isna() & m.step.isna() & m.k.isna() & m.category.isna()]
    return float(m.value.iloc[0]) if len(m) else float("nan")


def seed_table(runs: list[tuple[int, str, pd.DataFrame]], setting: str = "gt_order", **kw) -> pd.DataFrame:
    """``runs``: (seed, variant, METRICS of its test predictions) -> one row per run, sorted by
    variant (in the order first given) and seed."""
    rows = []
    for seed, variant, metrics in runs:
        row = {"variant": variant, "seed": seed, "setting": setting, **summarise(metrics, setting, **kw)}
        row.update({name: _aggregate(metrics, setting, name) for name in SIMULATED})
        row["n_sim_assemblies"] = _aggregate(metrics, setting, "n_sim_assemblies")
        # sim SR is the share of simulated assemblies with every part in place: a whole count
        row["sim_successes"] = float(np.rint(row["sim_sr"] * row["n_sim_assemblies"]))
        rows.append(row)
    table = pd.DataFrame(rows)
    if table.duplicated(["variant", "seed"]).any():
        twice = table[table.duplicated(["variant", "seed"], keep=False)][["variant", "seed"]].drop_duplicates()
        raise ValueError(f"a (variant, seed) is given twice: {twice.to_dict('records')}")
    order = {v: i for i, v in enumerate(dict.fromkeys(table.variant))}
    return table.sort_values(["variant", "seed"], key=lambda c: c.map(order) if c.name == "variant" else c,
                             ignore_index=True)


def seed_summary(table: pd.DataFrame, reference: str) -> pd.DataFrame:
    """Per variant: seeds, mean and sample standard deviation (ddof 1; NaN for one seed) of each
    compared metric, and for every variant but `reference` the paired difference reference -
    variant over the seeds both have: its mean (``<m>_gap``) and the seeds where the
    reference is ahead (``<m>_ahead``, ties not counted) of ``<m>_paired`` seeds."""
    if reference not in set(table.variant):
        raise ValueError(f"the reference variant {reference!r} has no runs; the runs are of {sorted(set(table.variant))}")
    ref = table[table.variant == reference].set_index("seed")
    rows = []
    for variant, runs in table.groupby("variant", sort=False):
        row = {"variant": variant, "n_seeds": len(runs), "seeds": " ".join(str(s) for s in runs.seed),
               "sim_successes": runs.sim_successes.sum(min_count=1), "sim_assemblies": runs.n_sim_assemblies.sum(min_count=1)}
        for m in COMPARED:
            values = runs[m].to_numpy(dtype=float)
            row[f"{m}_mean"] = float(np.mean(values))
            row[f"{m}_sd"] = float(np.std(values, ddof=1)) if len(values) > 1 else float("nan")
            if variant != reference:
                both = runs.set_index("seed")[m].align(ref[m], join="inner")
                gap = (both[1] - both[0]).to_numpy(dtype=float)
                row[f"{m}_gap"] = float(np.mean(gap)) if len(gap) else float("nan")
                row[f"{m}_ahead"] = int(np.sum(gap > 0))
                row[f"{m}_paired"] = len(gap)
        rows.append(row)
    summary = pd.DataFrame(rows)
    counts = [c for c in summary.columns if c.endswith(("_ahead", "_paired"))] + ["sim_successes", "sim_assemblies"]
    return summary.astype({c: "Int64" for c in counts})  # counts stay integers beside the reference's blanks


def sign_test(wins: int, losses: int) -> float:
    """Exact two-sided sign test: the chance of a split at least this uneven if either side were as
    likely to win each untied pair; 1.0 for no untied pair."""
    n = wins + losses
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(wins, losses) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def paired_assemblies(runs: list[tuple[int, str, pd.DataFrame]], reference: str, setting: str = "gt_order",
                      level: float = 0.95, n_resamples: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Per variant but `reference`: the (seed, assembly) pairs it shares with the reference
    (``n_pairs``, ``n_sim_pairs`` where both were simulated), the mean paired difference
    reference - variant of PA and sim PA (``pa_diff``, ``sim_pa_diff``) with bootstrap bounds
    (``_lo``, ``_hi``) and the sample standard deviation of the differences (``_sd``), the
    assemblies only the reference / only the variant assembled in simulation
    (``sim_sr_only_reference``, ``sim_sr_only_model``) and the sign test on them
    (``sim_sr_sign_p``)."""
    values = {(s, v): {m: per_assembly(metrics[metrics.setting == setting], m) for m in ("pa", "sim_pa", "sim_sr")}
              for s, v, metrics in runs}

    def paired(variant: str, m: str) -> tuple[np.ndarray, np.ndarray]:
        """The reference's and the variant's values of `m` on every (seed, assembly) both have."""
        pairs = [values[(s, reference)][m].align(values[(s, v)][m], join="inner")
                 for s, v in values if v == variant and (s, reference) in values]
        if not pairs:
            return np.array([]), np.array([])
        return np.concatenate([a.to_numpy() for a, _ in pairs]), np.concatenate([b.to_numpy() for _, b in pairs])

    rows = []
    for variant in dict.fromkeys(v for _, v, _ in runs):
        if variant == reference:
            continue
        row = {"variant": variant}
        for m, count in (("pa", "n_pairs"), ("sim_pa", "n_sim_pairs")):
            diff = np.subtract(*paired(variant, m))
            row[count] = len(diff)
            row[f"{m}_diff"] = float(np.mean(diff)) if len(diff) else float("nan")
            row[f"{m}_diff_sd"] = float(np.std(diff, ddof=1)) if len(diff) > 1 else float("nan")
            row[f"{m}_diff_lo"], row[f"{m}_diff_hi"] = bootstrap_interval(diff, level, n_resamples, seed)
        ref, other = paired(variant, "sim_sr")
        row["sim_sr_only_reference"] = int(np.sum((ref == 1) & (other == 0)))
        row["sim_sr_only_model"] = int(np.sum((ref == 0) & (other == 1)))
        row["sim_sr_sign_p"] = sign_test(row["sim_sr_only_reference"], row["sim_sr_only_model"])
        rows.append(row)
    return pd.DataFrame(rows)


def _z_sum(level: float, power: float) -> float:
    """z of a two-sided test at `level` plus z of `power`: the gap, in standard errors, that
    such a test finds with that chance."""
    return NormalDist().inv_cdf(1 - (1 - level) / 2) + NormalDist().inv_cdf(power)


def pairs_to_resolve(sd: float, gap: float, level: float = 0.95, power: float = POWER) -> float:
    """Pairs a paired comparison needs to find a true mean difference `gap` (two-sided test at
    `level`, chance `power`), for differences of standard deviation `sd`: the normal
    approximation ((z_level + z_power) sd / gap)^2, rounded up; NaN where the gap is not
    positive or the spread unknown."""
    if not (np.isfinite(sd) and np.isfinite(gap)) or gap <= 0:
        return float("nan")
    return float(math.ceil((_z_sum(level, power) * sd / gap) ** 2))


def smallest_resolved_gap(sd: float, n: int, level: float = 0.95, power: float = POWER) -> float:
    """The true mean difference that `n` pairs of spread `sd` find with chance `power`:
    (z_level + z_power) sd / sqrt(n), the inverse of ``pairs_to_resolve``."""
    if not np.isfinite(sd) or n < 2:
        return float("nan")
    return float(_z_sum(level, power) * sd / math.sqrt(n))


def paper_gap_power(pairs: pd.DataFrame, reference: str, setting: str = "gt_order", level: float = 0.95) -> pd.DataFrame:
    """``pairs`` (``paired_assemblies``) with, for PA and sim PA: the smallest gap its pairs
    resolve (``<m>_resolved``), the paper's gap reference - variant in its Table 2
    (``<m>_paper_gap``, a fraction; NaN for a row the paper does not have) and the pairs that
    gap needs at the pairs' spread (``<m>_pairs_needed``)."""
    out = pairs.copy()
    paper_ref = MAIN.get((setting, reference), {})
    for m, count in (("pa", "n_pairs"), ("sim_pa", "n_sim_pairs")):
        paper = [MAIN.get((setting, v), {}) for v in out.variant]
        gaps = [(paper_ref[m] - p[m]) / 100 if m in paper_ref and m in p else float("nan") for p in paper]
        out[f"{m}_resolved"] = [smallest_resolved_gap(sd, n, level) for sd, n in zip(out[f"{m}_diff_sd"], out[count])]
        out[f"{m}_paper_gap"] = gaps
        out[f"{m}_pairs_needed"] = [pairs_to_resolve(sd, g, level) for sd, g in zip(out[f"{m}_diff_sd"], gaps)]
    return out


def _pct(value: float) -> str:
    return f"{100 * value:.1f}" if np.isfinite(value) else "-"


def seeds_markdown(table: pd.DataFrame, summary: pd.DataFrame, reference: str, level: float = 0.95,
                   pairs: pd.DataFrame | None = None) -> str:
    """The per-seed table, the summary with the paired differences against `reference`, and
    (given `pairs`, ``paired_assemblies``) the comparison over (seed, assembly) pairs."""
    lines = [f"| Model | seed | PA (%) [{level:.0%} CI] | SR (%) | SCD (1e-3) | sim PA (%) | sim SR (%) | "
             "starts inside placed parts (%) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        lines.append(f"| {r.variant} | {r.seed} | {_pct(r.pa)} [{_pct(r.pa_lo)}, {_pct(r.pa_hi)}] | {_pct(r.sr)} | "
                     f"{1e3 * r.scd:.2f} | {_pct(r.sim_pa)} | {_pct(r.sim_sr)} | {_pct(r.start_intersects)} |")
    names = {"pa": "PA", "sim_pa": "sim PA", "sim_sr": "sim SR"}
    lines += ["", "| Model | seeds | " + " | ".join(f"{names[m]} mean +- sd (%)" for m in COMPARED) + " | "
              + " | ".join(f"{reference} - model, {names[m]} (seeds ahead)" for m in COMPARED)
              + " | sim successes, all seeds |",
              "|---|---|" + "---|" * (2 * len(COMPARED) + 1)]
    for r in summary.to_dict("records"):
        spread = [f"{_pct(r[f'{m}_mean'])} +- {_pct(r[f'{m}_sd'])}" for m in COMPARED]
        if r["variant"] == reference:
            gaps = ["(reference)"] * len(COMPARED)
        else:
            gaps = [f"{100 * r[f'{m}_gap']:+.1f} ({r[f'{m}_ahead']} of {r[f'{m}_paired']})"
                    if np.isfinite(r[f"{m}_gap"]) else "-" for m in COMPARED]
        pooled = "-" if pd.isna(r["sim_assemblies"]) else f"{r['sim_successes']} of {r['sim_assemblies']}"
        lines.append(f"| {r['variant']} | {r['seeds']} | " + " | ".join(spread) + " | " + " | ".join(gaps)
                     + f" | {pooled} |")
    if pairs is not None and len(pairs):
        lines += ["", f"| {reference} - model | (seed, assembly) pairs | PA [{level:.0%} CI] (points) | "
                  f"simulated pairs | sim PA [{level:.0%} CI] (points) | assembled in simulation by {reference} only | "
                  "by the model only | sign test p |", "|---|---|---|---|---|---|---|---|"]
        for r in pairs.to_dict("records"):
            def diff(m):
                return "-" if not np.isfinite(r[f"{m}_diff"]) else (
                    f"{100 * r[f'{m}_diff']:+.1f} [{100 * r[f'{m}_diff_lo']:+.1f}, {100 * r[f'{m}_diff_hi']:+.1f}]")
            lines.append(f"| {r['variant']} | {r['n_pairs']} | {diff('pa')} | {r['n_sim_pairs']} | {diff('sim_pa')} | "
                         f"{r['sim_sr_only_reference']} | {r['sim_sr_only_model']} | {r['sim_sr_sign_p']:.2f} |")
    if pairs is not None and len(pairs) and "pa_pairs_needed" in pairs:
        lines += ["", f"| {reference} - model | " + " | ".join(
            f"{names[m]}: smallest gap the pairs resolve (points) | {names[m]}: the paper's gap (points) | "
            f"{names[m]}: pairs the paper's gap needs" for m in ("pa", "sim_pa")) + " |", "|---|" + "---|" * 6]
        for r in pairs.to_dict("records"):
            cells = []
            for m in ("pa", "sim_pa"):
                needed = r[f"{m}_pairs_needed"]
                cells += [f"{100 * r[f'{m}_resolved']:.1f}" if np.isfinite(r[f"{m}_resolved"]) else "-",
                          f"{100 * r[f'{m}_paper_gap']:+.2f}" if np.isfinite(r[f"{m}_paper_gap"]) else "-",
                          f"{int(needed):,}" if np.isfinite(needed) else "-"]
            lines.append(f"| {r['variant']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def seeds_figure(table: pd.DataFrame, path_stem: Path) -> list[Path]:
    """One panel per compared metric: each seed's value as a dot, the mean as a bar, per variant.
    Writes <stem>.png and .pdf."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    variants = list(dict.fromkeys(table.variant))
    titles = {"pa": "static PA (%)", "sim_pa": "simulated PA (%)", "sim_sr": "simulated SR (%)"}
    fig, axes = plt.subplots(1, len(COMPARED), figsize=(3.2 * len(COMPARED), 3.2), sharey=False)
    for ax, m in zip(axes, COMPARED):
        for i, variant in enumerate(variants):
            values = 100 * table[table.variant == variant][m].to_numpy(dtype=float)
            if not np.isfinite(values).any():
                continue
            ax.bar(i, np.nanmean(values), color=f"C{i}", alpha=0.35, width=0.6)
            jitter = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(1)
            ax.scatter(i + jitter, values, color=f"C{i}", s=18, zorder=3)
        ax.set_xticks(range(len(variants)), variants, rotation=30, ha="right", fontsize=8)
        ax.set_title(titles[m], fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"one dot per training seed ({table.setting.iloc[0]} setting, test split); bar: mean", fontsize=9)
    fig.tight_layout()
    return write_figure(fig, path_stem)
