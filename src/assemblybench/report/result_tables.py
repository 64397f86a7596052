"""The paper's result tables rebuilt from our METRICS tables, the paper's number beside ours.

Every cell reads ``ours (paper)`` in the paper's units (chamfer x 1e3, PA / SR
in %). A variant that was not run reads ``not run``; a metric the run did not
produce (no rollouts, say) reads ``n/a``; where the paper reports nothing the
parenthesis is left out. Nothing is dropped silently and nothing is filled in.

The sanity baselines (``paper.SANITY_BASELINES``, model-free) are rows of every
model table; in the main table a learned model whose static PA does not beat
the better of them in that setting is marked with ``SANITY_MARK`` and a note.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import pandas as pd

from . import paper_numbers as paper
from .results import aggregate, by_category, display_scale, display_value

NOT_RUN = "not run"
NOT_AVAILABLE = "n/a"
SANITY_MARK = "\u2020"  # dagger
SIM_ASSEMBLIES = "Sim. assemblies"  # main-table column: "<simulated> of <evaluated>" assemblies
MetricsTables = dict[tuple[str, str], pd.DataFrame]

_MAIN_HEADERS = {
    "kd": "KD", "kd_plain": "KD plain", "scd": "SCD (1e-3)", "pa": "PA (%)", "sr": "SR (%)",
    "acd_q25": "ACD 25%", "acd_q50": "ACD 50%", "acd_q75": "ACD 75%",
    "fcd_q25": "FCD 25%", "fcd_q50": "FCD 50%", "fcd_q75": "FCD 75%",
    "sim_pa": "sim PA (%)", "sim_sr": "sim SR (%)",
    # beyond the paper: every part within 1 % of the assembly's size of home (metrics.evaluation, seated success)
    "seated_pa": "seated PA (%)", "seated_sr": "seated SR (%)",
    "seat_dist_q50": "seat dist 50% (% size)", "seat_dist_q75": "seat dist 75% (% size)",
    "acd_q25_executed": "ACD 25% executed", "acd_q50_executed": "ACD 50% executed", "acd_q75_executed": "ACD 75% executed",
    "fcd_q25_executed": "FCD 25% executed", "fcd_q50_executed": "FCD 50% executed", "fcd_q75_executed": "FCD 75% executed",
    "macd": "mACD (1e-3)", "mfcd": "mFCD (1e-3)",
}


def number(metric: str, value: float) -> str:
    """A value already in the paper's units, with the paper's precision."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return NOT_AVAILABLE
    if math.isinf(value):
        return "inf"  # a quartile that falls among failed rollouts
    return f"{value:.3f}" if metric.startswith("kd") else f"{value:.2f}"


def cell(metric: str, ours_raw: float | None, paper_value: float | None, run: bool = True) -> str:
    """``ours (paper)``: ours from a raw METRICS value, the paper's as transcribed."""
    ours = NOT_RUN if not run else number(metric, display_value(metric, ours_raw))
    return ours if paper_value is None else f"{ours} ({number(metric, paper_value)})"


def _medians(agg: dict) -> dict:
    """mACD / mFCD of the ablation and category tables are the median ACD / FCD."""
    return {**agg, "macd": agg.get("acd_q50"), "mfcd": agg.get("fcd_q50")}


def _static_pa(metrics: MetricsTables, variant: str, setting: str) -> float | None:
    """Raw aggregate PA of a variant that was run, None if not run or not finite."""
    frame = metrics.get((variant, setting))
    pa = aggregate(frame).get("pa") if frame is not None else None
    return pa if pa is not None and math.isfinite(pa) else None


def better_sanity_baseline(metrics: MetricsTables, setting: str) -> tuple[str, float] | None:
    """(name, raw PA) of the sanity baseline with the higher static PA in `setting`; None if neither ran."""
    run = [(b, pa) for b in paper.SANITY_BASELINES if (pa := _static_pa(metrics, b, setting)) is not None]
    return max(run, key=lambda x: x[1]) if run else None


