"""Compiled kernels behind :mod:`stewart.data.samples`: whole samples in one pass, and channel ranges."""

from __future__ import annotations

import numpy as np

from stewart.core._jit.kinematics import legs_with_rates
from stewart.core._jit.numba import kernel
from stewart.core._jit.trajectories import dof_state


@kernel
def sample_kernel(amplitude, omega, phase, inputs, targets, home, dt, base, plat):
    """(n, K, 6) parameters -> inputs [L, L', L''] and targets [q, q', q''] at steps k dt, each (n, T, 18).

    The sums of :func:`sine_motion_kernel` and the leg kinematics of
    :func:`stewart.core.kinematics.leg_rates`, fused so a sample is written once.
    """
    q, qd, qdd = np.empty(6), np.empty(6), np.empty(6)
    length, rate, accel = np.empty(6), np.empty(6), np.empty(6)
    for n in range(amplitude.shape[0]):
        for step in range(inputs.shape[1]):
            for j in range(6):
                q[j], qd[j], qdd[j] = dof_state(amplitude[n, :, j], omega[n, :, j], phase[n, :, j], home[j], step * dt)
            legs_with_rates(q, qd, qdd, base, plat, length, rate, accel)
            for j in range(6):
                targets[n, step, j], targets[n, step, 6 + j], targets[n, step, 12 + j] = q[j], qd[j], qdd[j]
                inputs[n, step, j], inputs[n, step, 6 + j], inputs[n, step, 12 + j] = length[j], rate[j], accel[j]


@kernel
def channel_range_kernel(values, low, high):
    """values (n, T, C) -> per-row minimum low (n, C) and maximum high (n, C), in one pass."""
    for n in range(values.shape[0]):
        for c in range(values.shape[2]):
            low[n, c] = values[n, 0, c]
            high[n, c] = values[n, 0, c]
        for k in range(1, values.shape[1]):
            for c in range(values.shape[2]):
                x = values[n, k, c]
                low[n, c] = min(low[n, c], x)
                high[n, c] = max(high[n, c], x)
