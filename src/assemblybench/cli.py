"""`assemblybench <stage> ...`: one subcommand per workflow job; Snakemake rules call these.

Only the module that owns the requested subcommand is imported, so a job does
not pay for torch, warp and the renderer when it needs none of them.

A job dies with the workflow that started it (``die_with_parent``): killing
Snakemake leaves no job writing outputs behind it.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import signal
import sys
import threading
import time

# subcommand -> the stage module that registers it, in the pipeline's order
COMMANDS = {
    "dataset": "dataset", "dataset-stats": "dataset",
    "manuals": "manuals",
    "features": "features",
    "train": "train",
    "predict": "predict",
    "simulate": "simulate", "simulate-gt": "simulate", "back-out-starts": "back_out",
    "oracle-final-poses": "oracle_poses", "sim-diagnosis-table": "sim_diagnosis",
    "simulate-gt-arm": "sim_experiments", "friction-table": "sim_experiments", "postprocess": "sim_experiments",
    "evaluate": "evaluate", "evaluate-gt-sim": "evaluate", "evaluate-text-effect": "evaluate",
    "classical": "classical",
    "report": "report", "viewer": "viewer", "fit-table": "generalisation", "scaling-table": "generalisation",
    "validation-table": "generalisation",
    "seeds-table": "seeds",
    "readme-results": "readme",
    "bench-dataset": "bench", "bench-render": "bench", "bench-rollouts": "bench", "bench-training": "bench",
    "machine-speed": "bench",
}
STAGE_MODULES = list(dict.fromkeys(f"assemblybench.stages.{m}" for m in COMMANDS.values()))


# ---------------------------------------------------------------- dying with the workflow

def _stat(pid: int) -> tuple[int, int] | None:
    """(parent pid, start time in clock ticks) of a live process, None if it is gone (Linux /proc)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
    except (OSError, IndexError):
        return None
    if fields[0] in (b"Z", b"X"):  # a zombie has exited
        return None
    return int(fields[1]), int(fields[19])


def _is_snakemake(pid: int) -> bool:
    """The process runs Snakemake (``snakemake ...``, ``python .../snakemake``, ``python -m snakemake``)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            args = f.read().decode("utf-8", "replace").split("\0")
    except OSError:
        return False
    return any(os.path.basename(a) == "snakemake" for a in args[:3])


def watched_processes() -> list[tuple[int, int]]:
    """(pid, start time) of the processes this job lives for: its ancestors up to and
    including the nearest Snakemake process (a job's parent is the shell Snakemake
    started, which outlives a killed Snakemake), or only its parent when no ancestor
    is Snakemake (a job started by hand). Empty where /proc is not available."""
    chain, pid = [], os.getppid()
    while pid > 1 and (st := _stat(pid)) is not None and len(chain) < 32:
        chain.append((pid, st[1]))
        if _is_snakemake(pid):
            return chain
        pid = st[0]
    return chain[:1]


def _descendants(pid: int) -> list[int]:
    """Every live descendant of `pid` (workers of a pool, torchrun's ranks), children first."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else []:
        if entry.isdigit() and (st := _stat(int(entry))) is not None:
            children.setdefault(st[0], []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def _stop_everything(reason: str) -> None:
    """Stop this job's descendants and the job itself, at once."""
    sys.stderr.write(f"assemblybench: {reason}; stopping this job and its workers\n")
    for sig in (signal.SIGTERM, signal.SIGKILL):
        kids = _descendants(os.getpid())
        for c in kids:
            try:
                os.kill(c, sig)
            except OSError:
                pass
        if not kids:
            break
        time.sleep(0.5)
    os._exit(128 + signal.SIGTERM)


def die_with_parent(poll_s: float = 0.5) -> threading.Thread | None:
    """Stop this process and its descendants within `poll_s` of the death of what
    started it (``watched_processes``; its parent's pid changing where there is no
    /proc). A daemon thread polls: it runs while the main thread is in a long numpy,
    torch or warp call. (Linux's PR_SET_PDEATHSIG is not used: it watches only the
    parent, which for a Snakemake job is a shell that survives a killed Snakemake,
    and its signal would end the job alone, leaving its pool workers running.)
    Also usable as a ``multiprocessing`` pool's initializer."""
    watched, ppid = watched_processes(), os.getppid()

    def gone() -> str | None:
        if not watched:
            return "the parent process exited" if os.getppid() != ppid else None
        for pid, start in watched:
            st = _stat(pid)
            if st is None or st[1] != start:
                return f"process {pid} that started this job exited"
        return None

    def poll() -> None:
        while True:
            time.sleep(poll_s)
            if (why := gone()) is not None:
                _stop_everything(why)

    thread = threading.Thread(target=poll, name="die-with-parent", daemon=True)
    thread.start()
    return thread


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser with every stage's subcommands, or only `command`'s stage."""
    parser = argparse.ArgumentParser(prog="assemblybench", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True)
    modules = [f"assemblybench.stages.{COMMANDS[command]}"] if command in COMMANDS else STAGE_MODULES
    for name in modules:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    if argv is None:  # run as the `assemblybench` program (a workflow job), not called from Python
        die_with_parent()
    argv = sys.argv[1:] if argv is None else argv
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    command = argv[0] if argv and not argv[0].startswith("-") else None
    args = build_parser(command).parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
