"""The fast path with patterns as SIMD lanes: the algorithm of
:mod:`jawlab.solvers.kernel.fast` for :data:`W` activation rows of one parameter set at
once, each row a lane.

Why lanes of patterns
---------------------
An equilibrium is a 6 x 6 Newton iteration: a few hundred floating-point operations
in short dependent chains (the 6 x 6 factorisation and substitution, the rotation
update, the springs, the convergence tests), which one pattern at a time leaves the
vector units idle.  Here every step of the iteration is a loop over :data:`W` patterns
innermost, over rows of one flat scratch vector at constant offsets, which LLVM turns
into vector instructions (AVX2: four doubles), so one iteration of all ``W`` lanes costs
little more than one pattern's did.  The price is that a block iterates until its
slowest lane has stopped (about one iteration more than the average lane).

Each lane is that pattern's own iteration
-----------------------------------------
The lanes advance in step (iteration ``it`` of every lane at once), but what a lane
computes depends only on its own row: its Newton and chord steps, its decision to take
a fresh Jacobian, its pivoting fallback and its stopping test.  Where one lane needs a
fresh Jacobian it is evaluated for all lanes, but only the lanes that asked for it use
it (its wrench included: the others keep the wrench-only evaluation's).  A lane that
has stopped is frozen (its pose is no longer updated) while the others go on, and a
block padded past the last row repeats that row, never reported.  So every result
depends on its own parameter set and row only, never on the rows it shares a block
with nor on its place in the block (tests solve rows alone, reversed and shuffled and
compare the bits).
"""

from __future__ import annotations

import numpy as np

from jawlab.solvers.kernel._jit import _VEC, njit
from jawlab.solvers.kernel.convergence import _COS_HALF_MAX, FORCE_TOL, MOMENT_TOL, STEP_TOL
from jawlab.solvers.kernel.fast import _CHORD_RATIO, _PIVOT_KEEP, _assemble, _lu6
from jawlab.solvers.kernel.forces import _spring_pull, _spring_stiffness
from jawlab.solvers.kernel.layout import (
    _G_COM,
    _G_FORCE,
    _G_ORIGIN,
    _G_R0,
    _G_WEIGHT,
    _N_POINTS,
    N_ACTUATORS,
)

#: Patterns per block: two AVX2 registers of doubles per lane row (four lanes leave
#: most loops too short for LLVM to vectorise; sixteen wait longer for the slowest lane).
W = 8

# The block's scratch: rows of W lanes in one flat float64 vector, row r of a field at
# offset + r * W.
_B_T = 0  # translation (3), m
_B_Q = _B_T + 3 * W  # quaternion (4)
_B_R = _B_Q + 4 * W  # rotation matrix (9)
_B_G = _B_R + 9 * W  # net wrench (6)
_B_GJ = _B_G + 6 * W  # net wrench as the Jacobian's evaluation rounds it (6)
_B_JAC = _B_GJ + 6 * W  # Jacobian | wrench (6 x 7), as evaluated
_B_WORK = _B_JAC + 42 * W  # (6 x 7) being factorised
_B_FAC = _B_WORK + 42 * W  # (6 x 7) factorised
_B_DX = _B_FAC + 42 * W  # Newton step (6)
_B_STEP = _B_DX + 6 * W  # the last step's max-norm
_B_NEW = _B_STEP + W  # this step's max-norm
_B_ACT = _B_NEW + W  # activations (8)
_B_FORCE = _B_ACT + N_ACTUATORS * W  # muscle forces (8), N
_B_LIVE = _B_FORCE + N_ACTUATORS * W  # 1.0 while the lane iterates
_B_REFRESH = _B_LIVE + W  # 1.0: the lane takes a fresh Jacobian
_B_OK = _B_REFRESH + W  # 1.0: the unpivoted factorisation held
_N_TERMS = 41  # per-muscle terms of the Jacobian's evaluation (6 of them the wrench's)
_B_TERMS = _B_OK + W  # (8 muscles, _N_TERMS): muscle k's term r at k _N_TERMS W + r W
_B_SUM = _B_TERMS + _N_TERMS * N_ACTUATORS * W  # (_N_TERMS) the terms summed, springs added
N_BLOCK = _B_SUM + _N_TERMS * W
#: The block's integer scratch: row order of each lane's factorisation (6), status (1),
#: and whether any lane's factorisation exchanged rows.
_P_PERM, _P_STATUS, _P_PIVOTED = 0, 6 * W, 7 * W
N_BLOCK_INT = 7 * W + 1