def main_table(metrics: MetricsTables) -> pd.DataFrame:
    """Table 2: every main variant and the sanity baselines in both settings, all metrics.

    A learned row whose static PA is not above the better sanity baseline's
    gets ``SANITY_MARK`` after its name and the reason in column "Note".
    """
    rows = []
    for setting in ("standard", "gt_order"):
        best = better_sanity_baseline(metrics, setting)
        for variant in [*paper.MAIN_VARIANTS, *paper.SANITY_BASELINES]:
            frame = metrics.get((variant, setting))
            agg = aggregate(frame) if frame is not None else {}
            ref = paper.MAIN.get((setting, variant), {})
            row = {"Setting": paper.SETTING_LABELS[setting], "Model": paper.label(variant)}
            for m in _MAIN_HEADERS:
                if m in ("macd", "mfcd"):
                    continue
                if m.startswith("kd") and setting == "gt_order":
                    row[_MAIN_HEADERS[m]] = "-"  # the order is given
                else:
                    row[_MAIN_HEADERS[m]] = cell(m, agg.get(m), ref.get(m), frame is not None)
            row[SIM_ASSEMBLIES] = _sim_assemblies(agg)
            row["Note"] = ""
            pa = _static_pa(metrics, variant, setting)
            if variant not in paper.SANITY_BASELINES and best is not None and pa is not None and pa <= best[1]:
                row["Model"] += f" {SANITY_MARK}"
                row["Note"] = (f"{SANITY_MARK} does not beat the better sanity baseline "
                               f"({best[0]} PA {number('pa', display_value('pa', best[1]))} %)")
            rows.append(row)
    return pd.DataFrame(rows)


def _sim_assemblies(agg: dict) -> str:
    """"n of m": the assemblies behind the simulated metrics of a row and those behind its static ones; "-" if not simulated."""
    n, m = agg.get("n_sim_assemblies"), agg.get("n_assemblies")
    if n is None or m is None or not (math.isfinite(n) and math.isfinite(m)):
        return "-"
    return f"{int(n)} of {int(m)}"


def sim_subset_note(main: pd.DataFrame) -> str:
    """The main table's caption sentence on a simulated subset (``sim.max_assemblies``), from its
    SIM_ASSEMBLIES column (as written, or read back from CSV); "" when every row simulated all."""
    if SIM_ASSEMBLIES not in main.columns:
        return ""
    pairs = sorted({(int(a), int(b)) for a, b in main[SIM_ASSEMBLIES].astype(str).str.extract(r"^(\d+) of (\d+)$").dropna().values
                    if int(a) < int(b)})
    if not pairs:
        return ""
    subsets = " / ".join(f"{n} of the {m}" for n, m in pairs)
    totals = " / ".join(sorted({str(m) for _, m in pairs}, key=int))
    return (f"Simulated metrics (sim PA / SR, seated PA / SR, seat dist, ACD / FCD and their executed quartiles) on a seeded subset of {subsets} test assemblies "
            f"(sim.max_assemblies; column {SIM_ASSEMBLIES}); static metrics on all {totals}.")


def sanity_callout(main: pd.DataFrame) -> str:
    """One sentence on the learned rows of a main table (as written, or read back from CSV) marked by ``main_table``."""
    marked = main[main.Model.str.endswith(SANITY_MARK)]
    if len(marked):
        items = "; ".join(f"{r.Model.removesuffix(SANITY_MARK).strip()} ({r.Setting}): PA {r['PA (%)']}, {r.Note.removeprefix(SANITY_MARK).strip()}"
                          for _, r in marked.iterrows())
        return f"{SANITY_MARK} Learned models whose static PA does not beat the better sanity baseline: {items}."
    baselines = main[main.Model.isin([paper.label(b) for b in paper.SANITY_BASELINES])]
    if baselines["PA (%)"].str.startswith(NOT_RUN).all():
        return "The sanity baselines were not run; no learned model was compared with them."
    return "Every learned model that was run beats the better sanity baseline on static PA."


