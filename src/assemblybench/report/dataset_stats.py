"""Dataset statistics beside the paper's (its Figure 2, column 1) as a table and a figure."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..io import schema  # noqa: E402
from .tables import write_tables  # noqa: E402

CATEGORIES = ["stationary", "translational", "rotational", "insertion", "insert+rotate"]
# The paper's numbers (AssemblyBench, Section 3.1 and Appendix C)
PAPER = {
    "assemblies": "2789", "parts per assembly (mean)": "6.7", "parts per assembly (range)": "2-20",
    "rotational parts (%)": "5.84", "insertion parts (%)": "5.42", "insert+rotate parts": "58",
}
# Results are what a run computes, not how fast: the planner's wall times (the paper's "6.7 s mean, 57.5 % within
# 30 s" for ATA) are compared with ours in the bench tables (bench/dataset.py), not in this table; the figure's
# planner-time panel draws the run's own wall-clock `plan_time_s`, which no number is computed from


def dataset_statistics(assemblies: pd.DataFrame, steps: pd.DataFrame, rejects: pd.DataFrame) -> pd.DataFrame:
    """One row per statistic: ours beside the paper's where it reports one. No wall time enters: the planned
    share is of the assemblies the planner tried (accepted + ``planner:`` rejects), within its expansion budget."""
    n = assemblies.n_parts
    shares = steps.category.value_counts()
    total = max(len(steps), 1)
    planner_failed = rejects[rejects.reason.astype(str).str.startswith("planner:")].assembly_id.nunique()
    n_tried = len(assemblies) + int(planner_failed)
    rows = {
        "assemblies": f"{len(assemblies)}",
        "rejected assemblies": f"{rejects.assembly_id.nunique()}",
        "parts (total)": f"{int(n.sum())}",
        "parts per assembly (mean)": f"{n.mean():.2f}" if len(n) else "",
        "parts per assembly (range)": f"{n.min()}-{n.max()}" if len(n) else "",
        "splits (train/val/test)": "/".join(str(int((assemblies.split == s).sum())) for s in ("train", "val", "test")),
        **{f"{c} parts (%)": f"{100 * shares.get(c, 0) / total:.2f}" for c in CATEGORIES},
        "insert+rotate parts": f"{int(shares.get('insert+rotate', 0))}",
        # counted in expansions, so the same on every machine; planning wall times are in the bench tables
        "planned within the expansion budget (%)": f"{100 * len(assemblies) / n_tried:.1f}" if n_tried else "",
    }
    return pd.DataFrame({"statistic": list(rows), "ours": list(rows.values()),
                         "paper": [PAPER.get(k, "") for k in rows]})


def plot_dataset_statistics(assemblies: pd.DataFrame, steps: pd.DataFrame, path: str | Path) -> None:
    """Parts-per-assembly histogram, category shares, planning-time distribution, families."""
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
    ax = axes[0]
    bins = np.arange(1.5, max(20, int(assemblies.n_parts.max() if len(assemblies) else 2)) + 1.5)
    ax.hist(assemblies.n_parts, bins=bins, color="#4c72b0", edgecolor="white")
    ax.axvline(6.7, color="k", ls="--", lw=1, label="paper mean 6.7")
    if len(assemblies):
        ax.axvline(assemblies.n_parts.mean(), color="#c44e52", lw=1.5, label=f"ours {assemblies.n_parts.mean():.1f}")
    ax.set(xlabel="parts per assembly", ylabel="assemblies", title="Number of steps")
    ax.legend(frameon=False, fontsize=8)

    ax = axes[1]
    share = steps.category.value_counts(normalize=True).reindex(CATEGORIES, fill_value=0) * 100
    ax.barh(CATEGORIES, share.values, color="#55a868")
    for y, v in enumerate(share.values):
        ax.text(v, y, f" {v:.1f} %", va="center", fontsize=8)
    ax.set(xlabel="share of parts (%)", title="Trajectory categories")
    ax.invert_yaxis()

    ax = axes[2]
    t = np.sort(assemblies.plan_time_s.to_numpy())
    if len(t):
        ax.step(t, np.arange(1, len(t) + 1) / len(t) * 100, where="post", label="ours")
    ata = {1: 4.6, 5: 21.8, 30: 57.5, 120: 81.8}
    ax.plot(list(ata), list(ata.values()), "ko--", ms=4, lw=1, label="Assemble-Them-All (paper)")
    ax.set(xscale="log", xlabel="planning time per assembly (s)", ylabel="planned within (%)", title="Planner time", ylim=(0, 100))
    ax.legend(frameon=False, fontsize=8)

    ax = axes[3]
    fam = assemblies.family.value_counts().sort_index()
    ax.barh(fam.index, fam.values, color="#8172b2")
    ax.set(xlabel="assemblies", title="Families")
    ax.tick_params(axis="y", labelsize=7)
    ax.invert_yaxis()

    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    fig.savefig(path.with_suffix(".pdf"))
    plt.close(fig)


def write_dataset_stats(dataset_dir: str | Path, table: str | Path, csv: str | Path, figure: str | Path) -> None:
    root = Path(dataset_dir)
    assemblies = schema.read_table(root / "assemblies.parquet", schema.ASSEMBLIES)
    steps = schema.read_table(root / "steps.parquet", schema.STEPS)
    rejects = schema.read_table(root / "rejects.parquet", schema.REJECTS)
    write_tables(dataset_statistics(assemblies, steps, rejects), table, csv, title="Dataset statistics")
    plot_dataset_statistics(assemblies, steps, figure)
