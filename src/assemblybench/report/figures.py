"""The paper's figures from our tables (matplotlib, Agg; each saved as PNG and PDF).

Every builder takes frames (or a dict of METRICS frames) and an output path
ending in ``.png``; the PDF goes beside it. Colours follow the paper:
AssemblyDyno red, ManualPA blue; predicted trajectories orange, simulated green.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..geometry.transforms import apply_pose  # noqa: E402
from ..io import schema  # noqa: E402
from . import paper_numbers as paper  # noqa: E402
from .results import bin_labels, by_frame, by_step_bin, display_scale, per_part  # noqa: E402

COLOURS = {paper.OURS: "#d62728", paper.BASELINE: "#1f77b4"}
PREDICTED, SIMULATED = "#ff7f0e", "#2ca02c"


def save(fig: plt.Figure, path: str | Path) -> list[Path]:
    """Save as PNG (150 dpi) and PDF beside it; close the figure."""
    path = Path(path).with_suffix(".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    fig.savefig(path.with_suffix(".pdf"), bbox_inches="tight")
    plt.close(fig)
    return [path, path.with_suffix(".pdf")]


def _empty(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


def plot_steps(metrics: dict, path: str | Path, variants=(paper.OURS, paper.BASELINE), bin_edges: list[int] | None = None,
               level: float = 0.95) -> list[Path]:
    """PA and SR vs number of steps: static (dashed) and simulated (solid), with their confidence
    bands, both settings.

    `metrics` maps (variant, setting) to METRICS frames; `bin_edges` (the
    metrics config's step_bin_edges) only labels the bins; `level` (metrics.ci_level, at
    which the evaluate stage made the bands) only labels the bands.
    """
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, sharey=True)
    all_bins = set()
    for r, setting in enumerate(("gt_order", "standard")):
        for c, metric in enumerate(("pa", "sr")):
            ax = axes[r, c]
            drawn = False
            for variant in variants:
                frame = metrics.get((variant, setting))
                if frame is None:
                    continue
                bins = by_step_bin(frame)
                for prefix, style in (("", "--"), ("sim_", "-")):
                    col = f"{prefix}{metric}_by_n_steps"
                    if col not in bins:
                        continue
                    s = display_scale(col)
                    x = bins.index.to_numpy(float)
                    all_bins.update(bins.index)
                    ax.plot(x, bins[col] * s, style, color=COLOURS.get(variant), marker="o", ms=3,
                            label=f"{paper.label(variant)}, {'simulated' if prefix else 'final pose'}")
                    if f"{col}_lo" in bins and f"{col}_hi" in bins:
                        ax.fill_between(x, bins[f"{col}_lo"] * s, bins[f"{col}_hi"] * s, color=COLOURS.get(variant), alpha=0.12, lw=0)
                    drawn = True
            if not drawn:
                _empty(ax, "not run")
            ax.set_title(f"{metric.upper()}, {paper.SETTING_LABELS[setting]}")
            ax.set_ylim(-2, 102)
            ax.grid(alpha=0.3)
    for c in range(2):
        axes[1, c].set_xlabel("number of steps")
        axes[c, 0].set_ylabel("%")
    if all_bins:
        ticks = sorted(all_bins)
        edges = sorted(bin_edges) if bin_edges else ticks
        names = dict(zip(edges, bin_labels(edges)))
        for ax in axes[1]:
            ax.set_xticks(ticks, [names.get(t, str(t)) for t in ticks])
    handles, labels = [], []
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=2, frameon=False, bbox_to_anchor=(0.5, -0.04))
    fig.suptitle(f"Performance as a function of the number of steps (bands: {100 * level:g} % CI)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return save(fig, path)


def plot_translation_error(metrics: dict, path: str | Path, variant: str = paper.OURS) -> list[Path]:
    """Median translation error vs trajectory frame, predicted (orange) and simulated (green), 25-75 % bands."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for ax, setting in zip(axes, ("gt_order", "standard")):
        frame = metrics.get((variant, setting))
        bands = by_frame(frame) if frame is not None else pd.DataFrame()
        drawn = False
        for name, colour, label in (("pred", PREDICTED, "predicted"), ("sim", SIMULATED, "simulated")):
            cols = [f"trans_err_{name}_q{q}" for q in (25, 50, 75)]
            if not all(c in bands for c in cols):
                continue
            k = bands.index.to_numpy(float) + 1  # the paper counts frames from 1
            ax.plot(k, bands[cols[1]], color=colour, lw=2, label=f"{label} (median)")
            ax.fill_between(k, bands[cols[0]], bands[cols[2]], color=colour, alpha=0.2, lw=0, label=f"{label} (25-75 %)")
            drawn = True
        if not drawn:
            _empty(ax, "not run")
        else:
            ax.legend(frameon=False, fontsize=8)
        ax.set(title=f"{paper.label(variant)}, {paper.SETTING_LABELS[setting]}", xlabel="trajectory frame")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("translation error (normalised units)")
    fig.tight_layout()
    return save(fig, path)