def category_table(metrics: MetricsTables, categories: list[str] | None = None) -> pd.DataFrame:
    """Appendix: mACD, mFCD and simulated PA per trajectory category, ours vs ManualPA and the sanity baselines.

    Row "All" takes the whole split's median ACD / FCD and simulated PA (as the
    paper does); the category rows pool that category's parts.
    """
    categories = categories or paper.CATEGORY_ORDER
    models = (paper.OURS, paper.BASELINE, *paper.SANITY_BASELINES)
    rows = []
    for setting in ("standard", "gt_order"):
        per_variant = {}
        for variant in models:
            frame = metrics.get((variant, setting))
            if frame is None:
                per_variant[variant] = None
                continue
            cats = by_category(frame)
            values = {c: cats.loc[c].to_dict() for c in cats.index}
            values["all"] = {k: v for k, v in _medians(aggregate(frame)).items() if k in ("macd", "mfcd", "sim_pa")}
            per_variant[variant] = values
        for category in categories:
            row = {"Setting": paper.SETTING_LABELS[setting], "Category": paper.CATEGORY_LABELS.get(category, category)}
            ref = paper.CATEGORY.get((setting, category), {})
            for metric, head in (("macd", "mACD (1e-3)"), ("mfcd", "mFCD (1e-3)"), ("sim_pa", "sim PA (%)")):
                for variant in models:
                    values = per_variant[variant]
                    ours = None if values is None else values.get(category, {}).get(metric)
                    row[f"{head} {paper.label(variant)}"] = cell(metric, ours, ref.get(variant, {}).get(metric), values is not None)
            rows.append(row)
    return pd.DataFrame(rows)


def ablation_table(metrics: MetricsTables, setting: str = paper.ABLATION_SETTING,
                   variants: Sequence[str] | None = None) -> pd.DataFrame:
    """Appendix: loss ablations and loss-weight sensitivity (GT part order).

    With `variants` (the run's variants table) a sensitivity row that table lacks is left out:
    a weight the main model itself takes has no row of its own (``paper.SENSITIVITY_VARIANTS``)."""
    rows = []
    sensitivity = [v for v in paper.SENSITIVITY_VARIANTS if variants is None or v in variants]
    groups = (("Loss ablation", paper.ABLATION_VARIANTS), ("Sensitivity", sensitivity),
              ("Sanity baseline", paper.SANITY_BASELINES))
    for group, members in groups:
        for variant in members:
            frame = metrics.get((variant, setting))
            agg = _medians(aggregate(frame)) if frame is not None else {}
            ref = paper.ABLATION.get(variant, {})
            row = {"Group": group, "Model": paper.label(variant)}
            for m in paper.ABLATION_COLUMNS:
                row[_MAIN_HEADERS[m]] = cell(m, agg.get(m), ref.get(m), frame is not None)
            rows.append(row)
    return pd.DataFrame(rows)


def masked_table(metrics: MetricsTables, setting: str = paper.MASKED_SETTING) -> pd.DataFrame:
    """Appendix: AssemblyDyno and ManualPA with and without masked step diagrams; the sanity baselines read no diagram."""
    rows = []
    for variant, masked in [*paper.MASKED_ROWS, *((b, False) for b in paper.SANITY_BASELINES)]:
        frame = metrics.get((variant, setting))
        agg = aggregate(frame) if frame is not None else {}
        ref = paper.MASKED.get(variant, {})
        model = paper.label(variant.removesuffix("_masked"))
        masked_text = "-" if variant in paper.SANITY_BASELINES else "yes" if masked else "no"
        row = {"Model": model, "Masked": masked_text, "Variant": variant}
        for m in ("scd", "pa", "sr"):
            row[_MAIN_HEADERS[m]] = cell(m, agg.get(m), ref.get(m), frame is not None)
        rows.append(row)
    return pd.DataFrame(rows)


def _algorithm_label(name: str) -> str:
    return paper.ALGORITHM_ALIASES.get(re.sub(r"[^a-z0-9]", "", str(name).lower()), str(name))


def classical_table(planning: pd.DataFrame | None, source: str = "classical planning table") -> pd.DataFrame:
    """Appendix: share of tasks a planner returns any plan for within each time limit.

    `planning` has columns algorithm, time_limit_s, success_rate (a share in
    [0, 1]); None means the experiment was not run. Columns are the union of
    our time limits and the paper's; the paper's algorithms we did not run
    keep their row with ``not run``.
    """
    if planning is not None:
        missing = {"algorithm", "time_limit_s", "success_rate"} - set(planning.columns)
        if missing:
            raise ValueError(f"{source}: missing columns {sorted(missing)}; expected algorithm, time_limit_s, success_rate")
        rates = planning.success_rate.astype(float)
        if ((rates < 0) | (rates > 1)).any():
            raise ValueError(f"{source}: success_rate must be a share in [0, 1], found {rates.min()}..{rates.max()}")
        planning = planning.assign(label=planning.algorithm.map(_algorithm_label), time_limit_s=planning.time_limit_s.astype(float))
    ours_limits = sorted(planning.time_limit_s.unique()) if planning is not None else []
    limits = sorted(set(ours_limits) | {float(t) for t in paper.CLASSICAL_TIME_LIMITS_S})
    labels = list(paper.CLASSICAL) + ([lab for lab in dict.fromkeys(planning.label) if lab not in paper.CLASSICAL] if planning is not None else [])
    rows = []
    for lab in labels:
        ours = planning[planning.label == lab] if planning is not None else pd.DataFrame()
        row = {"Algorithm": lab}
        for t in limits:
            hit = ours[ours.time_limit_s == t] if len(ours) else ours
            ref = paper.CLASSICAL.get(lab, {}).get(int(t) if float(t).is_integer() else t)
            if len(ours) == 0:
                text = NOT_RUN
            elif len(hit) == 0:
                text = NOT_AVAILABLE
            else:
                text = f"{100 * float(hit.success_rate.iloc[0]):.1f}"
            row[f"{t:g} s"] = text if ref is None else f"{text} ({ref:.1f})"
        rows.append(row)
    return pd.DataFrame(rows)


