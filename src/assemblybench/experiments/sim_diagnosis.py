"""Why simulated success lags static success: the validation split's diagnosis table.

Each case is a set of commanded trajectories that the simulate and evaluate stages ran like
a variant's. A case is named ``<source>/<starts>``:

- source: a model's own predictions (its name), or every final pose the true one with the
  reference model's approach carried onto it (``oracle_predicted``) or with the paper's
  heuristic path (``oracle_heuristic``), both from ``oracle-final-poses``;
- starts: ``as_predicted``, or ``backed_out`` (``back-out-starts``: every start that
  intersects a placed part moved out along its own approach).

A source ``oracle_offset_<r>`` is ``oracle_predicted`` with every final pose after the
base displaced by r times the assembly size in a seeded random direction
(``oracle-final-poses --offset``), and ``oracle_heuristic_offset_<r>`` the heuristic's path
from the same displaced poses: the precision curve, how far from the true poses the
simulator still accepts each motion (``precision_figure``).

Per case (``diagnosis_rows``): static PA, simulated PA and SR, the share of simulated starts
inside placed parts, the starts the back-out moved, how far the statically correct parts'
final positions are from the true ones (``final_offsets``: PA's chamfer threshold admits
offsets many times the fits' clearance), and the parts that are correct statically but end
outside PA's threshold in Newton without blowing up (stopped by contact), with how far their
last simulated position is from the commanded final one (% of the assembly's longest side).
``comparison_rows`` pairs the reference source with each other source of the same final
poses and starts over the assemblies both ran.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..io import schema
from ..report.generalisation import write_figure
from ..report.results import aggregate, per_assembly, per_part
from ..report.seeds import paired_assemblies
from ..report.tables import to_markdown

STARTS = ("as_predicted", "backed_out")
ORACLE_SOURCES = ("oracle_predicted", "oracle_heuristic")  # oracle-final-poses --approach predicted / heuristic
OFFSET_PREFIX = "oracle_offset_"  # + the offset: oracle_predicted with displaced final poses
HEURISTIC_OFFSET_PREFIX = "oracle_heuristic_offset_"  # + the offset: oracle_heuristic with them


def offset_source(offset: float, approach: str = "predicted") -> str:
    """The source name of the true final poses displaced by `offset` (a share of the size) with
    the reference's motion (`approach` predicted) or the heuristic's path."""
    return f"{HEURISTIC_OFFSET_PREFIX if approach == 'heuristic' else OFFSET_PREFIX}{offset:g}"


def _displaced_prefix(source: str) -> str | None:
    return next((p for p in (OFFSET_PREFIX, HEURISTIC_OFFSET_PREFIX) if source.startswith(p)), None)


def source_offset(source: str) -> float:
    """The displacement of a source's final poses from the true ones (share of the size): 0 for
    the oracles, r for ``oracle_offset_<r>`` and ``oracle_heuristic_offset_<r>``, NaN for a
    model's own predictions."""
    if source in ORACLE_SOURCES:
        return 0.0
    prefix = _displaced_prefix(source)
    if prefix:
        try:
            return float(source[len(prefix):])
        except ValueError:
            raise ValueError(f"source {source!r}: expected {prefix}<share of the size>") from None
    return float("nan")


def is_heuristic(source: str) -> bool:
    """Whether a source commands the heuristic's path (from true or displaced final poses)."""
    return source == "oracle_heuristic" or source.startswith(HEURISTIC_OFFSET_PREFIX)


@dataclass(frozen=True)
class Case:
    """The tables of one simulated case; `moves` only for backed-out starts."""

    metrics: pd.DataFrame
    rollouts: pd.DataFrame
    predictions: pd.DataFrame
    moves: pd.DataFrame | None = None


def split_case(name: str) -> tuple[str, str]:
    """``source/starts`` -> (source, starts), with a clear error for another form."""
    source, sep, starts = name.partition("/")
    if not sep or not source or starts not in STARTS:
        raise ValueError(f"case {name!r}: expected SOURCE/STARTS with STARTS one of {STARTS}")
    return source, starts


