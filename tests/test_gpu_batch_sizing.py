"""Batches respect Newton's limit on triangle pairs under deterministic contact reduction.

Newton 1.8 packs reduction-buffer indices into 20 bits when contacts are reduced
deterministically, so one collision pipeline holds at most 1,048,575 triangle pairs; above
that it clips its buffer, warns, and mesh contacts may be dropped (a world's result would then
depend on its batch). ``rollout_batch`` sizes each model so that Newton's own estimate stays
at or under the limit (``plan_chunks``), runs the models of one batch side by side, and checks
the buffers' use at run time. All on the CPU: the sizing is the same on every device."""

import warnings

import numpy as np
import pytest
import trimesh

from assemblybench.sim.config import SimConfig
from assemblybench.sim.rollout import (
    TRIANGLE_PAIR_LIMIT,
    RolloutTask,
    _build_model,
    _prepare,
    _run_wave,
    plan_chunks,
    plan_waves,
    rollout_batch,
    world_triangle_pairs,
)

IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0])


def test_limit_and_budget_are_newtons():
    from newton._src.geometry.contact_reduction_global import CONTACT_ID_BITS
    from newton._src.sim import collide

    assert TRIANGLE_PAIR_LIMIT == (1 << int(CONTACT_ID_BITS)) - 1 == 1_048_575
    assert world_triangle_pairs(1) == collide._TRIANGLE_PAIRS_PER_MESH_PAIR
    assert world_triangle_pairs(0) == 0


@pytest.mark.parametrize("seed", range(20))
def test_chunks_never_exceed_the_limit_or_the_batch_size(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 5000))
    # fixed parts per step as in the datasets (1..19), sometimes far more
    fixed = rng.integers(0, 20, n) if seed % 2 else rng.integers(0, 200, n)
    costs = [world_triangle_pairs(int(f)) for f in fixed]
    batch_size = int(rng.choice([1, 7, 64, 512, 2048, 4096]))
    chunks = plan_chunks(costs, batch_size)
    assert [i for c in chunks for i in c] == list(range(n))  # every world once, in order
    for c in chunks:
        assert 1 <= len(c) <= batch_size
        assert sum(costs[i] for i in c) <= TRIANGLE_PAIR_LIMIT
    # greedy: a chunk ends only where the next world would break a bound
    for a, b in zip(chunks, chunks[1:]):
        assert len(a) == batch_size or sum(costs[i] for i in a) + costs[b[0]] > TRIANGLE_PAIR_LIMIT
    waves = plan_waves(chunks, batch_size)
    assert [c for w in waves for c in w] == chunks
    assert all(sum(len(c) for c in w) <= batch_size for w in waves)


def test_a_world_above_the_limit_gets_a_chunk_of_its_own():
    assert plan_chunks([10, TRIANGLE_PAIR_LIMIT + 1, 10, 10], 64) == [[0], [1], [2, 3]]
    assert plan_chunks([], 64) == []
    with pytest.raises(ValueError, match="batch_size"):
        plan_chunks([1], 0)


def test_2048_worlds_of_a_13_part_step_need_four_models():
    # the case: 2,048 worlds of a step with 13 fixed parts, 3.4 million by Newton's estimate
    costs = [world_triangle_pairs(13)] * 2048
    assert sum(costs) == 3_407_872
    chunks = plan_chunks(costs, 2048)
    assert len(chunks) == 4 and max(len(c) for c in chunks) == TRIANGLE_PAIR_LIMIT // world_triangle_pairs(13)
    assert len(plan_waves(chunks, 2048)) == 1  # run side by side: 2,048 worlds in flight


def _tetra_task(n_fixed: int) -> RolloutTask:
    tet = trimesh.Trimesh([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
                          process=False)
    poses = np.repeat(IDENTITY[None], n_fixed, axis=0)
    poses[:, 4] = 0.02 * np.arange(1, n_fixed + 1)
    traj = np.repeat(IDENTITY[None], 2, axis=0)
    traj[:, 6] = [0.05, 0.04]
    return RolloutTask([tet] * n_fixed, poses, tet, traj, scale=1.0)


def _pipeline(prepared, config):
    import newton

    model, _, _ = _build_model(prepared, config, "cpu")
    return newton.CollisionPipeline(model, deterministic=True)  # Newton's own estimate, as it warns about it


@pytest.mark.slow
def test_planned_models_stay_under_newtons_estimate_and_a_whole_batch_would_not():
    config = SimConfig(device="cpu", batch_size=4096)
    n_fixed, n_worlds = 12, 700  # 700 x 12 x 128 = 1,075,200 > 1,048,575
    task = _tetra_task(n_fixed)
    prepared = [_prepare(task, config)] * n_worlds
    costs = [world_triangle_pairs(n_fixed)] * n_worlds
    chunks = plan_chunks(costs, config.batch_size)
    assert [len(c) for c in chunks] == [682, 18]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Newton's clipping warning would fail the test
        for chunk in chunks:
            pipeline = _pipeline([prepared[i] for i in chunk], config)
            capacity = pipeline.narrow_phase.global_contact_reducer.capacity
            # Newton's estimate is what our sizing predicts (above its floor of 1,000,000) and under the limit
            assert capacity == max(1_000_000, sum(costs[i] for i in chunk)) <= TRIANGLE_PAIR_LIMIT
    with pytest.warns(Warning, match="supports at most 1,048,575"):
        _pipeline(prepared, config)


@pytest.mark.slow
def test_models_of_one_batch_give_what_one_model_gives():
    # batch_size 2 makes 2 models of 2 worlds side by side (a wave) per call; the worlds equal single runs
    from assemblybench.sim.scenes import peg_in_hole_task

    task = peg_in_hole_task(segments=16)
    task.trajectory = task.trajectory[:4]
    config = SimConfig(device="cpu", substeps=8, max_substep_motion=10.0, thickness=-0.005)
    single = rollout_batch([task], config)[0]
    batch = rollout_batch([task] * 3, config.with_(batch_size=2))
    for r in batch:
        np.testing.assert_array_equal(r.executed, single.executed)
        assert r.info["reducer_overflows"] == 0 and r.info["reducer_peak"] <= r.info["reducer_capacity"]
    assert [r.info["worlds_in_model"] for r in batch] == [2, 2, 1]
    # a wave of two models (what a split batch runs): each world still equals its single run
    p = _prepare(task, config)
    wave = _run_wave([[p], [p, p]], p["substeps"], p["T"], config)
    assert [len(out) for out in wave] == [1, 2]
    for r in wave[0] + wave[1]:
        np.testing.assert_array_equal(r.executed, single.executed)
