"""Motion primitives a part can be pushed along, and their poses.

A segment starts at a displacement D0 (4x4, world frame, relative to the
assembled pose) and applies a one-parameter world-frame motion M(s):

    translate:  M(s) = T(s u)                                  s = travel
    rotate:     M(s) = T(c) R(u, s) T(-c)                      s = angle (rad)
    screw:      M(s) = T(c + s u) R(u, 2 pi s / p) T(-c)       s = travel, p = pitch (signed:
                                                               p > 0 right-handed, p < 0 left-handed)

so D(s) = M(s) D0, with c the part's centre at D0 (D0 applied to the assembled
centre of mass). Axes u are the 3 world axes and the part's 3 principal axes
(which turn with the part), both signs; a principal axis within
`axis_merge_deg` of a world axis is dropped as a duplicate. The estimated
screw pitch is `screw_pitch_diameter_ratio` x the part's diameter about the
axis (2 x the median distance of its samples from the axis; ISO coarse threads
have pitch ~0.15 x diameter), plus any `screw_pitches_rel` x L.

`rate` is the largest speed of any point of the part per unit s (1 for a
translation, r for a rotation, sqrt(1 + (2 pi r / p)^2) for a screw, r the
part's radius), which turns a displacement step into a parameter step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .collision import PartGeometry


@dataclass(frozen=True)
class Action:
    kind: str  # "translate", "rotate" or "screw"
    axis: tuple[float, float, float]  # unit vector: world frame, or the part's assembled frame if body
    body: bool  # axis turns with the part (principal axes) or stays fixed (world axes)
    pitch: float = 0.0  # screw only, signed by handedness

    def world_axis(self, D0: np.ndarray) -> np.ndarray:
        u = np.asarray(self.axis, float)
        return D0[:3, :3] @ u if self.body else u


def rotation_matrix(u: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(S, 3, 3) rotations by angles (S,) about unit axis u (Rodrigues)."""
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    a = np.asarray(angle, float)[:, None, None]
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)


def motion_poses(action: Action, D0: np.ndarray, centre: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(S, 4, 4) displacements D(s) = M(s) D0 for parameters s (S,)."""
    s = np.asarray(s, float)
    u = action.world_axis(D0)
    M = np.tile(np.eye(4), (len(s), 1, 1))
    if action.kind == "translate":
        M[:, :3, 3] = s[:, None] * u
    else:
        c = D0[:3, :3] @ centre + D0[:3, 3]
        angle = s if action.kind == "rotate" else 2 * np.pi * s / action.pitch
        R = rotation_matrix(u, angle)
        M[:, :3, :3] = R
        M[:, :3, 3] = c - R @ c
        if action.kind == "screw":
            M[:, :3, 3] += s[:, None] * u
    return M @ D0


def rate(action: Action, part: PartGeometry) -> float:
    if action.kind == "translate":
        return 1.0
    if action.kind == "rotate":
        return max(part.radius, 1e-12)
    return float(np.hypot(1.0, 2 * np.pi * part.radius / action.pitch))


def candidate_axes(part: PartGeometry, merge_deg: float) -> list[tuple[np.ndarray, bool]]:
    """World axes, then principal axes not within merge_deg of one kept already; (axis, body)."""
    axes: list[tuple[np.ndarray, bool]] = [(e, False) for e in np.eye(3)]
    cos_merge = np.cos(np.deg2rad(merge_deg))
    for k in range(3):
        a = part.axes[:, k] / np.linalg.norm(part.axes[:, k])
        if all(abs(a @ b) < cos_merge for b, _ in axes):
            axes.append((a, True))
    return axes


def estimated_pitch(part: PartGeometry, u: np.ndarray, ratio: float) -> float:
    rel = part.samples - part.centre
    radial = np.linalg.norm(rel - np.outer(rel @ u, u), axis=1)
    return float(ratio * 2 * np.median(radial))


def action_list(part: PartGeometry, away: np.ndarray, size: float, merge_deg: float,
                pitch_ratio: float, pitches_rel: list[float]) -> list[Action]:
    """All actions for a part, in the order a search tries them.

    Translations first, sorted so the directions pointing away from the fixed
    parts (`away`, a unit vector) come first; then rotations; then screws.
    """
    axes = candidate_axes(part, merge_deg)
    trans, rots, screws = [], [], []
    for a, body in axes:
        for sign in (1.0, -1.0):
            u = tuple(float(v) for v in sign * a)
            trans.append(Action("translate", u, body))
            rots.append(Action("rotate", u, body))
            pitches = [estimated_pitch(part, a, pitch_ratio)] + [p * size for p in pitches_rel]
            for p in pitches:
                if p <= 0:
                    continue
                for hand in (1.0, -1.0):
                    screws.append(Action("screw", u, body, hand * p))
    trans.sort(key=lambda act: -float(np.dot(act.axis, away)))
    return trans + rots + screws
