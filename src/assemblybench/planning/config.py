"""Planner and trajectory settings, mirroring the `planner:` and `trajectory:` config sections.

All lengths are relative, so the same settings work for metres (AutoMate,
procedural parts), centimetre-like units (the ASAP beam) and unit-scale data
(IKEA): `*_rel` lengths are fractions of the assembly size L (the longest side
of the assembled bounding box), `*_part_rel` fractions of the moving part's
longest side. See each module's docstring for how a setting is used.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class PlannerConfig:
    # collision
    contact_margin_rel: float = 1e-3  # tolerance above the initial penetration (ATA: 0.01 of 10 units)
    sample_spacing_rel: float = 0.01  # surface sample spacing for the point/SDF checks
    min_samples: int = 300  # per part, on top of its vertices
    max_samples: int = 2000
    # motion stepping
    step_rel: float = 0.01  # largest displacement of any point per step (coarse)
    step_thickness_frac: float = 0.5  # ... and at most this fraction of the thinnest part
    min_step_rel: float = 0.002
    max_travel_rel: float = 2.0  # a segment stops after this travel (translation, screw)
    max_rotation_deg: float = 90.0  # a rotation segment stops after this angle
    screw_pitches_rel: list[float] = field(default_factory=list)  # extra pitches, relative to L
    screw_pitch_diameter_ratio: float = 0.0  # > 0: also try pitch = ratio x diameter (ISO coarse ~0.15) when no helix is detected
    axis_merge_deg: float = 5.0  # principal axes this close to a world axis are the same action
    revisit_rel: float = 0.01  # states closer than this (translation + radius x angle) are not expanded
    exit_margin_part_rel: float = 0.1  # keep moving this far beyond the freeing point ...
    exit_margin_rel: float = 0.05  # ... but at least this far (relative to L; ASAP: 0.5 of 10 units)
    # search
    max_depth: int = 3  # segments per path (the prog-queue raises a part's depth up to this)
    max_expansions_per_path: int = 400  # segments simulated per path search
    max_expansions: int = 6000  # segments simulated per assembly
    path_time_limit_s: float = 30.0  # safety nets only: results stay deterministic below them
    assembly_time_limit_s: float = 300.0

    @classmethod
    def from_dict(cls, d: dict | None) -> "PlannerConfig":
        return _from_dict(cls, d, "planner")


@dataclass
class CategoryConfig:
    stationary_rel: float = 1e-4  # total motion below this x part length: stationary (the base)
    rotation_deg: float = 30.0  # total rotation at least this: rotational
    insertion_part_rel: float = 0.5  # engaged translation at least this x part length or engaged depth: insertion (categories)

    @classmethod
    def from_dict(cls, d: dict | None) -> "CategoryConfig":
        return _from_dict(cls, d, "trajectory.categories")


@dataclass
class TrajectoryConfig:
    n_poses: int = 12  # T
    categories: CategoryConfig = field(default_factory=CategoryConfig)

    @classmethod
    def from_dict(cls, d: dict | None) -> "TrajectoryConfig":
        return _from_dict(cls, d, "trajectory")


def _from_dict(cls, d, section):
    from ..config.builder import build

    return build(cls, d, section)
