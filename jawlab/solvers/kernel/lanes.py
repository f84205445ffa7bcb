"""The fast path's wrench and Jacobian: the eight muscles as one branch-free map over
eight lanes.

The wrench and Jacobian evaluations treat the eight muscles as one branch-free map
over eight lanes (structure of arrays in one per-set scratch vector, an idle muscle
being a zero force), which LLVM vectorises, and sum the lanes in a fixed order
(:func:`_lanes_sum`); the springs are added after, by
:func:`jawlab.solvers.kernel.forces._spring_kinematics`.  The physics is that of
:func:`jawlab.solvers.kernel.forces._wrench`, to rounding.
"""

from __future__ import annotations

import numpy as np

from jawlab.solvers.kernel._jit import _VEC, njit
from jawlab.solvers.kernel.forces import _spring_kinematics
from jawlab.solvers.kernel.layout import (
    _G_COM,
    _G_FORCE,
    _G_ORIGIN,
    _G_R0,
    _G_WEIGHT,
    _N_POINTS,
    N_ACTUATORS,
)

# Lanes: the fast path's per-set scratch, rows of 8 (one lane per actuator) in one
# flat array, so that the per-muscle loops are maps over lanes with constant offsets
# (no aliasing to check) that LLVM vectorises.  Rows: lever arms x, y, z and origins
# x, y, z at the unloaded pose, max force, this case's force (activation x max force),
# then the per-lane terms summed by _wrench_only and _wrench_jac.
_L_R0, _L_ORIGIN, _L_FMAX, _L_FORCE, _L_TERMS = 0, 24, 48, 56, 64
_N_TERMS = 41  # wrench (6) and Jacobian (35) terms per lane
_N_LANES = _L_TERMS + 8 * _N_TERMS


@njit(**_VEC)
def _lanes_init(geom, lanes):
    """The geometry rows of ``lanes`` (_N_LANES,) from this set's ``geom``."""
    for k in range(N_ACTUATORS):
        for j in range(3):
            lanes[_L_R0 + 8 * j + k] = geom[_G_R0 + 3 * k + j]
            lanes[_L_ORIGIN + 8 * j + k] = geom[_G_ORIGIN + 3 * k + j]
        lanes[_L_FMAX + k] = geom[_G_FORCE + k]


@njit(**_VEC)
def _lanes_act(lanes, act):
    """This case's muscle forces (N) into ``lanes``."""
    for k in range(N_ACTUATORS):
        lanes[_L_FORCE + k] = act[k] * lanes[_L_FMAX + k]


@njit(**_VEC)
def _lanes_sum(lanes, row):
    """Sum of the eight lanes of term ``row``, as a fixed tree (4 + 4, 2 + 2, 1 + 1)."""
    b = _L_TERMS + 8 * row
    for k in range(4):
        lanes[b + k] += lanes[b + k + 4]
    return (lanes[b] + lanes[b + 2]) + (lanes[b + 1] + lanes[b + 3])


