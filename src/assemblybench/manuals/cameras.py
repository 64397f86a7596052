"""The fixed set of isometric cameras and their orthographic framing.

A camera is a viewing direction on a sphere around the object: azimuth about
the world up axis and elevation above the horizontal plane (negative looks from
below). Every camera is orthographic (parallel projection), so a part's size in
the picture does not depend on its depth. The frame of one camera is fixed per
assembly from the assembled object, so all steps of a manual line up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

UP_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class Camera:
    """A viewing direction; `name` is stable across assemblies (e.g. "az045_el+35")."""

    name: str
    azimuth_deg: float
    elevation_deg: float
    up_axis: str = "z"

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward) unit vectors in the world; forward points into the scene."""
        up_world = np.zeros(3)
        up_world[UP_AXES[self.up_axis]] = 1.0
        # two horizontal axes completing a right-handed frame with up_world
        h1 = np.roll(up_world, 1)
        h2 = np.cross(up_world, h1)
        az, el = np.radians(self.azimuth_deg), np.radians(self.elevation_deg)
        # unit vector from the object towards the eye
        to_eye = np.cos(el) * (np.cos(az) * h1 + np.sin(az) * h2) + np.sin(el) * up_world
        forward = -to_eye
        right = np.cross(forward, up_world)
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        return right, up, forward


def manual_frame(azimuth_deg: float, up_axis: str = "z") -> np.ndarray:
    """Quaternion (w, x, y, z) of the turn about the up axis by -`azimuth_deg`: it maps
    world coordinates to the frame of a manual drawn from that azimuth, where the
    camera looks from azimuth 0 (the first horizontal axis of ``Camera.basis``).

    The cameras are 90 degrees apart about the up axis, so an assembly and its
    quarter turn have the same diagrams: coordinates in this frame are what the
    manual determines (world coordinates are not).
    """
    if up_axis not in UP_AXES:
        raise ValueError(f"up_axis must be one of {sorted(UP_AXES)}, got {up_axis!r}")
    half = -0.5 * np.radians(azimuth_deg)
    q = np.zeros(4)
    q[0] = np.cos(half)
    q[1 + UP_AXES[up_axis]] = np.sin(half)
    return q


def isometric_cameras(
    azimuths_deg: tuple[float, ...] = (45.0, 135.0, 225.0, 315.0),
    elevations_deg: tuple[float, ...] = (35.264, -35.264),
    up_axis: str = "z",
) -> list[Camera]:
    """All azimuth x elevation combinations; 35.264 deg is the true isometric elevation."""
    if up_axis not in UP_AXES:
        raise ValueError(f"up_axis must be one of {sorted(UP_AXES)}, got {up_axis!r}")
    cams = []
    for el in elevations_deg:
        for az in azimuths_deg:
            cams.append(Camera(f"az{az:03.0f}_el{el:+03.0f}", float(az), float(el), up_axis))
    return cams


@dataclass(frozen=True)
class Framing:
    """Orthographic frame of one camera: the picture covers [cx +- half] x [cy +- half]
    in (right, up) coordinates and depths [near, far] along forward."""

    camera: Camera
    cx: float
    cy: float
    half: float
    near: float
    far: float

    def view_coords(self, points: np.ndarray) -> np.ndarray:
        """(n, 3) world points -> (n, 3) camera coordinates (x right, y up, z depth into scene)."""
        r, u, f = self.camera.basis()
        return np.asarray(points, float) @ np.stack([r, u, f], axis=1)

    def matrix(self) -> np.ndarray:
        """4x4 world -> clip matrix (row-major, acts on column vectors)."""
        r, u, f = self.camera.basis()
        depth = self.far - self.near
        M = np.zeros((4, 4))
        M[0, :3], M[0, 3] = r / self.half, -self.cx / self.half
        M[1, :3], M[1, 3] = u / self.half, -self.cy / self.half
        # depth into the scene maps near -> -1, far -> +1 (linear: orthographic)
        M[2, :3], M[2, 3] = 2 * f / depth, -2 * self.near / depth - 1
        M[3, 3] = 1.0
        return M

    def pixel_size(self, size_px: int) -> float:
        """World length of one pixel at a square image of `size_px`."""
        return 2 * self.half / size_px


def frame_camera(camera: Camera, points: np.ndarray, margin: float = 0.06) -> Framing:
    """Frame `points` (the assembled object's vertices) centred, square, with `margin`
    (fraction of the half-size) of white around the object."""
    pts = np.asarray(points, float)
    r, u, f = camera.basis()
    x, y, z = pts @ r, pts @ u, pts @ f
    half = 0.5 * max(np.ptp(x), np.ptp(y), 1e-9) * (1 + margin)
    pad = 0.05 * max(np.ptp(z), half) + 1e-9
    return Framing(
        camera=camera,
        cx=float(0.5 * (x.min() + x.max())),
        cy=float(0.5 * (y.min() + y.max())),
        half=float(half),
        near=float(z.min() - pad),
        far=float(z.max() + pad),
    )
