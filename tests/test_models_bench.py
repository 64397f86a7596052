"""The bench-training subcommand: training throughput and inference time, written as a table."""

import json

import pandas as pd
import pytest

from assemblybench.cli import build_parser


@pytest.mark.slow
def test_bench_training_writes_throughput_and_inference_time(tmp_path):
    config = {"model": {"dim": 16, "heads": 2, "part_layers": 1, "time_layers": 1, "max_parts": 3,
                        "pointnet_channels": [16, 16, 16, 32, 64]},
              "train": {"batch_size": 2, "n_points": 16, "loss_points": 8}}
    out = tmp_path / "bench" / "training.md"
    args = build_parser("bench-training").parse_args(["bench-training", "--config", json.dumps(config), "--steps", "1",
                                                      "--inference", "2", "--threads", "1", "--out", str(out)])
    assert args.func(args) == 0
    table = pd.read_csv(out.with_suffix(".csv")).set_index("metric").value
    assert table["device"] == "cpu x1" and int(table["feature width D"]) == 16
    assert int(table["assemblies per optimiser step"]) == 2 and int(table["points per part"]) == 16
    assert 2 <= float(table["mean parts per assembly (training)"]) <= 3  # 2..model.max_parts
    assert float(table["training assemblies per second"]) > 0
    rate = float(table["training optimiser steps per second"])
    assert float(table["training assemblies per second"]) == pytest.approx(2 * rate, rel=1e-3)  # 4 significant digits
    assert int(table["inference passes timed (one assembly each)"]) == 2
    assert float(table["inference ms per assembly (all steps, all T poses)"]) > 0
    step_ms = float(table["ms per optimiser step"])
    assert step_ms == pytest.approx(1000 / rate, rel=1e-3)
    parts = table[table.index.str.contains("ms per step")]
    assert len(parts) == 5  # PointNet, instructions, attention and heads, losses, optimiser
    gflop = 0.0
    for value in parts:  # "<ms> (<share> %), <GFLOP>, <GFLOP/s>": the share is that ms of a full step
        timing, part_gflop, _ = value.split(", ")
        ms, share = timing.split(" (")
        assert float(share.rstrip(" %)")) == pytest.approx(100 * float(ms) / step_ms, abs=0.5)
        assert float(part_gflop) >= 0
        gflop += float(part_gflop)
    assert gflop == pytest.approx(float(table["matrix-product GFLOP per optimiser step"]), rel=0.01)
    assert float(table["matrix-product GFLOP per optimiser step"]) > 0
    assert "training assemblies per second" in out.read_text()