def _is_share(metric: str) -> bool:
    """Named like a share (PA, SR, a rate or a share): shown x 100, in %."""
    return bool(re.search(r"(^|_)(pa|sr|share|rate|stuck|success)(_|$)", metric))


def _metric_value_rows(frame: pd.DataFrame | None, title: str, source: str, paper_values: dict | None = None) -> list[dict]:
    if frame is None:
        return [{"Check": title, "Statistic": "(all)", "Ours": NOT_RUN, "Paper": ""}]
    missing = {"metric", "value"} - set(frame.columns)
    if missing:
        raise ValueError(f"{source}: missing columns {sorted(missing)}; expected metric, value rows")
    rows = []
    for metric, value in zip(frame.metric, frame.value.astype(float)):
        share = _is_share(metric)
        ours = number("", value * 100 if share else value) if not math.isnan(value) else NOT_AVAILABLE
        ref = (paper_values or {}).get(metric)
        rows.append({"Check": title, "Statistic": f"{metric} (%)" if share else metric, "Ours": ours,
                     "Paper": "" if ref is None else number("", ref)})
    return rows


def simulator_table(gt_sim: pd.DataFrame | None, exceptions: pd.DataFrame | None, friction: pd.DataFrame | None = None,
                    postprocess: pd.DataFrame | None = None, sources: dict | None = None) -> pd.DataFrame:
    """Simulator sanity checks: ground-truth replay, friction ablation, physics post-processing.

    gt_sim: METRICS rows of the true trajectories run in the simulator;
    exceptions: GT_SIM_EXCEPTIONS rows; friction and postprocess: (metric, value)
    rows, shares where the name says so (``pa``, ``sr``, ``share``, ``rate``,
    ``stuck``).
    """
    sources = sources or {}
    rows = []
    if gt_sim is None:
        rows.append({"Check": "ground truth in simulator", "Statistic": "(all)", "Ours": NOT_RUN, "Paper": ""})
    else:
        for setting, frame in gt_sim.groupby("setting"):
            agg = aggregate(frame)
            for m, name in (("sim_pa", "simulated PA (%)"), ("sim_sr", "simulated SR (%)"), ("fcd_q50", "median FCD (1e-3)")):
                rows.append({"Check": f"ground truth in simulator ({setting})", "Statistic": name,
                             "Ours": number(m, display_value(m, agg.get(m))), "Paper": ""})
            n_parts = agg.get("n_parts")
            rows.append({"Check": f"ground truth in simulator ({setting})", "Statistic": "parts",
                         "Ours": NOT_AVAILABLE if n_parts is None else f"{int(n_parts)}", "Paper": ""})
    rows.append({"Check": "ground truth in simulator", "Statistic": "true parts failing in simulation",
                 "Ours": NOT_RUN if exceptions is None else f"{len(exceptions)}", "Paper": ""})
    if exceptions is not None and 0 < len(exceptions) <= 10:  # few: name each one
        for e in exceptions.itertuples():
            rows.append({"Check": "ground truth in simulator", "Statistic": f"  {e.assembly_id} step {e.step} ({e.category})",
                         "Ours": e.reason, "Paper": ""})
    elif exceptions is not None and len(exceptions):
        for reason_kind, n in exceptions.reason.map(_reason_kind).value_counts().sort_index().items():
            rows.append({"Check": "ground truth in simulator", "Statistic": f"  failing: {reason_kind}", "Ours": f"{n}", "Paper": ""})
    rows += _metric_value_rows(friction, "friction ablation (paper mu = kf = 0 vs Newton defaults)", sources.get("friction", "friction table"))
    rows += _metric_value_rows(postprocess, "physics post-processing of final poses", sources.get("postprocess", "post-processing table"), paper.POSTPROCESS)
    return pd.DataFrame(rows)


