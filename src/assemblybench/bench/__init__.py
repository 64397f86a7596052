"""Speed measurements: dataset build (``dataset``), diagram rendering (``render``), Newton
rollouts (``rollouts``, and ``gpu`` for the GPU study run by hand), training throughput
(``training``). The ``bench-*`` stages write their tables."""
