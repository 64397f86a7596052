"""Simulator settings of the physics-aware evaluation, mirroring the ``sim:`` config section.

The paper's table of simulator settings names the parameters of the simulator it
used; this is how each maps onto Newton 1.8 (``newton.ModelBuilder.ShapeConfig``
unless said otherwise):

=============== ========================================= =====================================
paper           value                                     Newton
=============== ========================================= =====================================
gravity         0                                         ``ModelBuilder(gravity=(0, 0, 0))``
substeps        60 per trajectory interval                solver steps of ``dt / substeps``
ka              0 (adhesion distance)                     ``ShapeConfig.ka``
kd              1000 (contact damping)                    ``ShapeConfig.kd``
ke              1e5 (contact elastic stiffness)           ``ShapeConfig.ke``
kf              0 (friction stiffness)                    ``ShapeConfig.kf``
mu              0 (friction coefficient)                  ``ShapeConfig.mu``
restitution     0                                         ``ShapeConfig.restitution``
thickness       1e-5                                      ``ShapeConfig.margin`` (surface offset)
(none)          contact detection distance                ``ShapeConfig.gap``
=============== ========================================= =====================================

``ke``, ``kd``, ``kf`` and ``ka`` are penalty-contact parameters: only
``SolverSemiImplicit`` (and Featherstone) read them. ``SolverXPBD`` resolves
contacts as position constraints and reads only ``mu`` (and ``restitution``
when restitution is enabled), so with XPBD the paper's penalty values are
recorded but inert. ``friction_override`` replaces ``mu`` and ``kf`` by
Newton's defaults (``mu = 1``, ``kf = 1000``) for the friction ablation.

Lengths (``thickness``, ``gap``, ``max_substep_motion``) are in *simulation
units*: every scene is scaled so that its assembly's longest side is
``unit_length`` (10, Assemble-Them-All's normalisation, where the paper's
penalty parameters were chosen), simulated, and scaled back to metres.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

# Newton 1.8's ShapeConfig defaults for the friction ablation
NEWTON_DEFAULT_MU = 1.0
NEWTON_DEFAULT_KF = 1000.0


@dataclass(frozen=True)
class SimConfig:
    device: str = "auto"  # "auto" (cuda when present, else cpu), "cpu", "cuda", "cuda:0"
    solver: str = "xpbd"  # "xpbd" or "semi_implicit"
    dt: float = 0.1  # seconds per trajectory interval (the paper's Delta t)
    substeps: int = 60
    gravity: float = 0.0
    ka: float = 0.0
    kd: float = 1000.0
    ke: float = 100000.0
    kf: float = 0.0
    mu: float = 0.0
    restitution: float = 0.0
    thickness: float = 1e-5  # Newton's margin, simulation units
    gap: float = 0.02  # contact detection distance, simulation units
    density: float = 1000.0  # per cubic simulation unit
    friction_override: bool = False  # True: Newton's default mu and kf instead of the paper's 0
    unit_length: float = 10.0  # longest side of the assembly in simulation units
    max_triangles: int = 2500  # collision meshes above this are decimated
    # Hausdorff bound, fraction of the part's bounding-box diagonal; the bound used is
    # min(this x diagonal, collision_mesh.MAX_ABS_ERROR = 0.05 mm), so that decimation cannot close a clearance
    max_decimation_error: float = 0.01
    max_substep_motion: float = 0.02  # simulation units a vertex may move per substep
    collide_every: int = 1  # substeps between collision-detection passes
    xpbd_iterations: int = 2
    isotropic_inertia: bool = True  # moving part's inertia -> trace(I)/3 * identity (free motion = commanded)
    contact_tolerance: float = 0.005  # separation (sim units) below which an interval counts as in contact
    blowup_jump_factor: float = 3.0  # executed motion > factor * commanded + slack * part size: blown up
    blowup_jump_slack: float = 0.25
    blowup_far_factor: float = 3.0  # farther than factor * scene size from the scene centre: blown up
    batch_size: int = 64  # worlds per Newton model
    deterministic_contacts: bool = True  # Newton's order-independent contact reduction: a world's result does not depend on its batch
    contacts_per_world: int = 0  # rigid-contact buffer per world; 0: Newton's estimate (grown on overflow either way)
    sdf_max_resolution: int = 0  # CUDA only: collide against sparse SDFs of this resolution (multiple of 8); 0: mesh BVHs
    sdf_narrow_band: float = 0.1  # SDF narrow band half-width, simulation units
    resolve_steps: int = 200  # substeps of the interpenetration post-processing
    resolve_dt: float = 0.2  # seconds the post-processing runs
    # stage settings
    # the split simulate-gt replays (None: all), and with max_assemblies > 0 the split whose seeded
    # subset every simulation and the simulated metrics use (simulate otherwise takes every predicted one)
    split: str | None = "test"
    max_assemblies: int = 0  # > 0: simulate only a seeded subset of this many assemblies of `split` (simulated_ids)
    chunk_assemblies: int = 4  # assemblies per cached chunk (resumability)
    workers: int = 1  # processes, one chunk each at a time

    @property
    def effective_mu(self) -> float:
        return NEWTON_DEFAULT_MU if self.friction_override else self.mu

    @property
    def effective_kf(self) -> float:
        return NEWTON_DEFAULT_KF if self.friction_override else self.kf

    @classmethod
    def from_dict(cls, section: dict | None) -> "SimConfig":
        """Build from the ``sim:`` config section; unknown keys are an error naming the key."""
        from ..config.builder import build

        return build(cls, section, "sim")

    def with_(self, **changes) -> "SimConfig":
        return replace(self, **changes)


# second word of the subset's seed sequence, so the subset is not tied to any other draw from `seed`
SUBSET_STREAM = 0x5B5E7


def subset_ids(ids, max_assemblies: int, seed: int) -> list[str]:
    """The simulated assemblies among `ids`, sorted: all of them if max_assemblies is 0 (or not
    below their number), else the first max_assemblies of a seeded permutation of the sorted ids.

    A larger max_assemblies keeps every assembly of a smaller one (one permutation, a longer prefix).
    """
    ids = sorted(ids)
    if max_assemblies < 0:
        raise ValueError(f"sim.max_assemblies = {max_assemblies}; expected 0 (every assembly) or a positive count")
    if max_assemblies == 0 or max_assemblies >= len(ids):
        return ids
    order = np.random.default_rng([int(seed), SUBSET_STREAM]).permutation(len(ids))
    return sorted(ids[i] for i in order[:max_assemblies])


def simulated_ids(dataset, config: "SimConfig", seed: int) -> list[str]:
    """The assemblies of ``config.split`` whose steps are simulated (see ``subset_ids``).

    The one place the subset is chosen: the simulate stage, the ground-truth replays and the
    evaluate stage all call it, so they agree on it for every variant and setting.
    `dataset` is an ``io.dataset.Dataset`` (anything with ``ids(split)``).
    """
    return subset_ids(dataset.ids(config.split), config.max_assemblies, seed)


def resolve_device(device: str) -> str:
    """The simulator's device: ``devices.resolve_device`` through warp (``auto`` -> cuda when warp sees one)."""
    from ..devices import resolve_device as resolve

    return resolve(device, via="warp")