def final_poses_of(source: str) -> str:
    offset = source_offset(source)
    if np.isnan(offset):
        return "predicted"
    return "true" if offset == 0 else "true, displaced"


def _final_positions(frame: pd.DataFrame) -> pd.DataFrame:
    """The last pose's translation of every (assembly, part)."""
    last = frame.loc[frame.groupby(["assembly_id", "part_id"]).k.idxmax()]
    return last.set_index(["assembly_id", "part_id"])[["tx", "ty", "tz"]]


def stopped_by_contact(case: Case, scales: pd.Series) -> pd.Series:
    """Distance (share of the assembly size) from each stopped part's last simulated position to its
    commanded final one; stopped: correct statically, not correct in simulation, not blown up."""
    static = per_part(case.metrics, "part_correct")
    sim = per_part(case.metrics, "sim_part_correct")
    failed = per_part(case.metrics, "sim_failed")
    both = pd.concat([static.rename("static"), sim.rename("sim"), failed.rename("failed")], axis=1, join="inner")
    stopped = both.index[(both.static == 1) & (both.sim == 0) & (both.failed == 0)]
    executed = _final_positions(case.rollouts[case.rollouts.setting == "gt_order"])
    commanded = _final_positions(case.predictions[case.predictions.setting == "gt_order"])
    stopped = stopped.intersection(executed.index).intersection(commanded.index)
    gap = np.linalg.norm(executed.loc[stopped].to_numpy() - commanded.loc[stopped].to_numpy(), axis=1)
    scale = scales.reindex(stopped.get_level_values("assembly_id")).to_numpy()
    return pd.Series(gap * scale, index=stopped, name="distance")


def final_offsets(predictions: pd.DataFrame, trajectories: pd.DataFrame, parts: pd.DataFrame) -> pd.Series:
    """Distance (metres) from each part's commanded final position to the nearest true final
    position among the parts identical to it (its group), since PA's matching lets identical
    parts trade places."""
    commanded = _final_positions(predictions[predictions.setting == "gt_order"])
    true = _final_positions(trajectories).join(parts.set_index(["assembly_id", "part_id"]).group_id)
    groups = {key: rows[["tx", "ty", "tz"]].to_numpy() for key, rows in
              true.reset_index().groupby(["assembly_id", "group_id"])}
    group_of = true.group_id
    out = {}
    for (aid, pid), position in commanded.iterrows():
        if (aid, pid) in group_of.index:
            candidates = groups[(aid, group_of.loc[(aid, pid)])]
            out[(aid, pid)] = float(np.min(np.linalg.norm(candidates - position.to_numpy(), axis=1)))
    return pd.Series(out, name="offset", dtype=float)


