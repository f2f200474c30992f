"""Exact kinematics of a 6-6 Stewart platform (docs/spec.md, "Platform and kinematics").

Pose q = [x, y, z, roll, pitch, yaw] in metres and radians, with
R = Rz(yaw) Ry(pitch) Rx(roll) (eq. 2-3, 2-4). "Pose rates" are time derivatives
of that 6-vector (Euler-angle rates, as the paper's outputs), not body angular
velocity. Every function is batched over any leading dimensions and returns
float64 numpy arrays. The arithmetic lives in compiled kernels
(:mod:`stewart.core._jit.kinematics`). This module validates, shapes, and splits
large batches across cores.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np

from stewart.core import channels
from stewart.core._jit import kinematics as jit
from stewart.core.parallel import run_rows
from stewart.core.spec import Spec, check_number, is_number

_MAX_CONDITION_AT_HOME = 1e6


# Newton-Raphson's stopping rule in Table 10: max |L(q) - L| <= 1e-6 m, at most 50 iterations.
NR_TOL = 1e-6


NR_MAX_ITER = 50


def paired_joint_angles(offset_deg: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Base and platform joint angles (deg) of the usual non-singular paired layout.

    Platform joints sit in three pairs centred at 60° + 120°k, base joints in
    three pairs centred at 120°k, and each leg joins a base joint to the nearest
    platform joint of the neighbouring pair, ``offset_deg`` away in azimuth
    (docs/spec.md, "Platform and kinematics"). An offset of 0 gives two aligned hexagons, which is
    singular. Returns (base_angles_deg, platform_angles_deg), one entry a leg.
    """
    base, plat = [], []
    for k in range(3):
        centre = 60.0 + 120.0 * k
        for side in (-1.0, 1.0):
            plat.append((centre + side * (60.0 - offset_deg) / 2.0) % 360.0)
            base.append((centre + side * (60.0 + offset_deg) / 2.0) % 360.0)
    return tuple(base), tuple(plat)


@dataclass
class PlatformSpec(Spec):
    """Geometry of a 6-6 Stewart platform (`platform` config group; conf/platform/paper.yaml is Table 1).

    Lengths in metres, angles in degrees. Joint i of the base is
    B_i = [R_b cos θ_bi, R_b sin θ_bi, 0] in {B} (eq. 2-1) and joint i of the
    platform is P_i = [R_p cos θ_pi, R_p sin θ_pi, 0] in {P} (eq. 2-2). Leg i
    joins B_i and P_i. `nominal_leg` ± `stroke` bounds the actuator length.
    """

    group: ClassVar[str] = "platform"

    base_radius: float
    platform_radius: float
    height: float
    nominal_leg: float
    stroke: float
    base_angles_deg: tuple[float, ...]
    platform_angles_deg: tuple[float, ...]

    def check(self) -> None:
        for name in ("base_radius", "platform_radius", "height", "nominal_leg"):
            check_number(f"platform.{name}", getattr(self, name), 0.0, strict=True)
        check_number("platform.stroke", self.stroke, 0.0)
        if self.stroke >= self.nominal_leg:
            raise ValueError(f"platform.stroke ({self.stroke}) must be below nominal_leg ({self.nominal_leg})")
        for name in ("base_angles_deg", "platform_angles_deg"):
            angles = getattr(self, name)
            if not isinstance(angles, Sequence) or len(angles) != 6 or not all(map(is_number, angles)):
                raise ValueError(f"platform.{name} must be 6 finite angles in degrees, got {angles!r}")
            setattr(self, name, tuple(float(a) for a in angles))
        condition = np.linalg.cond(jacobian(self, self.home_pose))
        if not condition <= _MAX_CONDITION_AT_HOME:
            raise ValueError(
                f"platform joint layout (base_angles_deg, platform_angles_deg) is singular: the Jacobian "
                f"condition number at home is {condition:.3g} > {_MAX_CONDITION_AT_HOME:.0e}"
            )
        home_legs = inverse_kinematics(self, self.home_pose)
        if self.check_stroke(home_legs).any():
            low, high = self.leg_limits
            raise ValueError(
                f"platform.height ({self.height}) puts the home legs at {home_legs.min():.4f}.."
                f"{home_legs.max():.4f} m, outside the stroke [{low}, {high}] of nominal_leg ± stroke"
            )

    @cached_property
    def base_joints(self) -> np.ndarray:
        """B_i in {B}, (6, 3) m (eq. 2-1)."""
        return _circle_points(self.base_radius, self.base_angles_deg)

    @cached_property
    def platform_joints(self) -> np.ndarray:
        """P_i in {P}, (6, 3) m (eq. 2-2)."""
        return _circle_points(self.platform_radius, self.platform_angles_deg)

    @property
    def home_pose(self) -> np.ndarray:
        """[0, 0, h, 0, 0, 0], (6,)."""
        return np.array([0.0, 0.0, self.height, 0.0, 0.0, 0.0])

    @property
    def leg_limits(self) -> tuple[float, float]:
        """(min, max) legal leg length in m: nominal_leg ∓ stroke."""
        return self.nominal_leg - self.stroke, self.nominal_leg + self.stroke

    def check_stroke(self, lengths: np.ndarray) -> np.ndarray:
        """Boolean mask, same shape as `lengths` (..., 6): True where a leg is outside the stroke."""
        flat, lead = _rows("lengths", lengths, 6)
        low, high = self.leg_limits
        return ((flat < low) | (flat > high)).reshape(*lead, 6)


