"""The samples of a trajectory: leg inputs and pose targets at every step (docs/spec.md, "Training data")."""

from __future__ import annotations

import numpy as np

from stewart.core import channels
from stewart.core._jit import data as jit
from stewart.core.channels import N_CHANNELS
from stewart.core.kinematics import PlatformSpec, leg_rates
from stewart.core.parallel import run_rows
from stewart.core.sampling import Parameters, time_grid
from stewart.core.trajectories import SinesFamily, TrajectorySpec


def samples(
    platform: PlatformSpec, process: TrajectorySpec, params: Parameters, n_steps: int, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Inputs [L, L', L''] and targets [q, q', q''] of each trajectory at steps k dt, float64 (n, n_steps, 18) each.

    ``kinematics.leg_rates`` on ``trajectories.motion``; sums of sines in one compiled pass.
    """
    n = len(params)
    inputs, targets = np.empty((n, n_steps, N_CHANNELS)), np.empty((n, n_steps, N_CHANNELS))
    for rows, family, part in process.parts(params):
        if isinstance(family, SinesFamily):
            whole = isinstance(rows, slice)  # one family: the kernel writes the outputs in place
            mine = (inputs, targets) if whole else tuple(np.empty((len(part), n_steps, N_CHANNELS)) for _ in range(2))
            run_rows(
                jit.sample_kernel,
                (part["amplitude"], part["omega"], part["phase"], *mine),
                platform.home_pose,
                float(dt),
                platform.base_joints,
                platform.platform_joints,
                min_rows=8,
            )
            if not whole:
                inputs[rows], targets[rows] = mine
        else:
            pose = family.motion(platform.home_pose, part, time_grid(n_steps, dt))
            inputs[rows] = channels.join(*leg_rates(platform, *pose))
            targets[rows] = channels.join(*pose)
    return inputs, targets