@njit(**_VEC)
def _block_rot(S):
    """Rotation matrices of the lanes' quaternions (the arithmetic of
    :func:`~jawlab.solvers.kernel.pose._quat_to_mat`)."""
    for v in range(W):
        w, x, y, z = S[_B_Q + v], S[_B_Q + W + v], S[_B_Q + 2 * W + v], S[_B_Q + 3 * W + v]
        S[_B_R + v] = 1.0 - 2.0 * (y * y + z * z)
        S[_B_R + W + v] = 2.0 * (x * y - w * z)
        S[_B_R + 2 * W + v] = 2.0 * (x * z + w * y)
        S[_B_R + 3 * W + v] = 2.0 * (x * y + w * z)
        S[_B_R + 4 * W + v] = 1.0 - 2.0 * (x * x + z * z)
        S[_B_R + 5 * W + v] = 2.0 * (y * z - w * x)
        S[_B_R + 6 * W + v] = 2.0 * (x * z - w * y)
        S[_B_R + 7 * W + v] = 2.0 * (y * z + w * x)
        S[_B_R + 8 * W + v] = 1.0 - 2.0 * (x * x + y * y)


@njit(**_VEC)
def _block_start(geom, lin, S, act, flat):
    """Unloaded pose, muscle forces and the assembled linear parts of every lane
    (``S[_B_ACT]`` holds the activations).  The assembly is
    :func:`~jawlab.solvers.kernel.fast._assemble` itself, lane by lane (contiguous over
    the 42 entries, where it vectorises), scattered into the lanes; ``act`` (8,) and
    ``flat`` (42,) are scratch."""
    for v in range(W):
        S[_B_T + v] = 0.0
        S[_B_T + W + v] = 0.0
        S[_B_T + 2 * W + v] = 0.0
        S[_B_Q + v] = 1.0
        S[_B_Q + W + v] = 0.0
        S[_B_Q + 2 * W + v] = 0.0
        S[_B_Q + 3 * W + v] = 0.0
    for k in range(N_ACTUATORS):
        fmax = geom[_G_FORCE + k]
        for v in range(W):
            S[_B_FORCE + k * W + v] = S[_B_ACT + k * W + v] * fmax
    for v in range(W):
        for k in range(N_ACTUATORS):
            act[k] = S[_B_ACT + k * W + v]
        _assemble(lin, act, flat)
        for i in range(42):
            S[_B_JAC + i * W + v] = flat[i]
    for i in range(6):
        for v in range(W):
            S[_B_G + i * W + v] = S[_B_JAC + (7 * i + 6) * W + v]


@njit(**_VEC)
def _lane_arm(S, v, x0, y0, z0):
    """Lane ``v``'s lever arm ``r = R p0`` of the body point at unloaded offset ``p0``
    from the centre of mass (m)."""
    return (S[_B_R + v] * x0 + S[_B_R + W + v] * y0 + S[_B_R + 2 * W + v] * z0,
            S[_B_R + 3 * W + v] * x0 + S[_B_R + 4 * W + v] * y0 + S[_B_R + 5 * W + v] * z0,
            S[_B_R + 6 * W + v] * x0 + S[_B_R + 7 * W + v] * y0 + S[_B_R + 8 * W + v] * z0)


