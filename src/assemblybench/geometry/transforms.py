"""Rigid poses: quaternions (w, x, y, z), 4x4 matrices and their conversions.

Everything here takes and returns numpy arrays so it can be tested by hand and
shared by the planner, the renderer, the simulator and the metrics.
"""

from __future__ import annotations

import numpy as np

# a quaternion component this small is zero up to rounding when its sign is chosen
QUAT_SIGN_TIE = 1e-12


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) with w >= 0 (q and -q are the same rotation).

    A half turn has w = 0 up to rounding, and rounding would pick its sign: there the first
    of x, y, z that is clearly non-zero is made positive instead."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    lead = np.argmax(np.abs(q) > QUAT_SIGN_TIE, axis=-1)[..., None]
    return np.where(np.take_along_axis(q, lead, axis=-1) < 0, -q, q)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (w, x, y, z) -> (..., 3, 3) rotation matrices."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions (w, x, y, z), w >= 0."""
    R = np.asarray(R, dtype=float)
    flat = R.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for i, m in enumerate(flat):
        tr = np.trace(m)
        if tr > 0:
            s = np.sqrt(tr + 1.0) * 2
            out[i] = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
            s = np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
            out[i] = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        elif m[1, 1] > m[2, 2]:
            s = np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
            out[i] = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
        else:
            s = np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
            out[i] = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    return quat_normalize(out).reshape(R.shape[:-2] + (4,))


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (apply b, then a)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def quat_slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions a (s=0) and b (s=1)."""
    a = quat_normalize(a)
    b = quat_normalize(b)
    dot = float(np.dot(a, b))
    if dot < 0:
        b, dot = -b, -dot
    if dot > 0.9995:
        return quat_normalize(a + s * (b - a))
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    return (np.sin((1 - s) * theta) * a + np.sin(s * theta) * b) / np.sin(theta)


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (radians) between unit quaternions a and b."""
    dot = np.abs(np.sum(quat_normalize(a) * quat_normalize(b), axis=-1))
    return 2 * np.arccos(np.clip(dot, -1.0, 1.0))


def pose_to_matrix(pose: np.ndarray) -> np.ndarray:
    """(..., 7) poses (qw, qx, qy, qz, tx, ty, tz) -> (..., 4, 4) matrices."""
    pose = np.asarray(pose, dtype=float)
    M = np.zeros(pose.shape[:-1] + (4, 4))
    M[..., :3, :3] = quat_to_matrix(pose[..., :4])
    M[..., :3, 3] = pose[..., 4:]
    M[..., 3, 3] = 1.0
    return M


def matrix_to_pose(M: np.ndarray) -> np.ndarray:
    """(..., 4, 4) rigid matrices -> (..., 7) poses (qw, qx, qy, qz, tx, ty, tz)."""
    M = np.asarray(M, dtype=float)
    return np.concatenate([matrix_to_quat(M[..., :3, :3]), M[..., :3, 3]], axis=-1)


def apply_pose(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map (n, 3) canonical-frame points to the world by a (7,) pose."""
    pose = np.asarray(pose, dtype=float)
    return np.asarray(points, float) @ quat_to_matrix(pose[:4]).T + pose[4:]
