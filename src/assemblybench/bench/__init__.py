"""Speed measurements: dataset build (``dataset``), diagram rendering (``render``), Newton
rollouts (``rollouts``, and ``gpu`` for the GPU study run by hand), training throughput
(``training``). The ``bench-*`` stages write their tables."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class BenchConfig:
    """The ``bench:`` config section (sizes of the speed measurements)."""

    dataset_assemblies: int = 12  # fresh assemblies built to time the dataset stage (the rule passes it as --n)
    render_diagrams: int = 16  # diagrams timed per output size
    render_sizes: list[int] = field(default_factory=lambda: [224, 512])
    rollouts_single: int = 2  # rollouts timed one after another, per scene
    rollouts_batch: int = 4  # worlds of one Newton model timed together, per scene
