"""How fast the machine multiplies matrices right now: a stamp at the start and end of every run.

The same machine can run this workflow twice as slowly one day as the next (other work on
its host), so a run's per-rule times mean little without the speed the machine had while
they were taken. The workflow's start and end hooks (``workflow/Snakefile``) call
``record``, which appends one row to ``benchmarks/<name>/machine_speed.csv``: the time, the
event, the processor, the cores this process may use, the 1-minute load average (work
already running beside the run) and the rate of ``torch.mm`` on two 2048 x 2048 float32
matrices on one thread and on all of those cores, and of copying 256 MiB on one thread
(memory traffic: the default's small model spends much of a training step on small,
memory-bound operations, which other work on a shared host can slow down otherwise than
large products). A CSV, not a TSV: the per-rule times read every ``*.tsv`` there as a job's
benchmark file. A stamp takes about five seconds, most of it importing torch. Only a stamp
taken while nothing else runs measures the machine: the workflow's are (before its first job
and after its last), one taken by hand beside running jobs shares a core with them. The
1-minute load average at a run's end still counts its last jobs.
"""

from __future__ import annotations

import csv
import os
import platform
import time
from datetime import datetime, timezone
from pathlib import Path

FILE_NAME = "machine_speed.csv"  # in the run's benchmarks folder
COLUMNS = ["time_utc", "event", "cpu", "cores", "load_1min", "matmul_gflops_1_thread", "matmul_gflops_all_cores",
           "copy_gb_s_1_thread"]
EVENTS = ("start", "success", "error", "manual")


def usable_cores() -> int:
    """The cores this process may run on (its affinity where the OS says, else all)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def cpu_name() -> str:
    """The processor's model name (Linux /proc/cpuinfo), else what the platform says."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _best_seconds(work, threads: int, repeats: int) -> float:
    """The shortest of `repeats` timed calls of `work` on `threads` torch threads, after one untimed
    call (the best, as the least disturbed by other work that comes and goes within a second; the
    load average says whether there is any); torch's thread count is restored after."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        work()
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            work()
            best = min(best, time.perf_counter() - start)
    finally:
        torch.set_num_threads(before)
    return best


def matmul_gflops(threads: int, n: int = 2048, repeats: int = 3) -> float:
    """GFLOP/s of ``torch.mm`` of two n x n float32 matrices on `threads` threads (``_best_seconds``)."""
    import torch

    generator = torch.Generator().manual_seed(0)
    a, b = torch.randn(n, n, generator=generator), torch.randn(n, n, generator=generator)
    return 2 * n**3 / _best_seconds(lambda: torch.mm(a, b), threads, repeats) / 1e9


def copy_gb_per_s(n_bytes: int = 256 * 2**20, repeats: int = 3) -> float:
    """GB/s of one thread copying a float32 tensor of `n_bytes` into another (bytes read plus
    bytes written; ``_best_seconds``)."""
    import torch

    source = torch.ones(n_bytes // 4)
    target = torch.empty_like(source)
    return 2 * source.numel() * 4 / _best_seconds(lambda: target.copy_(source), 1, repeats) / 1e9


def measure(event: str) -> dict:
    """One row of ``COLUMNS`` for `event`, measured now."""
    if event not in EVENTS:
        raise ValueError(f"event {event!r}: one of {', '.join(EVENTS)}")
    cores = usable_cores()
    return {"time_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"), "event": event, "cpu": cpu_name(),
            "cores": cores, "load_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else "",
            "matmul_gflops_1_thread": round(matmul_gflops(1), 1), "matmul_gflops_all_cores": round(matmul_gflops(cores), 1),
            "copy_gb_s_1_thread": round(copy_gb_per_s(), 1)}


def record(path: str | Path, event: str) -> dict:
    """Append `event`'s row to the CSV at `path` (with its header when the file is new); returns the row."""
    path = Path(path)
    row = measure(event)
    path.parent.mkdir(parents=True, exist_ok=True)
    new = not path.exists() or path.stat().st_size == 0
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        if new:
            writer.writeheader()
        writer.writerow(row)
    return row


def summary(path: str | Path) -> str:
    """One sentence on the stamps in the CSV at `path` for the per-rule times' caption; "" when
    there are none."""
    import pandas as pd

    path = Path(path)
    if not path.exists():
        return ""
    frame = pd.read_csv(path)
    if frame.empty or not set(COLUMNS) <= set(frame.columns):
        raise ValueError(f"{path}: not a machine-speed file (columns {', '.join(COLUMNS)}); delete it, "
                         "the next run writes it again")
    one, every = frame.matmul_gflops_1_thread, frame.matmul_gflops_all_cores

    def span(values, spec: str = ".0f") -> str:
        low, high = format(values.min(), spec), format(values.max(), spec)
        return low if low == high else f"{low}-{high}"

    cpus = ", ".join(dict.fromkeys(frame.cpu.astype(str)))
    # at a start the load is other work's; at an end it includes the run's own last jobs
    starts = pd.to_numeric(frame.load_1min[frame.event == "start"], errors="coerce").dropna()
    load = f"; 1-minute load average at the starts {span(starts, '.2f')}" if len(starts) else ""
    first, last = frame.time_utc.iloc[0], frame.time_utc.iloc[-1]
    stamps = f"1 stamp, {first}" if len(frame) == 1 else f"{len(frame)} stamps from {first} to {last}"
    return (f"The machine's speed at the start and end of each workflow run that made these jobs "
            f"(`machine_speed.csv`: {stamps}; {cpus}): `torch.mm` of "
            f"two 2048 x 2048 float32 matrices at {span(one)} GFLOP/s on one thread and {span(every)} on "
            f"{span(frame.cores)} cores, copies at {span(frame.copy_gb_s_1_thread)} GB/s on one thread{load}.")