def diagnosis_rows(cases: dict[str, Case], scales: pd.Series, offsets: dict[str, pd.Series] | None = None) -> pd.DataFrame:
    """One row per case (module docstring); shares in [0, 1], distances as shares of the assembly
    size. With `offsets` (case -> ``final_offsets``), also the statically correct parts' median
    offset from their true final position, in mm and as a share of the size, and the share of
    them within 1 mm."""
    rows = []
    for name, case in cases.items():
        source, starts = split_case(name)
        agg = aggregate(case.metrics)
        sim_sr = per_assembly(case.metrics, "sim_sr")
        correct = per_part(case.metrics, "part_correct")
        static_correct = int((correct == 1).sum())
        stopped = stopped_by_contact(case, scales)
        offset = pd.Series(dtype=float)
        if offsets is not None and name in offsets:
            offset = offsets[name].reindex(correct.index[correct == 1]).dropna()
        offset_share = offset * scales.reindex(offset.index.get_level_values(0)).to_numpy()
        moved = case.moves[case.moves.moved_by > 0] if case.moves is not None else None
        rows.append({
            "source": source, "final_poses": final_poses_of(source), "offset": source_offset(source), "starts": starts,
            "n_assemblies": int(len(sim_sr)), "n_parts": int(agg.get("n_parts", np.nan)),
            "pa": agg.get("pa", np.nan), "sim_pa": agg.get("sim_pa", np.nan),
            "sim_sr": agg.get("sim_sr", np.nan), "n_sim_assembled": int((sim_sr == 1).sum()),
            "sim_start_intersects": agg.get("sim_start_intersects", np.nan),
            "n_starts_moved": int(len(moved)) if moved is not None else 0,
            "n_starts_checked": int(len(case.moves)) if case.moves is not None else 0,
            "moved_by_q50": float(moved.moved_by.median()) if moved is not None and len(moved) else np.nan,
            "n_static_correct": static_correct, "n_stopped": int(len(stopped)),
            "stopped_distance_q50": float(stopped.median()) if len(stopped) else np.nan,
            "stopped_distance_q25": float(stopped.quantile(0.25)) if len(stopped) else np.nan,
            "stopped_distance_q75": float(stopped.quantile(0.75)) if len(stopped) else np.nan,
            "correct_offset_q50_mm": 1000 * float(offset.median()) if len(offset) else np.nan,
            "correct_offset_q50": float(offset_share.median()) if len(offset) else np.nan,
            "correct_within_1mm": float((offset <= 1e-3).mean()) if len(offset) else np.nan,
        })
    return pd.DataFrame(rows)


def comparison_rows(cases: dict[str, Case], reference: str, level: float = 0.95, n_resamples: int = 1000,
                    seed: int = 0) -> pd.DataFrame:
    """The reference source against every other source of the same final poses and starts: with
    true final poses ``oracle_predicted``, with displaced ones the reference's motion on them
    against the heuristic's, and also ``oracle_predicted`` against the reference's motion on the
    displaced poses. Paired sim PA difference with its bootstrap
    interval, the assemblies only one of the two assembled, and the sign test on those."""
    rows = []
    for name, case in cases.items():
        source, starts = split_case(name)
        if source.startswith(HEURISTIC_OFFSET_PREFIX):  # against the reference's motion on the same poses
            ref_source = offset_source(source_offset(source))
        elif np.isfinite(source_offset(source)):
            ref_source = "oracle_predicted"
        else:
            ref_source = reference
        ref_name = f"{ref_source}/{starts}"
        if source == ref_source or ref_name not in cases:
            continue
        runs = [(0, ref_source, cases[ref_name].metrics), (0, source, case.metrics)]
        pair = paired_assemblies(runs, ref_source, "gt_order", level, n_resamples, seed).iloc[0]
        rows.append({"reference": ref_source, "other": source, "final_poses": final_poses_of(source), "starts": starts,
                     "n_sim_pairs": int(pair["n_sim_pairs"]), "sim_pa_diff": pair["sim_pa_diff"],
                     "sim_pa_diff_lo": pair["sim_pa_diff_lo"], "sim_pa_diff_hi": pair["sim_pa_diff_hi"],
                     "sim_sr_only_reference": int(pair["sim_sr_only_reference"]),
                     "sim_sr_only_other": int(pair["sim_sr_only_model"]), "sim_sr_sign_p": pair["sim_sr_sign_p"]})
    return pd.DataFrame(rows)


def read_case(metrics: str, rollouts: str, predictions: str, moves: str | None) -> Case:
    return Case(metrics=schema.read_table(metrics, schema.METRICS),
                rollouts=schema.read_table(rollouts, schema.ROLLOUTS),
                predictions=schema.read_table(predictions, schema.PREDICTIONS),
                moves=pd.read_csv(moves) if moves else None)


# ---------------------------------------------------------------- presentation

def _label(source: str, labels: dict[str, str]) -> str:
    if is_heuristic(source):
        return "heuristic"
    if source == "oracle_predicted" or source.startswith(OFFSET_PREFIX):
        return labels.get("reference", "reference")
    return labels.get(source, source)