@njit(**_VEC)
def _block_wrench(geom, S, out):
    """Net wrench of every lane into ``S[out:out + 6W]``: the arithmetic of
    :func:`~jawlab.solvers.kernel.forces._wrench`'s physics, lane by lane."""
    # The muscle's constants are read before the lanes' loop, not in it: LLVM cannot tell
    # that the loop's stores into S leave geom alone, and reading geom in the loop keeps
    # it from vectorising (1.45x slower, measured).  Hence the same opening in
    # _block_wrench and _block_wrench_jac.
    c0, c1, c2 = geom[_G_COM], geom[_G_COM + 1], geom[_G_COM + 2]
    for k in range(N_ACTUATORS):
        x0, y0, z0 = geom[_G_R0 + 3 * k], geom[_G_R0 + 3 * k + 1], geom[_G_R0 + 3 * k + 2]
        ox, oy, oz = (geom[_G_ORIGIN + 3 * k], geom[_G_ORIGIN + 3 * k + 1],
                      geom[_G_ORIGIN + 3 * k + 2])
        for v in range(W):
            rx, ry, rz = _lane_arm(S, v, x0, y0, z0)
            dx = ox - ((c0 + S[_B_T + v]) + rx)
            dy = oy - ((c1 + S[_B_T + W + v]) + ry)
            dz = oz - ((c2 + S[_B_T + 2 * W + v]) + rz)
            scale = S[_B_FORCE + k * W + v] / np.sqrt(dx * dx + dy * dy + dz * dz)
            px, py, pz = scale * dx, scale * dy, scale * dz
            b = _B_TERMS + k * (_N_TERMS * W) + v
            S[b] = px
            S[b + W] = py
            S[b + 2 * W] = pz
            S[b + 3 * W] = ry * pz - rz * py
            S[b + 4 * W] = rz * px - rx * pz
            S[b + 5 * W] = rx * py - ry * px
    _block_sums(S, 6, out)
    _block_springs(geom, S, out, False)


@njit(**_VEC)
def _block_sums(S, rows, out):
    """Terms ``0 .. rows - 1`` of the muscles summed lane by lane in a fixed tree
    (4 + 4, 2 + 2, 1 + 1), into ``S[out]``: one flat loop over the (term, lane) entries,
    each muscle's at a constant offset (with the terms' rows as a loop of their own,
    LLVM left it scalar)."""
    m = _N_TERMS * W  # one muscle's terms
    t = _B_TERMS
    for i in range(rows * W):
        s0 = S[t + i] + S[t + 4 * m + i]
        s1 = S[t + m + i] + S[t + 5 * m + i]
        s2 = S[t + 2 * m + i] + S[t + 6 * m + i]
        s3 = S[t + 3 * m + i] + S[t + 7 * m + i]
        S[out + i] = (s0 + s2) + (s1 + s3)


@njit(**_VEC)
def _block_springs(geom, S, out, want_jac):
    """The weight and the three springs (their law:
    :func:`~jawlab.solvers.kernel.forces._spring_law`) added to every lane's sums
    ``S[out]``: the wrench (rows 0-5) and, ``want_jac``, the Jacobian's terms (rows 6-40,
    :data:`_B_TERMS`' order)."""
    weight = geom[_G_WEIGHT]
    for v in range(W):
        S[out + W + v] -= weight
    for k in range(N_ACTUATORS, _N_POINTS):
        b = _G_R0 + 3 * k
        x0, y0, z0 = geom[b], geom[b + 1], geom[b + 2]
        spring = _spring_stiffness(geom, k)  # read before the lanes' loop (_block_wrench)
        for v in range(W):
            rx, ry, rz = _lane_arm(S, v, x0, y0, z0)
            sx = S[_B_T + v] + rx - x0
            sy = S[_B_T + W + v] + ry - y0
            sz = S[_B_T + 2 * W + v] + rz - z0
            px, py, pz, stiff = _spring_pull(spring, sx, sy, sz)
            o = out + v
            S[o] += px
            S[o + W] += py
            S[o + 2 * W] += pz
            S[o + 3 * W] += ry * pz - rz * py
            S[o + 4 * W] += rz * px - rx * pz
            S[o + 5 * W] += rx * py - ry * px
            if want_jac:
                S[o + 6 * W] += stiff
                arx_, ary_, arz_ = stiff * rx, stiff * ry, stiff * rz
                S[o + 7 * W] += arx_
                S[o + 8 * W] += ary_
                S[o + 9 * W] += arz_
                S[o + 25 * W] += rx * px
                S[o + 26 * W] += rx * py
                S[o + 27 * W] += rx * pz
                S[o + 28 * W] += ry * px
                S[o + 29 * W] += ry * py
                S[o + 30 * W] += ry * pz
                S[o + 31 * W] += rz * px
                S[o + 32 * W] += rz * py
                S[o + 33 * W] += rz * pz
                S[o + 34 * W] += arx_ * rx
                S[o + 35 * W] += arx_ * ry
                S[o + 36 * W] += arx_ * rz
                S[o + 37 * W] += ary_ * ry
                S[o + 38 * W] += ary_ * rz
                S[o + 39 * W] += arz_ * rz
                S[o + 40 * W] += px * rx + py * ry + pz * rz + arx_ * rx + ary_ * ry + arz_ * rz


