"""The mandible's rotation as a unit quaternion ``q`` (w, x, y, z), body to world, the
unloaded orientation being the identity: its matrix, its rotation vector, and the two
updates by a world-frame rotation vector (exact, for the reference Newton; first order
and without trigonometry, for the fast path)."""

from __future__ import annotations

import numpy as np

from jawlab.solvers.kernel._jit import njit


@njit(cache=True, _nrt=False)
def _quat_to_mat(q, rot):
    """Rotation matrix (row-major 9) of the unit quaternion ``q`` (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    rot[0] = 1.0 - 2.0 * (y * y + z * z)
    rot[1] = 2.0 * (x * y - w * z)
    rot[2] = 2.0 * (x * z + w * y)
    rot[3] = 2.0 * (x * y + w * z)
    rot[4] = 1.0 - 2.0 * (x * x + z * z)
    rot[5] = 2.0 * (y * z - w * x)
    rot[6] = 2.0 * (x * z - w * y)
    rot[7] = 2.0 * (y * z + w * x)
    rot[8] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, _nrt=False)
def _rotate_world(q, vx, vy, vz):
    """``q <- quat(v) * q``: rotate by the world-frame rotation vector ``v`` (rad)."""
    angle = np.sqrt(vx * vx + vy * vy + vz * vz)
    # sin(angle/2)/angle, whose Taylor series is exact to rounding below 1e-4 rad.
    sinc = 0.5 - angle * angle / 48.0 if angle < 1e-4 else np.sin(0.5 * angle) / angle
    aw, ax, ay, az = np.cos(0.5 * angle), vx * sinc, vy * sinc, vz * sinc
    bw, bx, by, bz = q[0], q[1], q[2], q[3]
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    # Renormalise so rounding never accumulates into a non-rotation.
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    q[0], q[1], q[2], q[3] = w / norm, x / norm, y / norm, z / norm


@njit(cache=True, _nrt=False)
def _quat_to_rotvec(q, out):
    """Rotation vector (rad) of the unit quaternion ``q``, angle in [0, pi]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    if w < 0.0:  # q and -q are the same rotation; take the short way round
        w, x, y, z = -w, -x, -y, -z
    s = np.sqrt(x * x + y * y + z * z)
    scale = 2.0 if s < 1e-12 else 2.0 * np.arctan2(s, w) / s
    out[0], out[1], out[2] = x * scale, y * scale, z * scale


@njit(cache=True, _nrt=False)
def _retract(q, vx, vy, vz):
    """``q <- normalise(q + quat(0, v/2) * q)``: a rotation by the world-frame vector
    ``v`` to first order (angle ``2 atan(|v|/2)``), without trigonometry."""
    hx, hy, hz = 0.5 * vx, 0.5 * vy, 0.5 * vz
    bw, bx, by, bz = q[0], q[1], q[2], q[3]
    w = bw - hx * bx - hy * by - hz * bz
    x = bx + hx * bw + hy * bz - hz * by
    y = by - hx * bz + hy * bw + hz * bx
    z = bz + hx * by - hy * bx + hz * bw
    inv = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
    q[0], q[1], q[2], q[3] = w * inv, x * inv, y * inv, z * inv