def approach_points(frame: pd.DataFrame | None) -> pd.DataFrame:
    """One row per moving part of a METRICS frame: true approach length, reach and whether the
    commanded start intersects a placed part (``metrics.approach``, ``metrics.start_clearance``);
    empty where the frame has no approach rows."""
    if frame is None or not frame.metric.isin(("approach_length", "approach_reach")).any():
        return pd.DataFrame(columns=["approach_length", "approach_reach", "start_inside"])
    table = pd.concat({m: per_part(frame, m) for m in ("approach_length", "approach_reach")}, axis=1).dropna()
    gap = per_part(frame, "start_gap").reindex(table.index)  # NaN: start not checked, so not inside
    return table.assign(start_inside=(gap <= 0).to_numpy())


REACH_LIMITS = (-50.0, 200.0)  # % of the true approach; points beyond are drawn on the border


def plot_approach(metrics: dict, path: str | Path, variants=paper.MAIN_VARIANTS, setting: str = "gt_order") -> list[Path]:
    """Reach of each predicted approach (share of the true approach covered along its direction)
    against the true approach's length, one panel per variant; red where the start intersects a
    placed part. A model that brings every part in from about the same distance traces a
    falling curve: it stops short on long approaches."""
    fig, axes = plt.subplots(1, len(variants), figsize=(3.2 * len(variants), 3.4), sharey=True, squeeze=False)
    for ax, variant in zip(axes[0], variants):
        points = approach_points(metrics.get((variant, setting)))
        ax.set_title(paper.label(variant), fontsize=10)
        if points.empty:
            _empty(ax, "not run")
            continue
        length = 100 * points.approach_length.to_numpy(float)
        reach = np.clip(100 * points.approach_reach.to_numpy(float), *REACH_LIMITS)
        inside = points.start_inside.to_numpy(bool)
        ax.scatter(length[~inside], reach[~inside], s=9, color="0.55", alpha=0.7, lw=0, label="start clear")
        ax.scatter(length[inside], reach[inside], s=9, color=COLOURS[paper.OURS], alpha=0.7, lw=0, label="start inside")
        ax.axhline(100, color="k", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.set(xlabel="true approach (% of size)", ylim=(REACH_LIMITS[0] - 5, REACH_LIMITS[1] + 5))
        ax.text(0.03, 0.97, f"median reach {np.median(100 * points.approach_reach):.0f} %", transform=ax.transAxes,
                va="top", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("reach (% of the true approach)")
    drawn = [ax for ax in axes[0] if ax.collections]
    if drawn:
        drawn[-1].legend(frameon=False, fontsize=8, loc="upper right")
    fig.suptitle(f"How far out the predicted trajectories start ({paper.SETTING_LABELS[setting]}, test split)")
    fig.tight_layout()
    return save(fig, path)


def plot_text_effect(effects: pd.DataFrame, path: str | Path) -> list[Path]:
    """Median CD_NoText - CD_Ours vs CD_NoText per log bin (TEXT_EFFECT rows), absolute and relative."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    if effects is None or effects.empty:
        for ax in axes:
            _empty(ax, "not run")
    else:
        for (setting, variant, ablation), e in effects.groupby(["setting", "variant", "ablation"]):
            e = e.sort_values("bin_centre")
            style = "-" if setting == "gt_order" else "--"
            lab = f"{paper.SETTING_LABELS.get(setting, setting)}"
            axes[0].plot(e.bin_centre * 1e3, e.median_diff * 1e3, style, marker="o", ms=4, color="#d62728", label=lab)
            axes[1].plot(e.bin_centre * 1e3, e.median_rel_diff * 100, style, marker="o", ms=4, color="#9467bd", label=lab)
        for ax in axes:
            ax.axhline(0, color="k", lw=0.8)
            ax.axvline(10, color="0.5", lw=0.8, ls=":")  # the PA threshold, CD = 1e-2
            ax.set_xscale("log")
            ax.set_xlabel("CD without text (1e-3)")
            ax.grid(alpha=0.3)
            ax.legend(frameon=False, fontsize=8)
        axes[0].set_ylabel("median CD_NoText - CD_Ours (1e-3)")
        axes[1].set_ylabel("median relative gain (%)")
    axes[0].set_title("Text effect per part")
    axes[1].set_title("Text effect, relative to CD without text")
    fig.tight_layout()
    return save(fig, path)


def _trajectory_poses(rows: pd.DataFrame, part_ids: list[str]) -> dict[str, np.ndarray]:
    """part_id -> (T, 7) poses of one assembly's PREDICTIONS or ROLLOUTS rows."""
    out = {}
    for pid, r in rows.groupby("part_id"):
        if pid in part_ids:
            out[pid] = r.sort_values("k")[schema.POSE_COLUMNS].to_numpy(float)
    return out


def _equal_axes(ax, points: np.ndarray) -> None:
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-6)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)