@njit(**_VEC)
def _block_wrench_jac(geom, S):
    """Net wrench (into ``S[_B_GJ]``) and Jacobian (into ``S[_B_JAC]``, columns 0-5) of
    every lane: the arithmetic of :func:`~jawlab.solvers.kernel.forces._wrench`'s
    physics as sums of a few outer products, lane by lane."""
    # the muscle's constants before the lanes' loop, as in _block_wrench (which says why)
    c0, c1, c2 = geom[_G_COM], geom[_G_COM + 1], geom[_G_COM + 2]
    for k in range(N_ACTUATORS):
        x0, y0, z0 = geom[_G_R0 + 3 * k], geom[_G_R0 + 3 * k + 1], geom[_G_R0 + 3 * k + 2]
        ox, oy, oz = (geom[_G_ORIGIN + 3 * k], geom[_G_ORIGIN + 3 * k + 1],
                      geom[_G_ORIGIN + 3 * k + 2])
        for v in range(W):
            rx, ry, rz = _lane_arm(S, v, x0, y0, z0)
            dx = ox - ((c0 + S[_B_T + v]) + rx)
            dy = oy - ((c1 + S[_B_T + W + v]) + ry)
            dz = oz - ((c2 + S[_B_T + 2 * W + v]) + rz)
            inv_length = 1.0 / np.sqrt(dx * dx + dy * dy + dz * dz)
            alpha = S[_B_FORCE + k * W + v] * inv_length  # force / length
            ux, uy, uz = dx * inv_length, dy * inv_length, dz * inv_length
            px, py, pz = alpha * dx, alpha * dy, alpha * dz
            wx, wy, wz = ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux
            aux, auy, auz = alpha * ux, alpha * uy, alpha * uz
            awx, awy, awz = alpha * wx, alpha * wy, alpha * wz
            arx_, ary_, arz_ = alpha * rx, alpha * ry, alpha * rz
            b = _B_TERMS + k * (_N_TERMS * W) + v
            S[b] = px
            S[b + W] = py
            S[b + 2 * W] = pz
            S[b + 3 * W] = ry * pz - rz * py
            S[b + 4 * W] = rz * px - rx * pz
            S[b + 5 * W] = rx * py - ry * px
            S[b + 6 * W] = alpha
            S[b + 7 * W] = arx_
            S[b + 8 * W] = ary_
            S[b + 9 * W] = arz_
            S[b + 10 * W] = aux * ux
            S[b + 11 * W] = aux * uy
            S[b + 12 * W] = aux * uz
            S[b + 13 * W] = auy * uy
            S[b + 14 * W] = auy * uz
            S[b + 15 * W] = auz * uz
            S[b + 16 * W] = aux * wx
            S[b + 17 * W] = aux * wy
            S[b + 18 * W] = aux * wz
            S[b + 19 * W] = auy * wx
            S[b + 20 * W] = auy * wy
            S[b + 21 * W] = auy * wz
            S[b + 22 * W] = auz * wx
            S[b + 23 * W] = auz * wy
            S[b + 24 * W] = auz * wz
            S[b + 25 * W] = rx * px
            S[b + 26 * W] = rx * py
            S[b + 27 * W] = rx * pz
            S[b + 28 * W] = ry * px
            S[b + 29 * W] = ry * py
            S[b + 30 * W] = ry * pz
            S[b + 31 * W] = rz * px
            S[b + 32 * W] = rz * py
            S[b + 33 * W] = rz * pz
            S[b + 34 * W] = arx_ * rx + awx * wx
            S[b + 35 * W] = arx_ * ry + awx * wy
            S[b + 36 * W] = arx_ * rz + awx * wz
            S[b + 37 * W] = ary_ * ry + awy * wy
            S[b + 38 * W] = ary_ * rz + awy * wz
            S[b + 39 * W] = arz_ * rz + awz * wz
            S[b + 40 * W] = (px * rx + py * ry + pz * rz + arx_ * rx + ary_ * ry
                              + arz_ * rz)
    _block_sums(S, _N_TERMS, _B_SUM)
    _block_springs(geom, S, _B_SUM, True)
    for v in range(W):
        u = _B_SUM + v  # sum row r at u + r W, in _B_TERMS' order
        s_a, arx, ary, arz = S[u + 6 * W], S[u + 7 * W], S[u + 8 * W], S[u + 9 * W]
        uu00, uu01, uu02 = S[u + 10 * W], S[u + 11 * W], S[u + 12 * W]
        uu11, uu12, uu22 = S[u + 13 * W], S[u + 14 * W], S[u + 15 * W]
        uw00, uw01, uw02 = S[u + 16 * W], S[u + 17 * W], S[u + 18 * W]
        uw10, uw11, uw12 = S[u + 19 * W], S[u + 20 * W], S[u + 21 * W]
        uw20, uw21, uw22 = S[u + 22 * W], S[u + 23 * W], S[u + 24 * W]
        rf00, rf01, rf02 = S[u + 25 * W], S[u + 26 * W], S[u + 27 * W]
        rf10, rf11, rf12 = S[u + 28 * W], S[u + 29 * W], S[u + 30 * W]
        rf20, rf21, rf22 = S[u + 31 * W], S[u + 32 * W], S[u + 33 * W]
        rr00, rr01, rr02 = S[u + 34 * W], S[u + 35 * W], S[u + 36 * W]
        rr11, rr12, rr22 = S[u + 37 * W], S[u + 38 * W], S[u + 39 * W]
        diag = S[u + 40 * W]
        g = _B_GJ + v
        for i in range(6):
            S[g + i * W] = S[u + i * W]
        j = _B_JAC + v  # entry (r, c) at j + (7 r + c) W
        # dF/dt = -sum alpha (I - u u^T)
        S[j], S[j + W], S[j + 2 * W] = uu00 - s_a, uu01, uu02
        S[j + 7 * W], S[j + 8 * W], S[j + 9 * W] = uu01, uu11 - s_a, uu12
        S[j + 14 * W], S[j + 15 * W], S[j + 16 * W] = uu02, uu12, uu22 - s_a
        # dF/dtheta = skew(sum alpha r) + sum alpha u w^T; dM/dt is its transpose
        S[j + 3 * W], S[j + 4 * W], S[j + 5 * W] = uw00, uw01 - arz, uw02 + ary
        S[j + 10 * W], S[j + 11 * W], S[j + 12 * W] = uw10 + arz, uw11, uw12 - arx
        S[j + 17 * W], S[j + 18 * W], S[j + 19 * W] = uw20 - ary, uw21 + arx, uw22
        S[j + 21 * W], S[j + 22 * W], S[j + 23 * W] = uw00, uw10 + arz, uw20 - ary
        S[j + 28 * W], S[j + 29 * W], S[j + 30 * W] = uw01 - arz, uw11, uw21 + arx
        S[j + 35 * W], S[j + 36 * W], S[j + 37 * W] = uw02 + ary, uw12 - arx, uw22
        # dM/dtheta = sum r F^T - (F.r) I + alpha (r r^T - (r.r) I + w w^T)
        S[j + 24 * W], S[j + 25 * W], S[j + 26 * W] = rf00 + rr00 - diag, rf01 + rr01, rf02 + rr02
        S[j + 31 * W], S[j + 32 * W], S[j + 33 * W] = rf10 + rr01, rf11 + rr11 - diag, rf12 + rr12
        S[j + 38 * W], S[j + 39 * W], S[j + 40 * W] = rf20 + rr02, rf21 + rr12, rf22 + rr22 - diag


