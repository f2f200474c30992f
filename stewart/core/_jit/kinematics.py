"""Compiled per-sample kernels behind :mod:`stewart.core.kinematics`.

Every kernel loops over the rows of C-contiguous float64 arrays and writes into
caller-allocated outputs, so one kernel serves a single time step and a chunk of
a large batch alike. Numba removes numpy's per-call overhead, which is what
dominates a 6-leg, 6-DOF problem. The kernels release the GIL, so the caller can
run chunks on several threads. Validation and shapes live in the caller.

Conventions: pose q = [x, y, z, roll, pitch, yaw] (m, rad), R = Rz(yaw) Ry(pitch) Rx(roll).
"""

from __future__ import annotations

from math import cos, sin, sqrt

import numpy as np

from stewart.core._jit.numba import inline, kernel

# A pivot below this fraction of the largest |J| entry means J is singular to
# working precision: an architecturally singular layout gives ~1e-16.
_SINGULAR_PIVOT = 1e-13


@kernel
def all_finite(values):
    """True if no entry of the 1-D array is NaN or inf, in one pass without temporaries."""
    for x in values:  # noqa: SIM110 - numba compiles this loop, not all() over a generator
        if not np.isfinite(x):
            return False
    return True


@inline
def _trig(q):
    """(cos, sin) of roll, pitch and yaw of pose q, flattened to a 6-tuple."""
    return cos(q[3]), sin(q[3]), cos(q[4]), sin(q[4]), cos(q[5]), sin(q[5])


@inline
def _rotation(ca, sa, cb, sb, cg, sg):
    """R = Rz(yaw) Ry(pitch) Rx(roll) as a row-major 9-tuple, from _trig (eq. 2-3, 2-4)."""
    return (
        cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa,
        sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa,
        -sb, cb * sa, cb * ca,
    )  # fmt: skip


@inline
def _rotate(r, v0, v1, v2):
    """R v for a 9-tuple R."""
    return (
        r[0] * v0 + r[1] * v1 + r[2] * v2,
        r[3] * v0 + r[4] * v1 + r[5] * v2,
        r[6] * v0 + r[7] * v1 + r[8] * v2,
    )


