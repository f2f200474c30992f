"""What the rate estimator (:mod:`stewart.core.rate_gate`) is built of, apart from its arrays: the kinds of gate
and of memory, each statistic's time constants, and the Savitzky-Golay tables of its growing members and its
start-up; and what its file's meta holds, in each format."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from stewart.core._jit.rate_gate import STATISTICS
from stewart.core.sensors import savgol_weights

STARTUP_ORDER = 2  # the Savitzky-Golay fit before the shortest member is full
MEMORY_KINDS = ("fixed", "step")  # the memory's time constants: given in seconds, or one gate step each


@dataclass(frozen=True)
class GateKind:
    """A kind of gate: the four arrays of its body (input weights, hidden weights, input bias, hidden bias; each
    `rows` × H rows, H its units) and whether it carries a hidden state a DOF from step to step."""

    name: str
    body: tuple[str, str, str, str]
    rows: int
    recurrent: bool

    def units(self, gate: Mapping[str, np.ndarray]) -> int:
        """H, from its bias."""
        return gate[self.body[3]].shape[0] // self.rows

    def shapes(self, units: int, inputs: int) -> dict[str, tuple[int, ...]]:
        """Each body array's shape for `units` and a first layer of `inputs`."""
        w_in, w_hidden, b_in, b_hidden = self.body
        rows = self.rows * units
        return {w_in: (rows, inputs), w_hidden: (rows, units), b_in: (rows,), b_hidden: (rows,)}


GATE_KINDS = {
    kind.name: kind
    for kind in (
        GateKind("memory", ("w1", "w2", "b1", "b2"), 1, recurrent=False),  # two SiLU layers over the fixed memory
        GateKind("recurrent", ("wi", "wh", "bi", "bh"), 3, recurrent=True),  # a GRU cell (torch.nn.GRU's layout)
    )
}
HEAD = ("mean", "std", "w3", "b3")  # every gate's: its standardisation and its logits
CORRECTION = ("c_mean", "c_std", "c_w1", "c_b1", "c_w2", "c_b2", "c_w3", "c_b3", "c_scale")  # absent: none


def decays(taus: Sequence[float], dt: float) -> np.ndarray:
    """Per-step decay exp(-dt / τ) (A,) of exponentially weighted means with time constants `taus` (s)."""
    return np.exp(-dt / np.asarray(taus, dtype=np.float64))


def savgol_taps(window: int, order: int, dt: float) -> np.ndarray:
    """A Savitzky-Golay member's taps (2, 6, W): the degree-`order` fit's rate and acceleration at the newest of
    `window` samples, every DOF alike."""
    return np.stack([np.tile(savgol_weights(window, order, deriv, dt), (6, 1)) for deriv in (1, 2)])


def savgol_growth(width: int, order: int, dt: float, ready: int) -> np.ndarray:
    """A growing Savitzky-Golay member's table (width, 2, 6, width): row c - 1 the degree-`order` fit over the
    first c poses, from `ready` poses on (zero before)."""
    growth = np.zeros((width, 2, 6, width))
    for c in range(ready, width):
        for o, deriv in enumerate((1, 2)):
            growth[c - 1, o, :, :c] = savgol_weights(c, order, deriv, dt)
    return growth


def startup_weights(width: int, dt: float, order: int = STARTUP_ORDER) -> np.ndarray:
    """(width, 2, width): row c, the rate and acceleration weights at the newest of the first c + 1 poses (a
    degree-`order` Savitzky-Golay fit, zero until it has `order` + 1 poses), oldest first."""
    table = np.zeros((width, 2, width))
    for c in range(order, width):
        for o, deriv in enumerate((1, 2)):
            table[c, o, : c + 1] = savgol_weights(c + 1, order, deriv, dt)
    return table