@njit(**_VEC)
def _block_lu_fast(S):
    """The factorisation without row exchanges of every lane's ``S[_B_WORK]``;
    ``S[_B_OK]`` is 1.0 where it held."""
    for v in range(W):
        S[_B_OK + v] = 1.0
    for i in range(6):
        for v in range(W):
            S[_B_WORK + (7 * i + 6) * W + v] = _PIVOT_KEEP * S[_B_WORK + 8 * i * W + v]
    for c in range(6):
        for v in range(W):
            piv = S[_B_WORK + 8 * c * W + v]
            keep = S[_B_WORK + (7 * c + 6) * W + v]
            held = (S[_B_OK + v] != 0.0) & (piv < keep) & (keep < 0.0) & (piv > -np.inf)
            S[_B_OK + v] = 1.0 if held else 0.0
            inv = 1.0 / piv
            S[_B_WORK + 8 * c * W + v] = inv
            for i in range(c + 1, 6):
                factor = S[_B_WORK + (7 * i + c) * W + v] * inv
                S[_B_WORK + (7 * i + c) * W + v] = factor
                for j in range(c + 1, 6):
                    S[_B_WORK + (7 * i + j) * W + v] -= factor * S[_B_WORK + (7 * c + j) * W + v]


@njit(**_VEC)
def _block_lu_step(S, P):
    """The Newton step of every lane from its factors (``S[_B_FAC]``, the unit lower
    triangle and the inverted diagonal of the upper): ``S[_B_DX]`` and its max-norm into
    ``S[_B_NEW]`` (lane by lane innermost where no lane's factorisation
    exchanged rows, the usual case; else with each lane's row order)."""
    if P[_P_PIVOTED] != 0:
        for i in range(6):
            for v in range(W):
                S[_B_DX + i * W + v] = -S[_B_G + P[_P_PERM + i * W + v] * W + v]
    else:
        for i in range(6 * W):
            S[_B_DX + i] = -S[_B_G + i]
    # Both substitutions written out, one lane per iteration of a single loop (with
    # loops over the rows inside the lanes' loop, LLVM left them scalar: 2.3x slower).
    # Each lane's operations in the substitution's usual order: row j = 0, 1, .. forward,
    # j = i + 1 .. 5 back, the max-norm from row 5 down.
    for v in range(W):
        d, f = _B_DX + v, _B_FAC + v  # entry (r, c) of the factors at f + (7 r + c) W
        y0 = S[d]
        y1 = S[d + 1 * W] - S[f + 7 * W] * y0
        y2 = (S[d + 2 * W] - S[f + 14 * W] * y0) - S[f + 15 * W] * y1
        y3 = ((S[d + 3 * W] - S[f + 21 * W] * y0) - S[f + 22 * W] * y1) - S[f + 23 * W] * y2
        y4 = (((S[d + 4 * W] - S[f + 28 * W] * y0) - S[f + 29 * W] * y1) - S[f + 30 * W] * y2) - S[f + 31 * W] * y3
        y5 = ((((S[d + 5 * W] - S[f + 35 * W] * y0) - S[f + 36 * W] * y1) - S[f + 37 * W] * y2) - S[f + 38 * W] * y3) - S[f + 39 * W] * y4
        x5 = y5 * S[f + 40 * W]
        x4 = (y4 - S[f + 33 * W] * x5) * S[f + 32 * W]
        x3 = ((y3 - S[f + 25 * W] * x4) - S[f + 26 * W] * x5) * S[f + 24 * W]
        x2 = (((y2 - S[f + 17 * W] * x3) - S[f + 18 * W] * x4) - S[f + 19 * W] * x5) * S[f + 16 * W]
        x1 = ((((y1 - S[f + 9 * W] * x2) - S[f + 10 * W] * x3) - S[f + 11 * W] * x4) - S[f + 12 * W] * x5) * S[f + 8 * W]
        x0 = (((((y0 - S[f + 1 * W] * x1) - S[f + 2 * W] * x2) - S[f + 3 * W] * x3) - S[f + 4 * W] * x4) - S[f + 5 * W] * x5) * S[f + 0 * W]
        S[d] = x0
        S[d + 1 * W] = x1
        S[d + 2 * W] = x2
        S[d + 3 * W] = x3
        S[d + 4 * W] = x4
        S[d + 5 * W] = x5
        new = max(0.0, abs(x5))
        new = max(new, abs(x4))
        new = max(new, abs(x3))
        new = max(new, abs(x2))
        new = max(new, abs(x1))
        new = max(new, abs(x0))
        S[_B_NEW + v] = new
    for v in range(W):
        step = S[_B_NEW + v]
        S[_B_NEW + v] = step if step == step else np.inf


