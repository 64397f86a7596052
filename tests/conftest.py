"""Shared test fixtures: where the real example assemblies live."""

from __future__ import annotations

from pathlib import Path

import pytest

REAL_ASSEMBLIES = Path(__file__).resolve().parents[2] / "shared" / "real_assemblies"


@pytest.fixture(scope="session")
def real_assemblies() -> Path:
    if not REAL_ASSEMBLIES.is_dir():
        pytest.skip(f"real example assemblies not found at {REAL_ASSEMBLIES} (a copy of shared/ beside the repo)")
    return REAL_ASSEMBLIES
