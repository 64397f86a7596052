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
`axis_merge_deg` of a world axis is dropped as a duplicate. Screw pitches: the
lead of a helix the part carries about that axis (`helix_lead`, found from the
geometry), else, if configured, `screw_pitch_diameter_ratio` x the part's
diameter about the axis (ISO coarse threads: ~0.15) and `screw_pitches_rel` x L,
both handednesses.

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
    """ISO-like fallback pitch: ratio x the part's diameter about axis u (2 x median sample distance)."""
    rel = part.samples - part.centre
    radial = np.linalg.norm(rel - np.outer(rel @ u, u), axis=1)
    return float(ratio * 2 * np.median(radial))


def helix_lead(part: PartGeometry, u: np.ndarray, turn_deg: float = 10.0, n_points: int = 600,
               min_score: float = 0.2) -> float | None:
    """Signed lead of a helical surface about axis u through the centre, or None if there is none.

    A thread is invariant under its own screw motion: turning the part by a
    small angle a while advancing it lead * a / 360 along u leaves its thread
    surface on itself. Samples that a pure turn already keeps on the surface
    (within eps = 0.01 x radius: round and flat end faces) say nothing and are
    set aside; score(lead) = fraction of the others that the screw motion keeps
    on the surface. The best lead over a log grid (both handednesses,
    0.05..20 x radius), refined once, is kept when it scores >= `min_score`
    (a thread flank is a sizeable share of what a turn moves; the faces of a
    prism or a lug never come back). The lead is then refined over the good
    leads by the mean distance to the surface after a 3x larger turn (the
    fraction is flat there, as thread flanks are nearly radial).
    """
    key = (tuple(np.round(u, 6)), turn_deg)
    if key in part.leads:
        return part.leads[key]
    idx = np.linspace(0, len(part.samples) - 1, min(n_points, len(part.samples))).astype(int)
    pts = part.samples[idx]
    eps = 0.01 * part.radius
    a = np.deg2rad(turn_deg)
    R = rotation_matrix(u, np.array([a]))[0]
    turned = (pts - part.centre) @ R.T + part.centre
    turned = turned[np.abs(part.signed_distance(turned, 2 * eps)) >= eps]
    result = None
    if len(turned) >= 0.05 * len(pts):

        def score(lead: float) -> float:
            moved = turned + (lead * a / (2 * np.pi)) * u
            return float(np.mean(np.abs(part.signed_distance(moved, 2 * eps)) < eps))

        grid = np.geomspace(0.05, 20.0, 48) * part.radius
        leads = np.concatenate([grid, -grid])
        scores = np.array([score(p) for p in leads])
        k = int(np.argmax(scores))
        if scores[k] >= min_score:
            # the fraction is flat near the true lead (flanks are nearly radial): refine on the
            # mean distance to the surface after a larger turn, over the plateau of good leads
            good = leads[(scores >= 0.8 * scores[k]) & (np.sign(leads) == np.sign(leads[k]))]
            lo, hi = np.min(np.abs(good)) / 1.2, np.max(np.abs(good)) * 1.2
            big = np.deg2rad(3 * turn_deg)
            R3 = rotation_matrix(u, np.array([big]))[0]
            turned3 = (pts - part.centre) @ R3.T + part.centre
            turned3 = turned3[np.abs(part.signed_distance(turned3, 2 * eps)) >= eps]
            cap = 4 * eps

            def spread(lead: float) -> float:
                moved = turned3 + (lead * big / (2 * np.pi)) * u
                return float(np.mean(np.minimum(np.abs(part.signed_distance(moved, cap)), cap)))

            fine = np.sign(leads[k]) * np.linspace(lo, hi, 41)
            result = float(fine[int(np.argmin([spread(p) for p in fine]))])
    part.leads[key] = result
    return result


def action_list(part: PartGeometry, away: np.ndarray, size: float, merge_deg: float,
                pitch_ratio: float, pitches_rel: list[float], straight_only: bool = False) -> list[Action]:
    """All actions for a part, in the order a search tries them.

    Translations first, sorted so the directions pointing away from the fixed
    parts (`away`, a unit vector) come first; then rotations; then screws: along
    a detected helix (`helix_lead`) if the part has one about that axis, else
    both handednesses of the fallback pitch and of `pitches_rel` x L.
    With `straight_only`, translations alone (a first, cheap attempt).
    """
    axes = candidate_axes(part, merge_deg)
    trans, rots, screws = [], [], []
    for a, body in axes:
        for sign in (1.0, -1.0):
            u = tuple(float(v) for v in sign * a)
            trans.append(Action("translate", u, body))
            rots.append(Action("rotate", u, body))
    trans.sort(key=lambda act: -float(np.dot(act.axis, away)))
    if straight_only:
        return trans
    for a, body in axes:
        lead = helix_lead(part, a)
        for sign in (1.0, -1.0):
            u = tuple(float(v) for v in sign * a)
            if lead is not None:
                screws.append(Action("screw", u, body, lead))  # the same helix, both ways along it
                continue
            fallback = [estimated_pitch(part, a, pitch_ratio)] if pitch_ratio > 0 else []
            for p in fallback + [q * size for q in pitches_rel]:
                if p > 0:
                    screws.extend(Action("screw", u, body, hand * p) for hand in (1.0, -1.0))
    return trans + rots + screws