@njit(**_VEC)
def _block_update(S):
    """The live lanes' step: translation, then the rotation by
    :func:`~jawlab.solvers.kernel.pose._retract`'s arithmetic (stopped lanes are left
    as they are)."""
    for v in range(W):
        live = S[_B_LIVE + v] != 0.0
        tx = S[_B_T + v] + S[_B_DX + v]
        ty = S[_B_T + W + v] + S[_B_DX + W + v]
        tz = S[_B_T + 2 * W + v] + S[_B_DX + 2 * W + v]
        hx, hy, hz = 0.5 * S[_B_DX + 3 * W + v], 0.5 * S[_B_DX + 4 * W + v], 0.5 * S[_B_DX + 5 * W + v]
        bw, bx, by, bz = S[_B_Q + v], S[_B_Q + W + v], S[_B_Q + 2 * W + v], S[_B_Q + 3 * W + v]
        w = bw - hx * bx - hy * by - hz * bz
        x = bx + hx * bw + hy * bz - hz * by
        y = by - hx * bz + hy * bw + hz * bx
        z = bz + hx * by - hy * bx + hz * bw
        inv = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
        S[_B_T + v] = tx if live else S[_B_T + v]
        S[_B_T + W + v] = ty if live else S[_B_T + W + v]
        S[_B_T + 2 * W + v] = tz if live else S[_B_T + 2 * W + v]
        S[_B_Q + v] = w * inv if live else bw
        S[_B_Q + W + v] = x * inv if live else bx
        S[_B_Q + 2 * W + v] = y * inv if live else by
        S[_B_Q + 3 * W + v] = z * inv if live else bz