@inline
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel
def rotation_kernel(angles, out):
    """angles (N, 3) roll/pitch/yaw -> out (N, 3, 3)."""
    for n in range(angles.shape[0]):
        a = angles[n]
        r = _rotation(cos(a[0]), sin(a[0]), cos(a[1]), sin(a[1]), cos(a[2]), sin(a[2]))
        for k in range(9):
            out[n, k // 3, k % 3] = r[k]


@inline
def pose_legs(q, base, plat, out):
    """Leg lengths of one pose q (6,) into out (6,) (eq. 2-6, 2-7: L_i = |R P_i + t - B_i|)."""
    x, y, z = q[0], q[1], q[2]
    ca, sa, cb, sb, cg, sg = _trig(q)
    r = _rotation(ca, sa, cb, sb, cg, sg)
    for i in range(6):
        p0, p1, p2 = _rotate(r, plat[i, 0], plat[i, 1], plat[i, 2])
        d0, d1, d2 = p0 + x - base[i, 0], p1 + y - base[i, 1], p2 + z - base[i, 2]
        out[i] = sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@kernel
def inverse_kinematics_kernel(poses, out, base, plat):
    """poses (N, 6) -> leg lengths out (N, 6)."""
    for n in range(poses.shape[0]):
        pose_legs(poses[n], base, plat, out[n])


@inline
def legs_with_rates(q, qd, qdd, base, plat, length, rate, accel):
    """Leg lengths and their analytic first and second time derivatives at one pose.

    With p_i = R P_i and d_i = p_i + t - B_i (eq. 2-6): the Euler-rate map gives
    the angular velocity w = a_roll*roll' + a_pitch*pitch' + e_z*yaw' (a_roll = R e_x,
    a_pitch = Rz e_y), so d_i' = t' + w x p_i and d_i'' = t'' + e x p_i + w x (w x p_i),
    with e = w'. Then L' = d.d'/L and L'' = (d'.d' + d.d'' - L'^2)/L.
    """
    # Unpack first: the outputs may alias the inputs as far as the compiler knows,
    # so values read through arrays would be reloaded after every store.
    x, y, z = q[0], q[1], q[2]
    vx, vy, vz, dr, dp, dy = qd[0], qd[1], qd[2], qd[3], qd[4], qd[5]
    ax, ay, az, ddr, ddp, ddy = qdd[0], qdd[1], qdd[2], qdd[3], qdd[4], qdd[5]
    ca, sa, cb, sb, cg, sg = _trig(q)
    r = _rotation(ca, sa, cb, sb, cg, sg)
    # w from the roll axis (cg cb, sg cb, -sb) and the pitch axis (-sg, cg, 0)
    w0 = cg * cb * dr - sg * dp
    w1 = sg * cb * dr + cg * dp
    w2 = -sb * dr + dy
    # e = w': the axes' own rates add the cross terms
    e0 = cg * cb * ddr - sg * ddp - (sg * cb * dy + cg * sb * dp) * dr - cg * dy * dp
    e1 = sg * cb * ddr + cg * ddp + (cg * cb * dy - sg * sb * dp) * dr - sg * dy * dp
    e2 = -sb * ddr + ddy - cb * dp * dr
    for i in range(6):
        p0, p1, p2 = _rotate(r, plat[i, 0], plat[i, 1], plat[i, 2])
        d0, d1, d2 = p0 + x - base[i, 0], p1 + y - base[i, 1], p2 + z - base[i, 2]
        wp0, wp1, wp2 = _cross(w0, w1, w2, p0, p1, p2)
        ep0, ep1, ep2 = _cross(e0, e1, e2, p0, p1, p2)
        wwp0, wwp1, wwp2 = _cross(w0, w1, w2, wp0, wp1, wp2)
        v0, v1, v2 = vx + wp0, vy + wp1, vz + wp2
        a0, a1, a2 = ax + ep0 + wwp0, ay + ep1 + wwp1, az + ep2 + wwp2
        length_i = sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        rate_i = (d0 * v0 + d1 * v1 + d2 * v2) / length_i
        length[i] = length_i
        rate[i] = rate_i
        accel[i] = (v0 * v0 + v1 * v1 + v2 * v2 + d0 * a0 + d1 * a1 + d2 * a2 - rate_i * rate_i) / length_i


@kernel
def leg_rates_kernel(poses, rates, accels, length, rate, accel, base, plat):
    """Poses, pose rates, pose accelerations (N, 6) -> L, L', L'' (N, 6)."""
    for n in range(poses.shape[0]):
        legs_with_rates(poses[n], rates[n], accels[n], base, plat, length[n], rate[n], accel[n])


@inline
def _residual_and_jacobian(q, target, base, plat, resid, jac):
    """resid = L(q) - target and jac = dL/dq at q; returns max |resid|.

    Row i of dL/dq is [u_i, a_j . (p_i x u_i)] with u_i = d_i/L_i, because
    dR/dphi_j P_i = a_j x p_i for the Euler axes a_roll, a_pitch, e_z.
    """
    ca, sa, cb, sb, cg, sg = _trig(q)
    r = _rotation(ca, sa, cb, sb, cg, sg)
    worst = 0.0
    for i in range(6):
        p = _rotate(r, plat[i, 0], plat[i, 1], plat[i, 2])
        d0 = p[0] + q[0] - base[i, 0]
        d1 = p[1] + q[1] - base[i, 1]
        d2 = p[2] + q[2] - base[i, 2]
        length = sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        u0, u1, u2 = d0 / length, d1 / length, d2 / length
        m = _cross(p[0], p[1], p[2], u0, u1, u2)
        jac[i, 0], jac[i, 1], jac[i, 2] = u0, u1, u2
        jac[i, 3] = cg * cb * m[0] + sg * cb * m[1] - sb * m[2]
        jac[i, 4] = -sg * m[0] + cg * m[1]
        jac[i, 5] = m[2]
        resid[i] = length - target[i]
        worst = max(worst, abs(resid[i]))
    # max() drops NaN, so report it explicitly.
    for i in range(6):
        if resid[i] != resid[i]:
            return np.nan
    return worst


@kernel
def jacobian_kernel(poses, jac, base, plat):
    """poses (N, 6) -> dL/dq (N, 6, 6)."""
    resid = np.empty(6)
    zeros = np.zeros(6)
    for n in range(poses.shape[0]):
        _residual_and_jacobian(poses[n], zeros, base, plat, resid, jac[n])


@inline
def _lu_factor(a, piv):
    """In-place LU with partial pivoting of a 6x6 matrix; False if singular."""
    scale = 0.0
    for i in range(6):
        for j in range(6):
            scale = max(scale, abs(a[i, j]))
    if not scale > 0.0:
        return False
    for k in range(6):
        best = k
        for i in range(k + 1, 6):
            if abs(a[i, k]) > abs(a[best, k]):
                best = i
        if not abs(a[best, k]) > _SINGULAR_PIVOT * scale:
            return False
        piv[k] = best
        if best != k:
            for j in range(6):
                a[k, j], a[best, j] = a[best, j], a[k, j]
        for i in range(k + 1, 6):
            a[i, k] /= a[k, k]
            for j in range(k + 1, 6):
                a[i, j] -= a[i, k] * a[k, j]
    return True


@inline
def _lu_solve(lu, piv, b):
    """Solve in place for b, with the factors from :func:`_lu_factor`."""
    for k in range(6):
        b[k], b[piv[k]] = b[piv[k]], b[k]
    for i in range(1, 6):
        for j in range(i):
            b[i] -= lu[i, j] * b[j]
    for i in range(5, -1, -1):
        for j in range(i + 1, 6):
            b[i] -= lu[i, j] * b[j]
        b[i] /= lu[i, i]


@kernel
def forward_kinematics_kernel(lengths, initial, pose, iterations, converged, residual, base, plat, tol, max_iter):
    """Batched Newton-Raphson: L(q) = lengths, from `initial`, analytic Jacobian.

    A sample stops when max |L(q) - L| <= tol (converged), when the Jacobian is
    singular, when a step leaves the finite numbers, or after max_iter steps.
    The pose returned is the last finite iterate and `residual` belongs to it.
    """
    jac = np.empty((6, 6))
    resid = np.empty(6)
    piv = np.empty(6, dtype=np.int64)
    previous = np.empty(6)
    for n in range(lengths.shape[0]):
        q = pose[n]
        q[:] = initial[n]
        steps = 0
        worst = _residual_and_jacobian(q, lengths[n], base, plat, resid, jac)
        while not worst <= tol and steps < max_iter:
            if not _lu_factor(jac, piv):
                break
            _lu_solve(jac, piv, resid)
            previous[:] = q
            for k in range(6):
                q[k] -= resid[k]
            steps += 1
            trial = _residual_and_jacobian(q, lengths[n], base, plat, resid, jac)
            if not np.isfinite(trial):
                q[:] = previous
                break
            worst = trial
        iterations[n] = steps
        converged[n] = worst <= tol
        residual[n] = worst


@kernel
def pose_rates_kernel(poses, length_rates, length_accels, rate, accel, ok, base, plat):
    """Exact pose rates: J q' = L' and J q'' = L'' - J' q' (N, 6 each).

    J' q' is the leg acceleration the pose rate alone produces (q'' = 0), so it
    comes from the same analytic leg kinematics as the data, with no J'.
    """
    jac = np.empty((6, 6))
    scratch = np.empty(6)
    bias = np.empty(6)
    zeros = np.zeros(6)
    piv = np.empty(6, dtype=np.int64)
    for n in range(poses.shape[0]):
        _residual_and_jacobian(poses[n], zeros, base, plat, scratch, jac)
        ok[n] = _lu_factor(jac, piv)
        if not ok[n]:
            rate[n, :] = np.nan
            accel[n, :] = np.nan
            continue
        rate[n, :] = length_rates[n]
        _lu_solve(jac, piv, rate[n])
        legs_with_rates(poses[n], rate[n], zeros, base, plat, scratch, scratch, bias)
        for i in range(6):
            accel[n, i] = length_accels[n, i] - bias[i]
        _lu_solve(jac, piv, accel[n])
