"""The machine-speed stamp of a run (bench/machine.py): rows appended under one header, and the
sentence the per-rule times' caption gets from them."""

from __future__ import annotations

import csv

import pytest

from assemblybench.bench import machine
from assemblybench.cli import main


def test_each_stamp_appends_a_row_under_one_header(tmp_path):
    out = tmp_path / "benchmarks" / "default" / machine.FILE_NAME
    assert main(["machine-speed", "--event", "start", "--out", str(out)]) == 0
    machine.record(out, "success")
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert out.read_text().count("time_utc") == 1
    assert [r["event"] for r in rows] == ["start", "success"]
    for r in rows:
        assert int(r["cores"]) == machine.usable_cores() >= 1
        assert float(r["matmul_gflops_1_thread"]) > 0 and float(r["matmul_gflops_all_cores"]) > 0
        assert float(r["copy_gb_s_1_thread"]) > 0


def test_an_unknown_event_is_an_error():
    with pytest.raises(ValueError, match="one of start, success, error, manual"):
        machine.measure("halfway")


def _write(path, rows):
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=machine.COLUMNS)
        writer.writeheader()
        for time_utc, event, load, one, every, copy in rows:
            writer.writerow({"time_utc": time_utc, "event": event, "cpu": "AMD EPYC", "cores": 2, "load_1min": load,
                             "matmul_gflops_1_thread": one, "matmul_gflops_all_cores": every, "copy_gb_s_1_thread": copy})


def test_the_summary_gives_the_range_of_rates_and_the_load_at_the_starts_only(tmp_path):
    path = tmp_path / machine.FILE_NAME
    _write(path, [("2026-01-01T10:00:00Z", "start", 0.1, 88.2, 170.9, 31.0), ("2026-01-01T11:00:00Z", "success", 2.9, 52.4, 60.0, 20.4),
                  ("2026-01-02T09:00:00Z", "start", 0.52, 75.0, 150.0, 26.6)])
    text = machine.summary(path)
    assert "3 stamps from 2026-01-01T10:00:00Z to 2026-01-02T09:00:00Z; AMD EPYC" in text
    assert "at 52-88 GFLOP/s on one thread and 60-171 on 2 cores, copies at 20-31 GB/s on one thread" in text
    assert "1-minute load average at the starts 0.10-0.52." in text  # the end's 2.9 is the run's own jobs
    assert machine.summary(tmp_path / "absent.csv") == ""


def test_a_file_of_other_columns_is_an_error_naming_it(tmp_path):
    path = tmp_path / machine.FILE_NAME
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match=f"{path}: not a machine-speed file"):
        machine.summary(path)