def qualitative_frames(T: int) -> tuple[int, ...]:
    """The first, middle and last of T time steps (0, 5, 11 at T = 12)."""
    return tuple(dict.fromkeys((0, (T - 1) // 2, T - 1)))


def plot_qualitative(dataset, poses: pd.DataFrame, steps: pd.DataFrame, manuals_dir: str | Path, assembly_ids: list[str],
                     path: str | Path, max_steps: int = 6, frames: tuple[int, ...] | None = None,
                     max_points: int = 400) -> list[Path]:
    """Manual step diagrams above the predicted (or executed) trajectory of each step.

    Per step: earlier parts at their final poses (grey), the step's part at
    `frames` (default: the first, middle and last of the dataset's T time
    steps) as increasingly opaque point clouds. `dataset` is
    an ``io.dataset.Dataset``; `poses` PREDICTIONS or ROLLOUTS rows of one
    variant and setting; `steps` the manuals' STEPS table (diagram_path
    relative to `manuals_dir`). Parts are shown in the true assembly order.
    """
    manuals_dir = Path(manuals_dir)
    ids = [a for a in assembly_ids if a in set(dataset.ids())]
    n_cols = max(1, min(max_steps, max((dataset.assemblies.set_index("assembly_id").n_parts.get(a, 1) for a in ids), default=1)))
    n_rows = 2 * max(len(ids), 1)
    fig = plt.figure(figsize=(2.6 * n_cols, 2.6 * n_rows))
    if not ids:
        ax = fig.add_subplot(1, 1, 1)
        _empty(ax, "no assembly to show")
        return save(fig, path)
    rng = np.random.default_rng(0)
    for a, aid in enumerate(ids):
        record = dataset.load(aid)
        shown_frames = frames if frames is not None else qualitative_frames(record.trajectories.shape[1])
        pose_by_part = _trajectory_poses(poses[poses.assembly_id == aid], record.part_ids)
        asm_steps = steps[steps.assembly_id == aid].set_index("step")
        clouds = []
        for p in range(record.n_parts):
            pts = record.points[p]
            clouds.append(pts[rng.choice(len(pts), min(max_points, len(pts)), replace=False)])
        world = [apply_pose(record.final_poses()[p], clouds[p]) for p in range(record.n_parts)]
        for j in range(min(n_cols, record.n_parts)):
            ax = fig.add_subplot(n_rows, n_cols, 2 * a * n_cols + j + 1)
            diagram = asm_steps.diagram_path.get(j) if "diagram_path" in asm_steps else None
            if diagram is not None and not pd.isna(diagram) and (manuals_dir / diagram).exists():
                ax.imshow(plt.imread(manuals_dir / diagram), cmap="gray")
                ax.set_xticks([])
                ax.set_yticks([])
            else:
                _empty(ax, "no diagram")
            ax.set_title(f"{aid}, step {j + 1}" if j == 0 else f"step {j + 1}", fontsize=8)
            ax3 = fig.add_subplot(n_rows, n_cols, (2 * a + 1) * n_cols + j + 1, projection="3d")
            shown = []
            for q in range(j):  # earlier parts where the prediction (or the rollout) put them
                pq = pose_by_part.get(record.part_ids[q])
                pts = apply_pose(pq[-1], clouds[q]) if pq is not None and np.isfinite(pq[-1]).all() else world[q]
                ax3.scatter(*pts.T, s=0.5, color="0.6", alpha=0.4, depthshade=False)
                shown.append(pts)
            pj = pose_by_part.get(record.part_ids[j])
            if pj is None or not np.isfinite(pj).all():
                ax3.text2D(0.5, 0.5, "no prediction", ha="center", transform=ax3.transAxes, fontsize=7, color="#a00")
                shown.append(world[j])
            else:
                for i, k in enumerate(shown_frames):
                    k = min(k, len(pj) - 1)
                    pts = apply_pose(pj[k], clouds[j])
                    alpha = 0.2 + 0.8 * i / max(len(shown_frames) - 1, 1)
                    ax3.scatter(*pts.T, s=0.8, color=COLOURS[paper.OURS], alpha=alpha, depthshade=False)
                    shown.append(pts)
            _equal_axes(ax3, np.concatenate(shown + world))
            ax3.set_axis_off()
            ax3.set_box_aspect((1, 1, 1), zoom=1.35)  # 3-D axes leave a wide margin by default
            ax3.set_title(f"{record.categories[j]}", fontsize=7)
    # every assembly of a dataset has the same T, so the last one's frames name them all
    fig.suptitle(f"Trajectories at time steps {', '.join(str(k + 1) for k in shown_frames)} (light to dark)", y=1.0)
    fig.tight_layout()
    return save(fig, path)


def plot_qualitative_missing(path: str | Path, reason: str = "not run: no dataset or no predictions") -> list[Path]:
    """The qualitative figure's placeholder when its inputs are absent."""
    fig, ax = plt.subplots(figsize=(6, 2))
    _empty(ax, reason)
    ax.set_title("Qualitative results")
    return save(fig, path)


def plot_friction(friction: pd.DataFrame | None, path: str | Path) -> list[Path]:
    """The friction ablation's (metric, value) rows as bars (shares in %)."""
    from .result_tables import _is_share

    n = len(friction) if friction is not None else 1
    fig, ax = plt.subplots(figsize=(7, 1.4 + 0.45 * max(n, 1)))
    if friction is None or friction.empty:
        _empty(ax, "not run")
    else:
        names = list(friction.metric)
        values = [v * 100 if _is_share(m) else v for m, v in zip(friction.metric, friction.value.astype(float))]
        y = np.arange(len(names))
        ax.barh(y, values, color=[plt.cm.tab10(i % 10) for i in range(len(names))], height=0.6)
        for yi, v in zip(y, values):
            ax.text(v, yi, f" {v:.1f}", va="center", fontsize=8)
        ax.set_yticks(y, [f"{n} (%)" if _is_share(n) else n for n in names], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("value (shares in %)")
        ax.set_xlim(0, max(max(values) * 1.15, 1e-9))
        ax.grid(axis="x", alpha=0.3)
    ax.set_title("Friction ablation: true trajectories replayed with friction on and off", fontsize=10)
    fig.tight_layout()
    return save(fig, path)


def _curve_frames(curve: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """(title, epoch x component frame) per model of a training curve, long (TRAINING_CURVE) or wide."""
    if {"component", "value", "epoch"} <= set(curve.columns):
        keys = [c for c in ("variant", "model") if c in curve.columns]
        groups = curve.groupby(keys) if keys else [((), curve)]
        out = []
        for key, g in groups:
            key = key if isinstance(key, tuple) else (key,)
            out.append((" / ".join(map(str, key)), g.pivot_table(index="epoch", columns="component", values="value")))
        return out
    numeric = curve.select_dtypes("number").drop(columns=["epoch"], errors="ignore")
    return [("", numeric.set_index(curve["epoch"]) if "epoch" in curve else numeric)]


def plot_training_curves(curves: dict[str, pd.DataFrame], path: str | Path, n_cols: int = 4) -> list[Path]:
    """One panel per (variant, model): every loss term per epoch, validation terms dashed, log scale."""
    panels = []
    for name, curve in curves.items():
        for title, wide in _curve_frames(curve):
            panels.append((title or name, wide))
    n = max(len(panels), 1)
    n_cols = min(n_cols, n)
    n_rows = int(np.ceil(n / n_cols))
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(3.6 * n_cols, 2.8 * n_rows), squeeze=False)
    for ax in axes.flat[len(panels):]:
        ax.set_axis_off()
    if not panels:
        _empty(axes[0, 0], "no training curves")
    for ax, (title, wide) in zip(axes.flat, panels):
        positive = True
        for col in wide.columns:
            values = wide[col].astype(float)
            positive &= bool((values.dropna() > 0).all())
            ax.plot(wide.index, values, "--" if str(col).startswith("val") else "-", lw=1.2, label=str(col))
        if positive and len(wide):
            ax.set_yscale("log")
            ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1, 2, 5)))
            ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
            ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("epoch")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, frameon=False, ncol=2)
    fig.suptitle("Training curves")
    fig.tight_layout()
    return save(fig, path)
