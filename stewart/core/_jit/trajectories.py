"""Compiled kernels behind :mod:`stewart.core.trajectories`: sums of sines and the stroke check.

Parameters come as arrays (..., K, 6) of amplitude (m or rad), angular frequency
(rad/s) and phase (rad): DOF j at time t is home_j + sum_k A sin(w t + phi).
"""

from __future__ import annotations

from math import cos, sin

import numpy as np

from stewart.core._jit.kinematics import pose_legs
from stewart.core._jit.numba import inline, kernel

# The stroke check first looks at every COARSE_STRIDE-th step: trajectories are
# slow next to Δt, so most violations show there and the full check is skipped.
COARSE_STRIDE = 16


@inline
def dof_state(amplitude, omega, phase, home_j, time):
    """Value, rate and acceleration of one DOF, (K,) parameters, at `time`."""
    q, qd, qdd = home_j, 0.0, 0.0
    for c in range(amplitude.shape[0]):
        a, w = amplitude[c], omega[c]
        arg = w * time + phase[c]
        s = sin(arg)
        q += a * s
        qd += a * w * cos(arg)
        qdd -= a * w * w * s
    return q, qd, qdd


@kernel
def sine_motion_kernel(amplitude, omega, phase, pose, rate, accel, home, t):
    """(n, K, 6) parameters at times t (T,) -> pose, rate, accel (n, T, 6), all analytic."""
    for n in range(amplitude.shape[0]):
        for k in range(t.shape[0]):
            for j in range(6):
                pose[n, k, j], rate[n, k, j], accel[n, k, j] = dof_state(
                    amplitude[n, :, j], omega[n, :, j], phase[n, :, j], home[j], t[k]
                )


@inline
def _inside_stroke(amplitude, omega, phase, home, dt, n_steps, stride, base, plat, low, high):
    """True if the legs of one candidate, (K, 6) parameters, stay in [low, high] at steps 0, stride, …"""
    q, legs = np.empty(6), np.empty(6)
    for k in range(0, n_steps, stride):
        for j in range(6):
            q[j] = home[j]
            for c in range(amplitude.shape[0]):
                q[j] += amplitude[c, j] * sin(omega[c, j] * (k * dt) + phase[c, j])
        pose_legs(q, base, plat, legs)
        for i in range(6):
            if not low <= legs[i] <= high:
                return False
    return True


@kernel
def first_within_stroke_kernel(amplitude, omega, phase, accepted, home, dt, n_steps, base, plat, low, high):
    """Candidates (n, C, K, 6) -> accepted (n,): the first candidate whose legs stay in [low, high]
    at every step k dt, k < n_steps, or -1."""
    for n in range(amplitude.shape[0]):
        accepted[n] = -1
        for cand in range(amplitude.shape[1]):
            a, w, p = amplitude[n, cand], omega[n, cand], phase[n, cand]
            # the coarse pass only orders the work: acceptance needs every step
            if _inside_stroke(a, w, p, home, dt, n_steps, COARSE_STRIDE, base, plat, low, high) and (
                _inside_stroke(a, w, p, home, dt, n_steps, 1, base, plat, low, high)
            ):
                accepted[n] = cand
                break