@njit(**_VEC)
def _wrench_only(geom, lanes, t, rot, g):
    """Net wrench at ``(t, rot)`` into ``g`` (the physics of :func:`~.forces._wrench`), the
    eight muscles as one branch-free map over lanes (an idle muscle has zero force),
    then summed lane by lane in a fixed order.  ``lanes`` from :func:`_lanes_init`
    and :func:`_lanes_act`."""
    tx, ty, tz = t[0], t[1], t[2]
    cx, cy, cz = geom[_G_COM] + tx, geom[_G_COM + 1] + ty, geom[_G_COM + 2] + tz
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = (rot[0], rot[1], rot[2], rot[3], rot[4], rot[5],
                                          rot[6], rot[7], rot[8])
    for k in range(N_ACTUATORS):
        x0, y0, z0 = lanes[_L_R0 + k], lanes[_L_R0 + 8 + k], lanes[_L_R0 + 16 + k]
        rx = r0 * x0 + r1 * y0 + r2 * z0
        ry = r3 * x0 + r4 * y0 + r5 * z0
        rz = r6 * x0 + r7 * y0 + r8 * z0
        dx = lanes[_L_ORIGIN + k] - (cx + rx)
        dy = lanes[_L_ORIGIN + 8 + k] - (cy + ry)
        dz = lanes[_L_ORIGIN + 16 + k] - (cz + rz)
        scale = lanes[_L_FORCE + k] / np.sqrt(dx * dx + dy * dy + dz * dz)
        px, py, pz = scale * dx, scale * dy, scale * dz
        lanes[_L_TERMS + k] = px
        lanes[_L_TERMS + 8 + k] = py
        lanes[_L_TERMS + 16 + k] = pz
        lanes[_L_TERMS + 24 + k] = ry * pz - rz * py
        lanes[_L_TERMS + 32 + k] = rz * px - rx * pz
        lanes[_L_TERMS + 40 + k] = rx * py - ry * px
    fx, fy, fz = _lanes_sum(lanes, 0), _lanes_sum(lanes, 1), _lanes_sum(lanes, 2)
    mx, my, mz = _lanes_sum(lanes, 3), _lanes_sum(lanes, 4), _lanes_sum(lanes, 5)
    fy -= geom[_G_WEIGHT]
    for k in range(N_ACTUATORS, _N_POINTS):
        rx, ry, rz, px, py, pz, _ = _spring_kinematics(geom, k, tx, ty, tz, rot)
        fx += px
        fy += py
        fz += pz
        mx += ry * pz - rz * py
        my += rz * px - rx * pz
        mz += rx * py - ry * px
    g[0], g[1], g[2], g[3], g[4], g[5] = fx, fy, fz, mx, my, mz