@njit(cache=True, _nrt=False)
def _lane_settled(S, v):
    """:func:`~jawlab.solvers.kernel.convergence._settled` of lane ``v``'s wrench."""
    for i in range(3):
        if (not abs(S[_B_G + i * W + v]) < FORCE_TOL
                or not abs(S[_B_G + (3 + i) * W + v]) < MOMENT_TOL):
            return False
    return True


@njit(cache=True, _nrt=False)
def _lane_stop(S, P, v, status):
    S[_B_LIVE + v] = 0.0
    P[_P_STATUS + v] = status


@njit(cache=True, _nrt=False)
def _lane_upright(S, v, steps):
    """``steps`` if lane ``v``'s root is not turned past the rotation limit, else -1."""
    return steps if abs(S[_B_Q + v]) >= _COS_HALF_MAX else -1


@njit(cache=True, _nrt=False)
def _block_factorise(S, P, it, a, perm):
    """Factorise the Jacobian of every live lane that takes a new one (at the first
    step, every lane; later, those with ``refresh``): without row exchanges where that
    holds, else with partial pivoting (:func:`~jawlab.solvers.kernel.fast._lu6`, on
    ``a`` (6, 7) and ``perm`` (6,) as scratch); a lane whose matrix is singular stops
    with status -1."""
    wanted = False
    for v in range(W):
        if S[_B_LIVE + v] != 0.0 and (it == 0 or S[_B_REFRESH + v] != 0.0):
            wanted = True
    if not wanted:
        return
    for i in range(42 * W):
        S[_B_WORK + i] = S[_B_JAC + i]
    _block_lu_fast(S)
    for v in range(W):
        if S[_B_LIVE + v] == 0.0 or not (it == 0 or S[_B_REFRESH + v] != 0.0):
            continue
        if S[_B_OK + v] != 0.0:
            for i in range(42):
                S[_B_FAC + i * W + v] = S[_B_WORK + i * W + v]
            for i in range(6):
                P[_P_PERM + i * W + v] = i
            continue
        for r in range(6):
            for c in range(7):
                a[r, c] = S[_B_JAC + (7 * r + c) * W + v]
        if not _lu6(a, perm):
            _lane_stop(S, P, v, -1)
            continue
        for r in range(6):
            for c in range(7):
                S[_B_FAC + (7 * r + c) * W + v] = a[r, c]
            P[_P_PERM + r * W + v] = perm[r]
    pivoted = 0
    for i in range(6):
        for v in range(W):
            if P[_P_PERM + i * W + v] != i:
                pivoted = 1
    P[_P_PIVOTED] = pivoted


