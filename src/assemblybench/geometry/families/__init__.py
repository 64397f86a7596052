"""Procedural industrial assemblies: the family registry and deterministic sampling.

`FAMILIES` maps a family name to its builder (rng -> parts in the assembled pose,
metres) and a one-line description. `generate_assembly` builds one family for
one seed and turns the whole assembly by one of the 24 axis-aligned rotations
(drawn from the same seed), so disassembly directions vary across the data.
Nothing here records how parts move: a separate planner finds that from the
geometry alone.
"""

from __future__ import annotations

import numpy as np

from ..assembly import Assembly
from .base import FamilySpec, axis_aligned_rotations, orient
from .drives import gear_train, shaft_bearings, wheel_axle
from .fastened import bolted_plates, dowel_blocks, flange_coupling, housing_lid
from .furniture import panel_cabinet
from .hinge import hinge
from .rails import brackets_on_rail, rail_slider
from .twist import bayonet, quarter_turn, threaded, twist_tube

FAMILIES: dict[str, FamilySpec] = {
    "bolted_plates": FamilySpec(bolted_plates, "2-3 plates clamped by hex bolts, nuts and optional washers"),
    "shaft_bearings": FamilySpec(shaft_bearings, "housing, two bearings, grooved shaft held by open retaining rings"),
    "gear_train": FamilySpec(gear_train, "2-4 meshing involute spur gears on shafts in a base plate"),
    "dowel_blocks": FamilySpec(dowel_blocks, "two blocks located by dowel pins, optionally screwed"),
    "housing_lid": FamilySpec(housing_lid, "open housing with a lipped lid, 4-6 cap screws, maybe an inner block"),
    "brackets_on_rail": FamilySpec(brackets_on_rail, "angle brackets screwed to T-nuts in a T-slot rail"),
    "rail_slider": FamilySpec(rail_slider, "dovetail rail with sliders behind screwed end plates"),
    "flange_coupling": FamilySpec(flange_coupling, "two spigot-registered flanges on a bolt circle, maybe with shafts"),
    "hinge": FamilySpec(hinge, "butt hinge: two knuckled leaves on a headed pin, maybe screwed to two blocks"),
    "wheel_axle": FamilySpec(wheel_axle, "wheel or V-pulley on an axle in a fork with spacers and end caps"),
    "panel_cabinet": FamilySpec(panel_cabinet, "flat-pack cabinet of panels joined by dowels, optional grooved back"),
    "bayonet": FamilySpec(bayonet, "block with bayonet ports; caps with lugs locked in L-slots (turn, then lift)"),
    "twist_tube": FamilySpec(twist_tube, "tube closed at both ends by bayonet caps in L-slots of its wall"),
    "threaded": FamilySpec(threaded, "multi-start helical thread: jar and screw lid, or threaded plugs in a block"),
    "quarter_turn": FamilySpec(quarter_turn, "panel on a raised frame held by quarter-turn cross-lug fasteners"),
}

ORIENTATIONS = axis_aligned_rotations()


def generate_assembly(family: str, seed: int, assembly_id: str) -> Assembly:
    """Build `family` for `seed`, turned by a seed-chosen axis-aligned rotation."""
    if family not in FAMILIES:
        raise KeyError(f"unknown assembly family {family!r}; choose from {sorted(FAMILIES)}")
    rng = np.random.default_rng(seed)
    parts = FAMILIES[family].build(rng).parts()
    R = ORIENTATIONS[int(rng.integers(len(ORIENTATIONS)))]
    return Assembly(assembly_id=assembly_id, source="synthetic", family=family, parts=orient(parts, R), seed=seed)


def sample_assemblies(n: int, seed: int, families: list[str] | None = None,
                      weights: dict[str, float] | None = None) -> list[tuple[str, int]]:
    """n (family, per-assembly seed) pairs, deterministic in `seed`.

    Each family gets a share of the n assemblies proportional to its weight
    (default 1; largest remainders round), so even a small dataset has the
    intended mix; the list is then shuffled with the seed. Per-assembly seeds
    are distinct 31-bit integers.
    """
    names = list(FAMILIES) if not families else list(families)
    unknown = [f for f in names + list(weights or {}) if f not in FAMILIES]
    if unknown:
        raise KeyError(f"unknown assembly families {unknown}; choose from {sorted(FAMILIES)}")
    rng = np.random.default_rng(seed)
    p = np.array([float((weights or {}).get(f, 1.0)) for f in names])
    if np.any(p < 0) or p.sum() <= 0:
        raise ValueError("dataset.family_weights must be >= 0 and not all 0 for the chosen families")
    exact = n * p / p.sum()
    counts = np.floor(exact).astype(int)
    remainder = exact - counts
    order = rng.permutation(len(names))  # breaks ties between equal remainders by the seed
    for i in sorted(order, key=lambda i: -remainder[i])[: n - counts.sum()]:
        counts[i] += 1
    chosen = [names[i] for i in range(len(names)) for _ in range(counts[i])]
    chosen = [chosen[i] for i in rng.permutation(n)]
    seeds = rng.choice(2**31 - 1, size=n, replace=False)
    return [(f, int(s)) for f, s in zip(chosen, seeds)]