@njit(**_VEC)
def _wrench_jac(geom, lanes, t, rot, g, jac):
    """Net wrench and its Jacobian at ``(t, rot)``, equal to :func:`~.forces._wrench` with
    ``want_jac`` to rounding, but accumulated as sums of a few outer products: per
    point ``dF/dt = -alpha (I - u u^T)``, ``dF/dtheta = alpha (S_r + u w^T)``,
    ``dM/dtheta = r F^T - (F.r) I + alpha (r r^T - (r.r) I + w w^T)``, ``w = r x u``.
    The muscles' terms are a branch-free map over lanes, summed as in
    :func:`_wrench_only`."""
    tx, ty, tz = t[0], t[1], t[2]
    cx, cy, cz = geom[_G_COM] + tx, geom[_G_COM + 1] + ty, geom[_G_COM + 2] + tz
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = (rot[0], rot[1], rot[2], rot[3], rot[4], rot[5],
                                          rot[6], rot[7], rot[8])
    for k in range(N_ACTUATORS):
        x0, y0, z0 = lanes[_L_R0 + k], lanes[_L_R0 + 8 + k], lanes[_L_R0 + 16 + k]
        rx = r0 * x0 + r1 * y0 + r2 * z0
        ry = r3 * x0 + r4 * y0 + r5 * z0
        rz = r6 * x0 + r7 * y0 + r8 * z0
        dx = lanes[_L_ORIGIN + k] - (cx + rx)
        dy = lanes[_L_ORIGIN + 8 + k] - (cy + ry)
        dz = lanes[_L_ORIGIN + 16 + k] - (cz + rz)
        inv_length = 1.0 / np.sqrt(dx * dx + dy * dy + dz * dz)
        alpha = lanes[_L_FORCE + k] * inv_length  # force / length
        ux, uy, uz = dx * inv_length, dy * inv_length, dz * inv_length
        px, py, pz = alpha * dx, alpha * dy, alpha * dz
        wx, wy, wz = ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux
        aux, auy, auz = alpha * ux, alpha * uy, alpha * uz
        awx, awy, awz = alpha * wx, alpha * wy, alpha * wz
        arx_, ary_, arz_ = alpha * rx, alpha * ry, alpha * rz
        lanes[_L_TERMS + 0 + k] = px  # fx
        lanes[_L_TERMS + 8 + k] = py  # fy
        lanes[_L_TERMS + 16 + k] = pz  # fz
        lanes[_L_TERMS + 24 + k] = ry * pz - rz * py  # mx
        lanes[_L_TERMS + 32 + k] = rz * px - rx * pz  # my
        lanes[_L_TERMS + 40 + k] = rx * py - ry * px  # mz
        lanes[_L_TERMS + 48 + k] = alpha  # s_a
        lanes[_L_TERMS + 56 + k] = arx_  # arx
        lanes[_L_TERMS + 64 + k] = ary_  # ary
        lanes[_L_TERMS + 72 + k] = arz_  # arz
        lanes[_L_TERMS + 80 + k] = aux * ux  # uu00
        lanes[_L_TERMS + 88 + k] = aux * uy  # uu01
        lanes[_L_TERMS + 96 + k] = aux * uz  # uu02
        lanes[_L_TERMS + 104 + k] = auy * uy  # uu11
        lanes[_L_TERMS + 112 + k] = auy * uz  # uu12
        lanes[_L_TERMS + 120 + k] = auz * uz  # uu22
        lanes[_L_TERMS + 128 + k] = aux * wx  # uw00
        lanes[_L_TERMS + 136 + k] = aux * wy  # uw01
        lanes[_L_TERMS + 144 + k] = aux * wz  # uw02
        lanes[_L_TERMS + 152 + k] = auy * wx  # uw10
        lanes[_L_TERMS + 160 + k] = auy * wy  # uw11
        lanes[_L_TERMS + 168 + k] = auy * wz  # uw12
        lanes[_L_TERMS + 176 + k] = auz * wx  # uw20
        lanes[_L_TERMS + 184 + k] = auz * wy  # uw21
        lanes[_L_TERMS + 192 + k] = auz * wz  # uw22
        lanes[_L_TERMS + 200 + k] = rx * px  # rf00
        lanes[_L_TERMS + 208 + k] = rx * py  # rf01
        lanes[_L_TERMS + 216 + k] = rx * pz  # rf02
        lanes[_L_TERMS + 224 + k] = ry * px  # rf10
        lanes[_L_TERMS + 232 + k] = ry * py  # rf11
        lanes[_L_TERMS + 240 + k] = ry * pz  # rf12
        lanes[_L_TERMS + 248 + k] = rz * px  # rf20
        lanes[_L_TERMS + 256 + k] = rz * py  # rf21
        lanes[_L_TERMS + 264 + k] = rz * pz  # rf22
        lanes[_L_TERMS + 272 + k] = arx_ * rx + awx * wx  # rr00
        lanes[_L_TERMS + 280 + k] = arx_ * ry + awx * wy  # rr01
        lanes[_L_TERMS + 288 + k] = arx_ * rz + awx * wz  # rr02
        lanes[_L_TERMS + 296 + k] = ary_ * ry + awy * wy  # rr11
        lanes[_L_TERMS + 304 + k] = ary_ * rz + awy * wz  # rr12
        lanes[_L_TERMS + 312 + k] = arz_ * rz + awz * wz  # rr22
        lanes[_L_TERMS + 320 + k] = px * rx + py * ry + pz * rz + arx_ * rx + ary_ * ry + arz_ * rz
    # sums over the muscles: wrench; sum alpha; sum alpha r; sum alpha u u^T
    # (symmetric); sum alpha u w^T; sum r F^T; sum alpha (r r^T + w w^T) (symmetric)
    # and the diagonal sum F.r + alpha r.r
    fx, fy, fz, mx = _lanes_sum(lanes, 0), _lanes_sum(lanes, 1), _lanes_sum(lanes, 2), _lanes_sum(lanes, 3)
    my, mz, s_a, arx = _lanes_sum(lanes, 4), _lanes_sum(lanes, 5), _lanes_sum(lanes, 6), _lanes_sum(lanes, 7)
    ary, arz, uu00, uu01 = _lanes_sum(lanes, 8), _lanes_sum(lanes, 9), _lanes_sum(lanes, 10), _lanes_sum(lanes, 11)
    uu02, uu11, uu12, uu22 = _lanes_sum(lanes, 12), _lanes_sum(lanes, 13), _lanes_sum(lanes, 14), _lanes_sum(lanes, 15)
    uw00, uw01, uw02, uw10 = _lanes_sum(lanes, 16), _lanes_sum(lanes, 17), _lanes_sum(lanes, 18), _lanes_sum(lanes, 19)
    uw11, uw12, uw20, uw21 = _lanes_sum(lanes, 20), _lanes_sum(lanes, 21), _lanes_sum(lanes, 22), _lanes_sum(lanes, 23)
    uw22, rf00, rf01, rf02 = _lanes_sum(lanes, 24), _lanes_sum(lanes, 25), _lanes_sum(lanes, 26), _lanes_sum(lanes, 27)
    rf10, rf11, rf12, rf20 = _lanes_sum(lanes, 28), _lanes_sum(lanes, 29), _lanes_sum(lanes, 30), _lanes_sum(lanes, 31)
    rf21, rf22, rr00, rr01 = _lanes_sum(lanes, 32), _lanes_sum(lanes, 33), _lanes_sum(lanes, 34), _lanes_sum(lanes, 35)
    rr02, rr11, rr12, rr22 = _lanes_sum(lanes, 36), _lanes_sum(lanes, 37), _lanes_sum(lanes, 38), _lanes_sum(lanes, 39)
    diag = _lanes_sum(lanes, 40)
    fy -= geom[_G_WEIGHT]
    for k in range(N_ACTUATORS, _N_POINTS):
        rx, ry, rz, px, py, pz, stiff = _spring_kinematics(geom, k, tx, ty, tz, rot)
        fx += px
        fy += py
        fz += pz
        mx += ry * pz - rz * py
        my += rz * px - rx * pz
        mz += rx * py - ry * px
        s_a += stiff
        arx_, ary_, arz_ = stiff * rx, stiff * ry, stiff * rz
        arx += arx_
        ary += ary_
        arz += arz_
        rf00 += rx * px
        rf01 += rx * py
        rf02 += rx * pz
        rf10 += ry * px
        rf11 += ry * py
        rf12 += ry * pz
        rf20 += rz * px
        rf21 += rz * py
        rf22 += rz * pz
        rr00 += arx_ * rx
        rr01 += arx_ * ry
        rr02 += arx_ * rz
        rr11 += ary_ * ry
        rr12 += ary_ * rz
        rr22 += arz_ * rz
        diag += px * rx + py * ry + pz * rz + arx_ * rx + ary_ * ry + arz_ * rz
    g[0], g[1], g[2], g[3], g[4], g[5] = fx, fy, fz, mx, my, mz
    # dF/dt = -sum alpha (I - u u^T)
    jac[0, 0], jac[0, 1], jac[0, 2] = uu00 - s_a, uu01, uu02
    jac[1, 0], jac[1, 1], jac[1, 2] = uu01, uu11 - s_a, uu12
    jac[2, 0], jac[2, 1], jac[2, 2] = uu02, uu12, uu22 - s_a
    # dF/dtheta = skew(sum alpha r) + sum alpha u w^T; dM/dt is its transpose
    jac[0, 3], jac[0, 4], jac[0, 5] = uw00, uw01 - arz, uw02 + ary
    jac[1, 3], jac[1, 4], jac[1, 5] = uw10 + arz, uw11, uw12 - arx
    jac[2, 3], jac[2, 4], jac[2, 5] = uw20 - ary, uw21 + arx, uw22
    for i in range(3):
        for j in range(3):
            jac[3 + i, j] = jac[j, 3 + i]
    # dM/dtheta = sum r F^T - (F.r) I + alpha (r r^T - (r.r) I + w w^T)
    jac[3, 3], jac[3, 4], jac[3, 5] = rf00 + rr00 - diag, rf01 + rr01, rf02 + rr02
    jac[4, 3], jac[4, 4], jac[4, 5] = rf10 + rr01, rf11 + rr11 - diag, rf12 + rr12
    jac[5, 3], jac[5, 4], jac[5, 5] = rf20 + rr02, rf21 + rr12, rf22 + rr22 - diag
