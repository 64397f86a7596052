"""Per-rule times of a run, from the benchmark files Snakemake wrote (``benchmarks/<name>/``).

A job's benchmark file sits at ``<rule folder>/<wildcards>.tsv`` or ``<rule>.tsv``, so its first
path component names the rule, but in the two folders that several rules share (``evaluate/``,
``report/``), where the file's name does (``SHARED_FOLDERS``; a test reads the workflow's
benchmark paths). Jobs of the targets outside the default one (the benchmarks, the seeds and
data-scaling studies, the simulation diagnosis, the validation split, the README block) are
left out, so the table is what `snakemake --cores 2` costs.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

# relative paths (posix) of benchmark files that belong to other targets than the default one
OTHER_TARGETS = ("bench_", "scaling_", "seeds_", "predict_val_split", "evaluate_val_split", "evaluate_static/", "diagnosis/",
                 "report/readme", "report/scaling_table", "report/seeds_table", "report/validation_table",
                 "report/sim_diagnosis_table")
# folders several rules write their benchmark files to: the rule of a file by the start of its path, first match
SHARED_FOLDERS = (("evaluate/ground_truth_sim", "evaluate_gt_sim"), ("evaluate/text_effect_", "evaluate_text_effect"),
                  ("evaluate/", "evaluate_variant"), ("report/tables", "report_tables"),
                  ("report/figures", "report_figures"), ("report/page", "report_page"),
                  ("report/viewer", "report_viewer"), ("report/fit_table", "fit_table"))
COLUMNS = ["rule", "jobs", "total (s)", "longest job (s)", "CPU (s)", "peak memory (MB)"]


def rule_times(benchmarks: str | Path) -> pd.DataFrame:
    """One row per rule of the default target, the longest-running first, and a last row `all`.

    total: the jobs' wall seconds added up; CPU: their CPU seconds (all cores a job used);
    peak memory: the largest resident set of one job.
    """
    root = Path(benchmarks)
    rows = []
    for path in sorted(root.rglob("*.tsv")):
        relative = path.relative_to(root).as_posix()
        if relative.startswith(OTHER_TARGETS):
            continue
        frame = pd.read_csv(path, sep="\t")
        if frame.empty or not {"s", "max_rss", "cpu_time"} <= set(frame.columns):
            raise ValueError(f"{path}: not a Snakemake benchmark file (columns s, max_rss, cpu_time); "
                             "delete it and rerun its job")
        last = frame.iloc[-1]  # a file holds one line per repeat; the workflow runs each job once
        rows.append({"rule": rule_of(relative), "s": float(last.s),
                     "cpu": pd.to_numeric(last.cpu_time, errors="coerce"),
                     "rss": pd.to_numeric(last.max_rss, errors="coerce")})
    if not rows:
        return pd.DataFrame(columns=COLUMNS)
    jobs = pd.DataFrame(rows)
    per_rule = (jobs.groupby("rule")
                .agg(jobs=("s", "size"), total=("s", "sum"), longest=("s", "max"), cpu=("cpu", lambda v: v.sum(min_count=1)), rss=("rss", "max"))
                .sort_values(["total", "jobs"], ascending=[False, False]).reset_index())
    table = pd.DataFrame({"rule": [f"`{r}`" for r in per_rule.rule], "jobs": per_rule.jobs,
                          "total (s)": _whole(per_rule.total), "longest job (s)": _whole(per_rule.longest),
                          "CPU (s)": _whole(per_rule.cpu), "peak memory (MB)": _whole(per_rule.rss)})
    total = pd.DataFrame([{"rule": "all", "jobs": len(jobs), "total (s)": _whole([jobs.s.sum()])[0], "longest job (s)": "",
                           "CPU (s)": _whole([jobs.cpu.sum(min_count=1)])[0], "peak memory (MB)": ""}])
    return pd.concat([table, total], ignore_index=True)[COLUMNS]


def rule_of(relative: str) -> str:
    """The rule that wrote the benchmark file at `relative` (posix, under the run's benchmarks)."""
    for prefix, rule in SHARED_FOLDERS:
        if relative.startswith(prefix):
            return rule
    return relative.split("/")[0].removesuffix(".tsv")


def _whole(values) -> list[str]:
    """Whole numbers as text; '-' where Snakemake measured nothing (NA in the file)."""
    return [f"{v:.0f}" if pd.notna(v) else "-" for v in values]