def _circle_points(radius: float, angles_deg: Sequence[float]) -> np.ndarray:
    theta = np.deg2rad(np.asarray(angles_deg))
    points = np.stack([radius * np.cos(theta), radius * np.sin(theta), np.zeros(6)], axis=1)
    points.flags.writeable = False
    return points


@dataclass(frozen=True, eq=False)
class FKResult:
    """Outcome of :func:`forward_kinematics`, per sample of the batch.

    pose (..., 6) m/rad; iterations (...) Newton steps taken; converged (...) True
    only where max |L(pose) - L| <= tol; residual (...) that max, in m.
    """

    pose: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    residual: np.ndarray


def rotation_matrix(angles: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (..., 3) rad -> R = Rz(yaw) Ry(pitch) Rx(roll), (..., 3, 3) (eq. 2-3, 2-4)."""
    flat, lead = _rows("angles", angles, 3)
    out = np.empty((flat.shape[0], 3, 3))
    run_rows(jit.rotation_kernel, (flat, out))
    return out.reshape(*lead, 3, 3)


def inverse_kinematics(platform: PlatformSpec, pose: np.ndarray) -> np.ndarray:
    """Pose (..., 6) -> leg lengths (..., 6) in m (eq. 2-6, 2-7)."""
    flat, lead = _rows("pose", pose, 6)
    out = np.empty_like(flat)
    run_rows(jit.inverse_kinematics_kernel, (flat, out), platform.base_joints, platform.platform_joints)
    return out.reshape(*lead, 6)


def leg_rates(
    platform: PlatformSpec, pose: np.ndarray, pose_rate: np.ndarray, pose_accel: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leg lengths and their analytic first and second time derivatives.

    pose, pose_rate, pose_accel (..., 6), broadcast together, in m, rad and per
    second and per second². Returns (lengths m, length_rates m/s,
    length_accels m/s²), each (..., 6). No finite differences.
    """
    (q, qd, qdd), lead = as_rows(("pose", pose), ("pose_rate", pose_rate), ("pose_accel", pose_accel))
    outs = tuple(np.empty_like(q) for _ in range(3))
    run_rows(jit.leg_rates_kernel, (q, qd, qdd, *outs), platform.base_joints, platform.platform_joints)
    lengths, rates, accels = (o.reshape(*lead, 6) for o in outs)
    return lengths, rates, accels


def jacobian(platform: PlatformSpec, pose: np.ndarray) -> np.ndarray:
    """Analytic ∂L/∂q at pose (..., 6) -> (..., 6, 6); row = leg, column = pose DOF."""
    flat, lead = _rows("pose", pose, 6)
    out = np.empty((flat.shape[0], 6, 6))
    run_rows(jit.jacobian_kernel, (flat, out), platform.base_joints, platform.platform_joints)
    return out.reshape(*lead, 6, 6)


def forward_kinematics(
    platform: PlatformSpec,
    lengths: np.ndarray,
    initial_pose: np.ndarray,
    tol: float = NR_TOL,
    max_iter: int = NR_MAX_ITER,
) -> FKResult:
    """Newton-Raphson forward kinematics with the analytic Jacobian, batched.

    lengths (..., 6) m; initial_pose (..., 6) or (6,), broadcast against them.
    Stops a sample when max |L(q) - L| <= tol m. The defaults are the paper's
    (Table 10: tolerance 1e-6, at most 50 iterations). Unreachable lengths or a
    singular Jacobian give converged=False for that sample only.
    """
    if not (is_number(tol) and tol > 0):
        raise ValueError(f"tol must be a positive finite number, got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer) or max_iter < 0:
        raise ValueError(f"max_iter must be a non-negative integer, got {max_iter!r}")
    (target, initial), lead = as_rows(("lengths", lengths), ("initial_pose", initial_pose))
    n = target.shape[0]
    pose = np.empty_like(target)
    iterations = np.empty(n, dtype=np.int64)
    converged = np.empty(n, dtype=np.bool_)
    residual = np.empty(n)
    run_rows(
        jit.forward_kinematics_kernel,
        (target, initial, pose, iterations, converged, residual),
        platform.base_joints,
        platform.platform_joints,
        float(tol),
        int(max_iter),
    )
    return FKResult(pose.reshape(*lead, 6), iterations.reshape(lead), converged.reshape(lead), residual.reshape(lead))


def pose_rates(
    platform: PlatformSpec, pose: np.ndarray, length_rates: np.ndarray, length_accels: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Exact pose rate and acceleration from leg rates at a known pose.

    Solves J q' = L' and J q'' = L'' - J' q' (J = ∂L/∂q). Inputs (..., 6),
    broadcast together, in m, m/s, m/s²; returns (pose_rate, pose_accel), each
    (..., 6). Raises ValueError where J is singular.
    """
    (q, rates, accels), lead = as_rows(("pose", pose), ("length_rates", length_rates), ("length_accels", length_accels))
    pose_rate, pose_accel = np.empty_like(q), np.empty_like(q)
    ok = np.empty(q.shape[0], dtype=np.bool_)
    run_rows(
        jit.pose_rates_kernel,
        (q, rates, accels, pose_rate, pose_accel, ok),
        platform.base_joints,
        platform.platform_joints,
    )
    if not ok.all():
        bad = np.flatnonzero(~ok)
        raise ValueError(f"Jacobian is singular at {bad.size} of {ok.size} poses (first at flat index {bad[0]})")
    return pose_rate.reshape(*lead, 6), pose_accel.reshape(*lead, 6)


def _rows(name: str, x: np.ndarray, width: int) -> tuple[np.ndarray, tuple[int, ...]]:
    """Validate (..., width) finite input; return it as C-contiguous float64 rows and its leading shape."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != width:
        raise ValueError(f"{name} must have shape (..., {width}), got {arr.shape}")
    # writable as well as contiguous: a read-only view (pandas' columns, under copy-on-write) is another numba
    # signature, one more compiled kernel to load from the cache
    flat = np.require(arr.reshape(-1, width), requirements=("C", "W"))
    if not jit.all_finite(flat.reshape(-1)):
        raise ValueError(f"{name} contains NaN or inf")
    return flat, arr.shape[:-1]


def as_rows(*named: tuple[str, np.ndarray]) -> tuple[list[np.ndarray], tuple[int, ...]]:
    """Validate several named (..., 6) inputs (finite, right shape) and broadcast their leading shapes.

    Returns each as C-contiguous float64 rows (n, 6) and the common leading shape.
    """
    checked = [_rows(name, x, 6) for name, x in named]
    leads = [lead for _, lead in checked]
    if all(s == leads[0] for s in leads):
        return [flat for flat, _ in checked], leads[0]
    try:
        lead = np.broadcast_shapes(*leads)
    except ValueError:
        shapes = ", ".join(f"{name} {(*s, 6)}" for (name, _), s in zip(named, leads, strict=True))
        raise ValueError(f"leading shapes do not broadcast: {shapes}") from None
    rows = [
        np.ascontiguousarray(np.broadcast_to(flat.reshape(*s, 6), (*lead, 6)).reshape(-1, 6)) for flat, s in checked
    ]
    return rows, lead


def leg_inputs(lengths: np.ndarray, rates: np.ndarray, accels: np.ndarray) -> np.ndarray:
    """The 18 input channels (…, 18) from three (…, 6) leg arrays, validated as the kinematics functions do."""
    rows, lead = as_rows(("lengths", lengths), ("length_rates", rates), ("length_accels", accels))
    return channels.join(*rows).reshape(*lead, channels.N_CHANNELS)
