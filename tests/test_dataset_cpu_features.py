"""The dataset does not depend on the CPU's vector units: the same build with numpy's and
OpenBLAS's AVX-512 kernels turned off gives the same frames, points and poses.

Symmetric parts (washers, wheels, nut and bolt circles) are what used to differ: their equal
principal moments left the canonical axes to rounding. Only a machine with AVX-512 can turn
it off and compare; elsewhere the test is skipped."""

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

# every AVX-512 group numpy dispatches on, and its x86-64-v4 baseline
NUMPY_AVX512 = "AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR X86_V4"
CONFIG = {"seed": 0, "dataset": {"n_assemblies": 4, "families": ["wheel_axle", "flange_coupling"], "workers": 1}}


def _has_avx512() -> bool:
    from numpy._core._multiarray_umath import __cpu_features__

    return bool(__cpu_features__.get("AVX512F"))


def _build(out, extra_env):
    env = {**os.environ, **extra_env}
    subprocess.run([sys.executable, "-m", "assemblybench.cli", "dataset", "--config", json.dumps(CONFIG),
                    "--out", str(out)], check=True, env=env, capture_output=True)
    return {t: pd.read_parquet(out / f"{t}.parquet") for t in ("parts", "points", "trajectories", "steps")}


@pytest.mark.slow
@pytest.mark.skipif(not _has_avx512(), reason="needs a CPU with AVX-512 to turn it off")
def test_the_dataset_is_the_same_with_avx512_off(tmp_path):
    on = _build(tmp_path / "on", {})
    off = _build(tmp_path / "off", {"NPY_DISABLE_CPU_FEATURES": NUMPY_AVX512, "OPENBLAS_CORETYPE": "Haswell"})
    pose = ["qw", "qx", "qy", "qz", "tx", "ty", "tz"]
    np.testing.assert_allclose(on["trajectories"][pose].to_numpy(), off["trajectories"][pose].to_numpy(), atol=1e-9)
    for a, b in zip(on["points"].points, off["points"].points):
        np.testing.assert_allclose(np.stack(a), np.stack(b), atol=1e-9)
    extents = ["extent_x", "extent_y", "extent_z"]
    np.testing.assert_allclose(on["parts"][extents].to_numpy(), off["parts"][extents].to_numpy(), atol=1e-9)
    assert on["steps"][["part_id", "category"]].equals(off["steps"][["part_id", "category"]])
