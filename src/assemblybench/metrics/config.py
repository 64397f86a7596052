"""Settings of the metrics (the ``metrics:`` section of the config files)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class MetricsConfig:
    """Mirrors ``metrics:`` in config/config.yaml; see src/assemblybench/config/config.schema.yaml."""

    split: str | None = "test"  # assemblies evaluated; None = all
    pa_threshold: float = 0.01  # a part is correct when its chamfer is <= this (normalised units)
    match_identical_parts: bool = True  # Hungarian matching inside groups of identical parts
    match_clamp: float = 1.0  # matching cost = min(chamfer, clamp), as Manual-PA
    quartiles: list[float] = field(default_factory=lambda: [0.25, 0.5, 0.75])
    step_bin_edges: list[int] = field(default_factory=lambda: [2, 3, 4, 5, 6, 8, 10, 13, 17])
    ci_level: float = 0.95
    bootstrap_resamples: int = 1000
    text_effect_bins: int = 10
    max_assemblies: int = 0  # > 0: a seeded subset of this many assemblies of `split` is evaluated
    train_split_assemblies: int = 0  # the fit-vs-generalisation table's share of the training split (0: all)
