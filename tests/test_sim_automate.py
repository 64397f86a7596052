"""The real AutoMate plug/socket pairs (already assembled, metres, plug out along +z): the true
straight insertion goes in, the same path shifted 5 mm sideways is blocked, and Newton's default
friction (the paper's friction ablation) spoils the true insertion."""

from __future__ import annotations

import json

import pytest

from assemblybench.sim.config import SimConfig
from assemblybench.sim.rollout import rollout_batch
from assemblybench.sim.scenes import automate_task, final_error

pytestmark = pytest.mark.slow
CFG = SimConfig(device="cpu")


def _tasks(real_assemblies, name):
    lift = json.loads((real_assemblies / "automate_disassembly_dist.json").read_text())[f"asset_{name}"]
    folder = real_assemblies / f"automate_{name}"
    return automate_task(folder, lift + 0.01), automate_task(folder, lift + 0.01, offset=(0.005, 0, 0))


@pytest.mark.parametrize("name", ["00007", "00004", "00030"])
def test_true_insertion_goes_in_and_shifted_one_is_blocked(real_assemblies, name):
    straight, shifted = _tasks(real_assemblies, name)
    r_in, r_off = rollout_batch([straight, shifted], CFG)
    assert not r_in.blown_up and not r_off.blown_up
    assert final_error(straight, r_in.executed[-1]) < 1e-4  # 0.1 mm
    assert final_error(shifted, r_off.executed[-1]) > 0.005  # stopped on the socket, > 5 mm short
    assert r_off.contact[-1]
    assert r_in.collision_hausdorff < 0.5e-3  # decimated collision meshes stay within 0.5 mm


def test_default_friction_stops_a_slightly_misaligned_insertion(real_assemblies):
    """Measured: the true straight insertion never touches the socket, so friction cannot act and it
    goes in either way; 1.5 mm off axis the plug meets the rim: without friction it slides most of
    the way in (about 2 mm short), with Newton's default mu = 1, kf = 1000 it sticks (about 5 mm short)."""
    straight, _ = _tasks(real_assemblies, "00007")
    lift = straight.trajectory[0, 6] - straight.trajectory[-1, 6]
    off = automate_task(real_assemblies / "automate_00007", lift, offset=(0.0015, 0, 0))
    plain = rollout_batch([straight, off], CFG)
    sticky = rollout_batch([straight, off], CFG.with_(friction_override=True))
    assert final_error(straight, plain[0].executed[-1]) < 1e-4
    assert final_error(straight, sticky[0].executed[-1]) < 1e-4
    err_plain, err_sticky = (final_error(off, r[1].executed[-1]) for r in (plain, sticky))
    assert plain[1].contact.any() and sticky[1].contact.any()
    assert err_sticky > err_plain + 0.002
