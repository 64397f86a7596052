"""`assemblybench fit-table`, `assemblybench scaling-table` and `assemblybench validation-table`:
fit versus generalisation, the data-scaling curve and the validation split's metrics, from
METRICS tables (``report.generalisation``)."""

from __future__ import annotations

import logging
from pathlib import Path

import pandas as pd

from ..config import load_config
from ..io import schema
from ..logs import log_to
from ..report.generalisation import (
    fit_markdown,
    fit_table,
    scaling_figure,
    scaling_table,
    split_markdown,
    split_table,
    summarise,
)

log = logging.getLogger(__name__)


def _pairs(items: list[str], what: str) -> list[tuple[str, str]]:
    out = []
    for item in items:
        key, sep, path = item.partition("=")
        if not sep or not key or not path:
            raise ValueError(f"--{what}: expected LABEL=PATH, got {item!r}")
        out.append((key, path))
    return out


def _numbered_runs(items: list[str], number: str) -> list[tuple[int, str, pd.DataFrame]]:
    """--run items NUMBER:VARIANT=METRICS (NUMBER a training size or a seed) -> (number, variant, METRICS)."""
    runs = []
    for key, path in _pairs(items, "run"):
        n, sep, variant = key.partition(":")
        if not sep or not variant or not n.isdigit():
            raise ValueError(f"--run: expected {number}:VARIANT=PATH, got {key!r}")
        runs.append((int(n), variant, _metrics(path)))
    return runs


def _metrics(path: str) -> pd.DataFrame:
    return schema.read_table(path, schema.METRICS)


def _stats_kw(config: dict) -> dict:
    m = config.get("metrics") or {}
    return {"level": float(m.get("ci_level", 0.95)), "n_resamples": int(m.get("bootstrap_resamples", 1000)),
            "seed": int(config.get("seed", 0))}


def run_fit_table(args) -> None:
    log_to(args.log)
    kw = _stats_kw(load_config(args.config))
    train = {v: _metrics(p) for v, p in _pairs(args.train, "train")}
    test = {v: _metrics(p) for v, p in _pairs(args.test, "test")}
    table = fit_table(train, test, **kw)
    Path(args.out_csv).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out_csv, index=False)
    n_train, n_test = (max(m.assembly_id.nunique() for m in split.values()) for split in (train, test))
    Path(args.out_md).write_text(
        f"Static metrics, GT-order setting, on {n_train} assemblies of the training split (what the model fits; "
        f"a seeded subset when metrics.train_split_assemblies is set) and the {n_test} of the test split (what "
        f"it generalises to); PA with a {kw['level']:.0%} percentile-bootstrap interval over assemblies. Starts "
        f"inside placed parts: the share of steps whose predicted first pose intersects a part placed before it "
        f"(table rollout_starts), a rollout's first obstacle. Predicted approach from the true pose inside: the "
        f"same share for the predicted motion (final to first pose) started from the true final pose among the true "
        f"assembly, so that only the approach can intersect. Approach reach: the median share of the true approach "
        f"(its final position back to its first) that the predicted one covers along the true direction, over the parts that truly "
        f"move. Final position error: the median distance of a part's predicted final position from its true one, "
        f"as a share of the assembly's longest side (identical parts matched as for PA; PA passes every pure "
        f"translation up to 7.1 %).\n\n"
        + fit_markdown(table, kw["level"]))
    log.info("fit vs generalisation: %d variants -> %s", table.variant.nunique(), args.out_md)


def run_scaling_table(args) -> None:
    log_to(args.log)
    kw = _stats_kw(load_config(args.config))
    table = scaling_table(_numbered_runs(args.run, "N"), **kw)
    baselines = {name: summarise(_metrics(p), **kw)["pa"] for name, p in _pairs(args.baseline or [], "baseline")}
    for name, pa in baselines.items():
        table[f"pa_{name}"] = pa  # the no-model reference each row should beat
    Path(args.out_csv).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out_csv, index=False)
    scaling_figure(table, baselines, Path(args.figure))
    log.info("data scaling: %d runs -> %s, %s.png", len(table), args.out_csv, args.figure)


def run_validation_table(args) -> None:
    log_to(args.log)
    kw = _stats_kw(load_config(args.config))
    tables = {v: _metrics(p) for v, p in _pairs(args.metrics, "metrics")}
    table = split_table(tables, **kw)
    Path(args.out_csv).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out_csv, index=False)
    n = max(m.assembly_id.nunique() for m in tables.values())
    Path(args.out_md).write_text(
        f"Static metrics, GT-order setting, on the {n} assemblies of the validation split, where the default's "
        f"choices are made (the test split is not used to choose); PA with a {kw['level']:.0%} percentile-bootstrap "
        f"interval over assemblies. The start, approach and final position error columns as in the fit table.\n\n"
        + split_markdown(table, kw["level"]))
    log.info("validation split: %d variants -> %s", len(table), args.out_md)


def register(subparsers) -> None:
    f = subparsers.add_parser("fit-table", help="train vs test static metrics of each variant (GT order)")
    f.add_argument("--train", nargs="+", required=True, help="VARIANT=METRICS on the training split")
    f.add_argument("--test", nargs="+", required=True, help="VARIANT=METRICS on the test split")
    f.add_argument("--out-md", required=True)
    f.add_argument("--out-csv", required=True)
    f.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    f.add_argument("--log", default=None)
    f.set_defaults(func=run_fit_table)

    s = subparsers.add_parser("scaling-table", help="test metrics against the number of training assemblies")
    s.add_argument("--run", nargs="+", required=True, help="N:VARIANT=METRICS of a model trained on N assemblies")
    s.add_argument("--baseline", nargs="*", help="NAME=METRICS of a sanity baseline on the test split")
    s.add_argument("--out-csv", required=True, help="tables/data_scaling.csv")
    s.add_argument("--figure", required=True, help="figure path without extension (.png and .pdf are written)")
    s.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    s.add_argument("--log", default=None)
    s.set_defaults(func=run_scaling_table)

    v = subparsers.add_parser("validation-table", help="static metrics of each variant on the validation split (GT order)")
    v.add_argument("--metrics", nargs="+", required=True, help="VARIANT=METRICS on the validation split")
    v.add_argument("--out-md", required=True)
    v.add_argument("--out-csv", required=True)
    v.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    v.add_argument("--log", default=None)
    v.set_defaults(func=run_validation_table)
