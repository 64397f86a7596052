"""Parsing the workflow stays light: a dry run, done before every run and in every
cluster job, must not import the numerical and rendering stacks."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "scipy", "matplotlib", "trimesh", "warp", "newton")

# a `sitecustomize` that makes the heavy packages (and their submodules) unimportable
BLOCKER = f'''
import sys

HEAVY = {HEAVY!r}


class Blocked:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in HEAVY:
            raise ImportError(f"{{name}} must not be imported while the workflow is parsed")
        return None


sys.meta_path.insert(0, Blocked())
'''


def test_dry_run_imports_no_heavy_package(tmp_path):
    shim = tmp_path / "shim"
    shim.mkdir()
    (shim / "sitecustomize.py").write_text(BLOCKER)
    # the shim must take effect: the same interpreter cannot import torch under it
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (str(shim), os.environ.get("PYTHONPATH")) if p),
           "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    probe = subprocess.run([sys.executable, "-c", "import torch"], env=env, capture_output=True, text=True)
    assert probe.returncode != 0 and "must not be imported" in probe.stderr

    work = tmp_path / "work"
    work.mkdir()
    done = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "--cores", "1", "-s", str(REPO / "Snakefile"),
         "--directory", str(work), "--configfile", str(REPO / "config" / "config.yaml")],
        cwd=work, env=env, capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "report_page" in done.stdout