def memory_taus(memory_kind: str, dt: float, gate_every: int) -> dict[str, tuple[float, ...]]:
    """Each statistic's time constants (s) for a memory of `memory_kind`: each statistic's own (``fixed``), or one
    gate step, `gate_every` · `dt` (``step``: a recurrent gate learns all the rest)."""
    if memory_kind not in MEMORY_KINDS:
        raise ValueError(f"rate estimator: memory kind {memory_kind!r}, expected one of {', '.join(MEMORY_KINDS)}")
    return {s.name: s.taus if memory_kind == "fixed" else (gate_every * dt,) for s in STATISTICS}


def is_step_memory(taus: Mapping[str, Sequence[float]], dt: float, gate_every: int) -> bool:
    """Whether each statistic of `taus` (one that is absent is not gathered) has one time constant, one gate step
    long."""
    step = gate_every * dt
    return all(len(t) == 1 and np.isclose(t[0], step, rtol=1e-12, atol=0.0) for t in taus.values())


FORMAT = "rate_gate/2"
FIRST_FORMAT = ("rate_gate/1",)  # before the file named its kinds: tau_accel and tau_residual, no kinds
OWN_META = (
    "format",
    "kind",
    "dt",
    "window",
    "taus",
    "members",
    "gate_every",
    "growing",
    "gate_kind",
    "memory_kind",
    "ages",
    "guard",
    "tau_accel",
    "tau_residual",
)


def first_format_kinds(meta: Mapping[str, object], gate: Mapping[str, np.ndarray]) -> dict[str, object]:
    """The kinds a first-format file leaves unsaid, from its arrays: a recurrent gate where it has a GRU's,
    the ages where its first layer is wider than the memory and the one-hot, a step memory where every time
    constant is one gate step."""
    taus = {"accel": tuple(meta["tau_accel"]), "residual": tuple(meta["tau_residual"])}
    gate_kind = next(name for name, kind in GATE_KINDS.items() if kind.body[0] in gate)
    members, stats = len(meta["members"]), sum(len(t) for t in taus.values())
    ages = gate[GATE_KINDS[gate_kind].body[0]].shape[1] > members * stats + 6
    memory_kind = "step" if is_step_memory(taus, float(meta["dt"]), int(meta["gate_every"])) else "fixed"
    return {"taus": taus, "gate_kind": gate_kind, "memory_kind": memory_kind, "ages": ages}


def check_growing(growing: tuple[tuple[int, int, int], ...], lengths: np.ndarray) -> None:
    """ValueError naming a growing member (member, degree, ready) that is not one of the bank's members (windows
    `lengths` (K,)), or that starts too early or too late."""
    k = len(lengths)
    for member, order, ready in growing:
        if not (0 <= member < k and order + 1 < ready < lengths[member]):
            raise ValueError(
                f"rate estimator: growing member {member} (degree {order}, from {ready} poses) must be one of the"
                f" {k} members, start after degree + 1 poses and before its window is full"
            )


def check_correction(gate: dict[str, np.ndarray], longest: int) -> None:
    """ValueError naming the correction's array of `gate` that is missing or misshapen, or a window that a ring of
    the `longest` member's poses cannot hold."""
    present = [name for name in CORRECTION if name in gate]
    if not present:
        return
    if len(present) < len(CORRECTION):
        raise ValueError(f"rate estimator: the correction has no {', '.join(sorted(set(CORRECTION) - set(present)))}")
    window, hidden = gate["c_mean"].shape[1] - 1, gate["c_b1"].shape[0]
    if not 2 <= window <= longest:
        raise ValueError(
            f"rate estimator: the correction reads {window} poses; it needs 2 to the longest member's {longest}"
        )
    expected = {"c_mean": (6, window + 1), "c_std": (6, window + 1), "c_w1": (hidden, window + 7), "c_b1": (hidden,)}
    expected |= {"c_w2": (hidden, hidden), "c_b2": (hidden,), "c_w3": (2, hidden), "c_b3": (2,), "c_scale": (2, 6)}
    for name, shape in expected.items():
        if gate[name].shape != shape:
            raise ValueError(f"rate estimator: {name} has shape {gate[name].shape}, expected {shape}")