@njit(cache=True, _nrt=False)
def _newton_block(geom, lin, S, P, max_iter, a, perm, act):
    """Equilibria of the :data:`W` lanes of one block (activations in ``S[_B_ACT]``):
    each lane runs the algorithm of :mod:`~jawlab.solvers.kernel.fast` on its own row.

    On return each lane's pose is in ``S[_B_T]``, ``S[_B_Q]`` and ``S[_B_R]`` and its
    status (steps taken, or -1 if not converged) in ``P[_P_STATUS]``.  ``lin`` is the
    set's linear parts (9, 42); ``a`` (6, 7), ``perm`` (6,) and ``act`` (8,) are
    scratch."""
    _block_start(geom, lin, S, act, a.reshape(42))
    _block_rot(S)
    for i in range(6):
        for v in range(W):
            P[_P_PERM + i * W + v] = i
    P[_P_PIVOTED] = 0
    live = 0
    for v in range(W):
        S[_B_REFRESH + v] = 0.0
        S[_B_STEP + v] = np.inf
        P[_P_STATUS + v] = -1
        if _lane_settled(S, v):
            _lane_stop(S, P, v, 0)
        else:
            S[_B_LIVE + v] = 1.0
            live += 1
    it = 0
    while live and it < max_iter:
        if it > 0:
            need_only, need_jac = False, False
            for v in range(W):
                if S[_B_LIVE + v] != 0.0:
                    if S[_B_REFRESH + v] != 0.0:
                        need_jac = True
                    else:
                        need_only = True
            if need_only:
                _block_wrench(geom, S, _B_G)
            if need_jac:
                _block_wrench_jac(geom, S)
                for v in range(W):
                    if S[_B_REFRESH + v] != 0.0:
                        for i in range(6):
                            S[_B_G + i * W + v] = S[_B_GJ + i * W + v]
            for v in range(W):
                if S[_B_LIVE + v] != 0.0 and _lane_settled(S, v):
                    _lane_stop(S, P, v, _lane_upright(S, v, it))
        _block_factorise(S, P, it, a, perm)
        _block_lu_step(S, P)
        for v in range(W):
            if S[_B_LIVE + v] != 0.0 and not S[_B_NEW + v] < np.inf:
                _lane_stop(S, P, v, -1)
        _block_update(S)
        _block_rot(S)
        live = 0
        for v in range(W):
            if S[_B_LIVE + v] == 0.0:
                continue
            new_step = S[_B_NEW + v]
            if new_step < STEP_TOL:
                _lane_stop(S, P, v, _lane_upright(S, v, it + 1))
                continue
            S[_B_REFRESH + v] = 1.0 if (it == 0 or new_step > _CHORD_RATIO * S[_B_STEP + v]) else 0.0
            S[_B_STEP + v] = new_step
            live += 1
        it += 1


@njit(cache=True, _nrt=False)
def _load_block(activation, j0, S):
    """Activation rows ``j0 .. j0 + W - 1`` into the block's lanes (past the last row, the
    last row again: padding, never reported)."""
    last = activation.shape[0] - 1
    for v in range(W):
        j = min(j0 + v, last)
        for k in range(N_ACTUATORS):
            S[_B_ACT + k * W + v] = activation[j, k]


@njit(cache=True, _nrt=False)
def _lane_pose(S, P, v, t, q, rot):
    """Lane ``v``'s pose into ``t`` (3), ``q`` (4) and ``rot`` (9); returns its status."""
    for i in range(3):
        t[i] = S[_B_T + i * W + v]
    for i in range(4):
        q[i] = S[_B_Q + i * W + v]
    for i in range(9):
        rot[i] = S[_B_R + i * W + v]
    return P[_P_STATUS + v]
