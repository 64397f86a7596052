"""Simulator experiments: the paper's appendix's friction ablation (``friction``) and physics
post-processing of predicted final poses (``postprocess``), both writing (metric, value, n) tables
(``EXPERIMENT_METRICS``); and the validation split's diagnosis of simulated success: starts backed
out along their approach (``back_out``), true or displaced final poses with a variant's approach
(``oracle_poses``) and the tables built from both (``sim_diagnosis``)."""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd
import pyarrow as pa

# the friction and post-processing tables: one row per statistic; shares in
# [0, 1] where the name says so (pa, sr, share), which the report shows in %
EXPERIMENT_METRICS = pa.schema(
    [
        pa.field("metric", pa.string(), nullable=False),
        pa.field("value", pa.float64(), nullable=True),  # NaN: nothing to measure it on
        pa.field("n", pa.int64(), nullable=False),  # parts or assemblies the value is over
    ]
)


@dataclass
class SimExperimentsConfig:
    """Mirrors ``sim_experiments:`` in config/config.yaml."""

    offset_fraction: float = 0.005  # sideways start offset of the friction variant, share of the assembly size
    # margin (sim units) of the friction ablation's replays; None: sim.thickness. The paper's 1e-5 by
    # default: under a negative margin touching faces carry no force, so friction has nothing to act on
    friction_thickness: float | None = 1.0e-5
    postprocess_variant: str = "assemblydyno"  # predictions whose final poses are post-processed
    postprocess_setting: str = "gt_order"


def aggregate_value(metrics: pd.DataFrame, metric: str) -> float:
    """The aggregate row (no assembly, part, step, k or category) of one METRICS metric."""
    rows = metrics[(metrics.metric == metric) & metrics.assembly_id.isna() & metrics.part_id.isna()
                   & metrics.step.isna() & metrics.k.isna() & metrics.category.isna()]
    if len(rows) != 1:
        raise ValueError(f"METRICS rows: expected one aggregate {metric!r} row, found {len(rows)}")
    return float(rows.value.iloc[0])