def _pct(value: float) -> str:
    return "n/a" if not np.isfinite(value) else f"{100 * value:.1f}"


def _comparison(reference: str, other: str, labels: dict[str, str]) -> str:
    if other.startswith(OFFSET_PREFIX):  # the same motion on the true and on the displaced poses
        return f"{_label(reference, labels)}: true - displaced poses"
    return f"{_label(reference, labels)} - {_label(other, labels)}"


def _poses(final_poses: str, offset: float) -> str:
    return f"true + {100 * offset:g} % of size" if final_poses == "true, displaced" else final_poses


def diagnosis_markdown(rows: pd.DataFrame, comparisons: pd.DataFrame, labels: dict[str, str], level: float) -> str:
    """The two tables as Markdown, each under a sentence on what its columns are."""
    shown = pd.DataFrame({
        "Final poses": [_poses(p, r) for p, r in zip(rows.final_poses, rows.offset)],
        "Trajectory": [_label(s, labels) for s in rows.source],
        "Starts": rows.starts.str.replace("_", " "),
        "static PA (%)": rows.pa.map(_pct),
        "sim PA (%)": rows.sim_pa.map(_pct),
        "sim SR": [f"{a} of {n}" for a, n in zip(rows.n_sim_assembled, rows.n_assemblies)],
        "simulated starts inside placed parts (%)": rows.sim_start_intersects.map(_pct),
        "starts moved": [f"{m} of {c}" if s == "backed_out" else "-"
                         for m, c, s in zip(rows.n_starts_moved, rows.n_starts_checked, rows.starts)],
        "statically correct, stopped in sim": [f"{s} of {c}" for s, c in zip(rows.n_stopped, rows.n_static_correct)],
        "statically correct: offset 50% (mm / % size)": [
            "-" if not np.isfinite(mm) else f"{mm:.1f} / {100 * share:.1f}"
            for mm, share in zip(rows.correct_offset_q50_mm, rows.correct_offset_q50)],
        "statically correct within 1 mm (%)": rows.correct_within_1mm.map(_pct),
        "stopped: distance 25/50/75% (% size)": [
            "-" if not np.isfinite(b) else f"{100 * a:.1f} / {100 * b:.1f} / {100 * c:.1f}"
            for a, b, c in zip(rows.stopped_distance_q25, rows.stopped_distance_q50, rows.stopped_distance_q75)],
    })
    text = [to_markdown(shown)]
    if len(comparisons):
        paired = pd.DataFrame({
            "Final poses": [_poses(p, source_offset(o)) for p, o in zip(comparisons.final_poses, comparisons.other)],
            "Starts": comparisons.starts.str.replace("_", " "),
            "Comparison": [_comparison(r, o, labels) for r, o in zip(comparisons.reference, comparisons.other)],
            f"sim PA difference (points) [{level:.0%} CI]": [
                f"{100 * d:+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}]"
                for d, lo, hi in zip(comparisons.sim_pa_diff, comparisons.sim_pa_diff_lo, comparisons.sim_pa_diff_hi)],
            "assembled by one only": [f"{a} against {b}" for a, b in
                                      zip(comparisons.sim_sr_only_reference, comparisons.sim_sr_only_other)],
            "sign test p": comparisons.sim_sr_sign_p.map(lambda p: f"{p:.2f}"),
        })
        text.append(to_markdown(paired))
    return "\n".join(text)