_START_COLUMNS = {
    "n_checked_starts": "Steps",
    "start_intersects": "Start inside placed parts (%)",
    "start_intersects_approach": "Start inside, predicted approach from the true pose (%)",
    "start_intersects_pose": "Start inside, true approach from the predicted pose (%)",
    "start_gap_q25": "Start gap 25% (% size)",
    "start_gap_q50": "Start gap 50% (% size)",
    "start_gap_q75": "Start gap 75% (% size)",
    "n_sim_checked_starts": "Simulated steps",
    "sim_start_intersects": "Simulated: start inside (%)",
    "sim_failed_intersecting_start": "Failed, start inside (%)",
    "sim_failed_clear_start": "Failed, start clear (%)",
    "approach_reach_q50": "Approach reach 50% (% of true)",
    "approach_cos_q50": "Approach cosine 50%",
}
GROUND_TRUTH_LABEL = "Ground truth (replayed)"


def start_table(metrics: MetricsTables, gt_sim: pd.DataFrame | None = None) -> pd.DataFrame:
    """Why rollouts fail (beyond the paper): how often a step's commanded start intersects the parts
    placed before it (``metrics.start_clearance``), how often a rollout fails from such a start
    and from a clear one, and how far out and from which side the predicted start lies against
    the true one (``metrics.approach``, medians over the moving parts); every main variant and
    sanity baseline, the replayed true trajectories first. The start columns cover every evaluated assembly, the failure columns the simulated
    ones; a cell the run has no number for (not simulated, or evaluated without meshes) reads ``n/a``."""
    sources = [("gt_order", GROUND_TRUTH_LABEL, gt_sim[gt_sim.setting == "gt_order"] if gt_sim is not None else None)]
    for setting in ("gt_order", "standard"):
        sources += [(setting, paper.label(v), metrics.get((v, setting))) for v in [*paper.MAIN_VARIANTS, *paper.SANITY_BASELINES]]
    rows = []
    for setting, label, frame in sources:
        agg = aggregate(frame) if frame is not None and len(frame) else {}
        row = {"Setting": paper.SETTING_LABELS[setting], "Model": label}
        for metric, header in _START_COLUMNS.items():
            value = agg.get(metric)
            if frame is None:
                row[header] = NOT_RUN
            elif value is None or math.isnan(value):
                row[header] = NOT_AVAILABLE
            elif metric.startswith("n_"):
                row[header] = f"{int(value)}"
            elif metric.startswith("approach_cos"):
                row[header] = f"{value:.2f}"
            else:
                row[header] = f"{display_value(metric, value):.1f}"
        rows.append(row)
    return pd.DataFrame(rows)


def _reason_kind(reason: str) -> str:
    """Group exception reasons: the numbers of "final chamfer 0.012 > 0.01" differ per part."""
    return re.sub(r"[-+]?\d[\d.eE+-]*", "#", str(reason))


def simulator_settings_table(sim_config: dict | None) -> pd.DataFrame:
    """Appendix: the simulator's most important parameters, ours beside the paper's."""
    sim_config = sim_config or {}
    rows = []
    for name, (description, value) in paper.SIM_SETTINGS.items():
        ours = sim_config.get(name)
        rows.append({"Parameter": name, "Description": description, "Ours": NOT_AVAILABLE if ours is None else f"{ours:g}" if isinstance(ours, (int, float)) else str(ours), "Paper": f"{value:g}"})
    for name in ("solver", "dt", "friction_override", "max_assemblies"):
        if name in sim_config:
            rows.append({"Parameter": name, "Description": "(ours only)", "Ours": str(sim_config[name]), "Paper": ""})
    return pd.DataFrame(rows)


__all__ = ["main_table", "start_table", "category_table", "ablation_table", "masked_table", "classical_table", "simulator_table",
           "better_sanity_baseline", "sanity_callout", "sim_subset_note", "SANITY_MARK", "SIM_ASSEMBLIES",
           "simulator_settings_table", "cell", "number", "NOT_RUN", "NOT_AVAILABLE", "display_scale"]
