"""Speed measurements the `bench` rules run; each returns rows for one table.

Timings on shared machines are noisy: compare ratios measured in one run, not
numbers from different runs.
"""

from __future__ import annotations

import tempfile
import time
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm


def _timed_build(args):
    from ..io.build import build_one

    source, cfg, planner, trajectory, out_dir = args
    start = time.perf_counter()
    rows = build_one(source, cfg, planner, trajectory, Path(out_dir))
    return source.assembly_id, time.perf_counter() - start, rows.get("plan_time_s", np.nan), "assembly" in rows


def bench_dataset(cfg, planner, trajectory, seed: int, n: int, workers: int) -> pd.DataFrame:
    """Generation + planning of `n` fresh assemblies, one process and `workers` processes.

    Rows: metric, value. Throughput in assemblies per minute; planner time per
    assembly (median, 90th percentile) beside Assemble-Them-All's in the paper.
    """
    from ..io.build import list_sources

    cfg = type(cfg)(**{**cfg.__dict__, "n_assemblies": n, "imports": []})
    sources = list_sources(cfg, seed + 7919)  # other seeds than the dataset's: nothing is cached
    rows = []
    per_assembly = None
    for n_proc in sorted({1, workers}):
        with tempfile.TemporaryDirectory() as tmp:
            jobs = [(s, cfg, planner, trajectory, tmp) for s in sources]
            start = time.perf_counter()
            if n_proc == 1:
                results = [_timed_build(j) for j in tqdm(jobs, desc="bench 1 process", unit="asm")]
            else:
                with get_context("spawn").Pool(n_proc) as pool:
                    results = list(tqdm(pool.imap(_timed_build, jobs), total=len(jobs), desc=f"bench {n_proc} processes"))
            wall = time.perf_counter() - start
        rows.append({"metric": f"assemblies per minute, {n_proc} process(es)", "value": 60 * len(jobs) / wall})
        if per_assembly is None:
            per_assembly = results
    plan = np.array([r[2] for r in per_assembly if r[3]])
    total = np.array([r[1] for r in per_assembly])
    rows += [
        {"metric": "assemblies benchmarked", "value": float(len(per_assembly))},
        {"metric": "planned successfully (%)", "value": 100 * float(np.mean([r[3] for r in per_assembly]))},
        {"metric": "generate + check + plan per assembly, mean (s)", "value": float(total.mean())},
        {"metric": "planner time per assembly, median (s)", "value": float(np.median(plan)) if len(plan) else np.nan},
        {"metric": "planner time per assembly, 90th pct (s)", "value": float(np.quantile(plan, 0.9)) if len(plan) else np.nan},
        {"metric": "planner time per assembly, mean (s)", "value": float(plan.mean()) if len(plan) else np.nan},
        {"metric": "Assemble-Them-All (paper): mean planning time (s)", "value": 6.7},
        {"metric": "Assemble-Them-All (paper): planned within 30 s (%)", "value": 57.5},
    ]
    return pd.DataFrame(rows)