def diagnosis_figure(rows: pd.DataFrame, labels: dict[str, str], path_stem: Path) -> list[Path]:
    """Simulated PA of every case, grouped by final poses and trajectory, starts as predicted
    and backed out side by side, with each bar's assembled count on it and the group's static
    PA as a dashed line; the displaced true poses are ``precision_figure``'s. Writes .png and .pdf."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = rows[rows.final_poses != "true, displaced"]
    groups = list(dict.fromkeys(zip(rows.final_poses, rows.source)))
    fig, ax = plt.subplots(figsize=(1.6 * len(groups) + 2, 3.4))
    width = 0.38
    for j, starts in enumerate(STARTS):
        for i, (poses, source) in enumerate(groups):
            row = rows[(rows.source == source) & (rows.starts == starts)]
            if row.empty:
                continue
            r = row.iloc[0]
            x = i + (j - 0.5) * width
            ax.bar(x, 100 * r.sim_pa, width, color=("tab:blue", "tab:orange")[j],
                   label=starts.replace("_", " ") if i == 0 else None)
            ax.text(x, 100 * r.sim_pa + 1, f"{r.n_sim_assembled}/{r.n_assemblies}", ha="center", fontsize=7)
    for i, (poses, source) in enumerate(groups):  # what the same final poses score without the simulator
        static = rows[rows.source == source].pa.iloc[0]
        ax.hlines(100 * static, i - width, i + width, colors="black", linestyles="--",
                  label="static PA" if i == 0 else None)
    ax.set_xticks(range(len(groups)),
                  [f"{_label(s, labels)}\n({p} final poses)" for p, s in groups], fontsize=7)
    ax.set_ylabel("simulated PA (%), GT order")
    ax.set_ylim(0, 105)  # room above the true poses' 100 % static PA
    ax.grid(axis="y", alpha=0.3)
    ax.legend(title="starts", fontsize=7, title_fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    return write_figure(fig, path_stem)


def precision_figure(rows: pd.DataFrame, labels: dict[str, str], path_stem: Path) -> list[Path]:
    """Simulated PA and SR of the reference's motion (solid) and, where the rows have them, the
    heuristic's path (dashed) on the true final poses displaced by each offset (log axis;
    undisplaced at the left edge), static PA dash-dotted, and each model's median offset of its
    statically correct parts (starts as predicted) as a dotted vertical line. Writes .png and
    .pdf."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    oracles = rows[(rows.final_poses != "predicted") & (rows.starts == "as_predicted")].sort_values("offset")
    heuristic = oracles.source.map(is_heuristic)
    curve = oracles[~heuristic]
    if curve.empty:
        raise ValueError("precision figure: no oracle_predicted or oracle_offset_* case with starts as predicted")
    displaced = curve[curve.offset > 0]
    left = 0.5 * displaced.offset.min() if len(displaced) else 1e-3  # where the undisplaced poses are drawn
    x = 100 * oracles.offset.where(oracles.offset > 0, left)  # % of the size, aligned with `oracles`
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for frame, style, name in ((curve, "-", _label("oracle_predicted", labels)), (oracles[heuristic], "--", "heuristic")):
        if frame.empty:
            continue
        ax.plot(x[frame.index], 100 * frame.sim_pa, "o" + style, color="tab:blue", label=f"sim PA, {name}'s motion")
        ax.plot(x[frame.index], 100 * frame.n_sim_assembled / frame.n_assemblies, "s" + style, color="tab:green",
                label=f"sim SR, {name}'s motion")
    ax.plot(x[curve.index], 100 * curve.pa, "k-.", lw=1, label="static PA")
    models = rows[(rows.final_poses == "predicted") & (rows.starts == "as_predicted")].dropna(subset=["correct_offset_q50"])
    for i, r in enumerate(models.itertuples()):
        ax.axvline(100 * r.correct_offset_q50, color=f"C{3 + i}", lw=1, ls=":",
                   label=f"{_label(r.source, labels)}: median offset of its correct parts")
    ax.set_xscale("log")
    ticks = [100 * left, *(100 * displaced.offset)]
    ax.set_xticks(ticks, ["0", *[f"{t:g}" for t in 100 * displaced.offset]])
    ax.minorticks_off()
    ax.set_xlim(0.7 * ticks[0], 1.6 * max([ticks[-1], *(100 * models.correct_offset_q50.to_numpy())]))
    ax.set_xlabel("true final poses displaced by (% of the assembly size)")
    ax.set_ylabel("% (GT order, validation)")
    ax.set_ylim(0, 105)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2)
    fig.tight_layout()
    return write_figure(fig, path_stem)
