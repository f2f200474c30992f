"""The rate estimator's compiled step (:mod:`stewart.core.rate_gate`): the FIR bank, its exponentially weighted
memory, the gate over that memory, the correction and the guard (:mod:`stewart.core._jit.rate_guard`), one pose at
a time.

A step is one call for every member, DOF and statistic: called op by op from numpy, the bank's few hundred small
dot products would cost far more in calls than in arithmetic. The batch path runs the same step over every
sample, so a stream and a batch agree to rounding.

What the step reads and carries is named: :class:`Bank`, :class:`Memory`, :class:`Gate` and :class:`Correction`
and the guard's :class:`~stewart.core._jit.rate_guard.GuardStep` its constants, :class:`State` and the guard's
:class:`~stewart.core._jit.rate_guard.GuardState` what it updates in place (numba takes these namedtuples of arrays
as they are).

**The memory's statistics** (:data:`STATISTICS`) are the one place to add one: its row there (name, log floor,
lag, default time constants) and its value in :func:`_signals`; the torch step
(:mod:`stewart.model.rate_gate_step`) computes the same value in its own ``signals``. Everything else (the
file, the gate's width, the ONNX state) follows from the table.
"""

from __future__ import annotations

from math import exp, log, tanh
from typing import NamedTuple

import numpy as np

from stewart.core._jit.numba import fast_inline, fast_kernel
from stewart.core._jit.rate_guard import guard_step
from stewart.core._jit.ring import push


class Statistic(NamedTuple):
    """One statistic of the memory: per member and DOF, the bias-corrected exponentially weighted mean of a
    value, read as log(mean + `floor`), gathered from `lag` poses after the member's first estimate on, at the
    time constants `taus` (s) unless the estimator names others; `what` says what it averages."""

    name: str
    floor: float
    lag: int
    taus: tuple[float, ...]
    what: str


STATISTICS = (
    # (m/s²)², (rad/s²)²: slow motion's members differ in how much acceleration they report over seconds
    Statistic("accel", 1e-12, 0, (1.0, 5.0, 20.0), "its squared acceleration"),
    # m², rad²: the prediction is constant acceleration from the member's own last estimates, so it needs one
    Statistic("residual", 1e-18, 1, (2.0, 8.0), "its squared one-step residual"),
)
N_SIGNALS = len(STATISTICS)


class Bank(NamedTuple):
    """The FIR bank at sample interval `dt` s. Member k reads the last lengths[k] poses as offsets from the newest,
    with taps[:, :, starts[k]: starts[k] + lengths[k]] (2, 6, ·), oldest first (tap_sums (K, 2, 6) their sums:
    the offsets' dot product is the poses' minus the newest pose's times the sum), from the ready[k]-th pose on;
    a growing member (grow[k] = g ≥ 0) estimates before it is full, over the c poses so far, with
    growth[g, c - 1, :, :, :c] (2, 6, c). Until the first member is ready, `startup` (L, 2, L) gives the
    estimate: row c the newest-sample weights over the first c + 1 poses."""

    dt: float
    lengths: np.ndarray
    ready: np.ndarray
    grow: np.ndarray
    growth: np.ndarray
    starts: np.ndarray
    taps: np.ndarray
    tap_sums: np.ndarray
    startup: np.ndarray


class Memory(NamedTuple):
    """The memory's S time constants: each one's per-step decay (S,), the statistic of :data:`STATISTICS` it
    averages (`signal` (S,)), its log floor (S,) and its lag (S,)."""

    decay: np.ndarray
    signal: np.ndarray
    floor: np.ndarray
    lag: np.ndarray


class Layers(NamedTuple):
    """Two SiLU layers of H units: w1 (H, I), b1 (H,), w2 (H, H), b2 (H,) (empty where there are none)."""

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray


class GRUCell(NamedTuple):
    """A GRU cell of H units in torch.nn.GRU's layout (rows reset, update, new): wi (3H, I), wh (3H, H), bi, bh
    (3H,) (empty where there is none)."""

    wi: np.ndarray
    wh: np.ndarray
    bi: np.ndarray
    bh: np.ndarray


class Gate(NamedTuple):
    """The gate, run every `every`-th pose: `mean`, `std` (6, K·S) standardise each DOF's features; its body is
    the `mlp` or, if `recurrent`, the `gru` (the other kind's empty); w3 (2K, H), b3 (2K,) its rate then
    acceleration logits. With `ages` it reads the memory's ages after the DOF's one-hot."""

    mean: np.ndarray
    std: np.ndarray
    mlp: Layers
    gru: GRUCell
    w3: np.ndarray
    b3: np.ndarray
    every: int
    recurrent: bool
    ages: bool


class Correction(NamedTuple):
    """The correction over the last `window` poses (0: none, its arrays empty): mean, std (6, C + 1), its `mlp`
    over I = C + 7 inputs, then w3 (2, G), b3 (2,) in units of scale (2, 6)."""

    mean: np.ndarray
    std: np.ndarray
    mlp: Layers
    w3: np.ndarray
    b3: np.ndarray
    scale: np.ndarray
    window: int


class State(NamedTuple):
    """What a step updates: the ring `buffer` (6, 2M) of the last M poses (written twice, so any window is one
    slice), `counters` (2,) the poses so far and the ring's head, each member's memory `ew` (K, 6, S) and the
    weight `norm` (K, S) it has gathered (value = ew / norm, the bias-corrected mean), its last pose, rate and
    acceleration `last` (K, 3, 6), a recurrent gate's hidden state (6, H) (H = 0 for the MLP's) and the gate's
    last weights (2, 6, K)."""

    buffer: np.ndarray
    counters: np.ndarray
    ew: np.ndarray
    norm: np.ndarray
    last: np.ndarray
    hidden: np.ndarray
    weights: np.ndarray


@fast_inline
def fresh_state(span, n_members, n_stats, hidden):
    """A :class:`State` of zeros: a ring of `span` poses, K members, S time constants, a gate of `hidden` units
    of state a DOF (0 for the MLP's)."""
    k = n_members
    ring, counters = np.zeros((6, 2 * span)), np.zeros(2, np.int64)
    ew, norm, last = np.zeros((k, 6, n_stats)), np.zeros((k, n_stats)), np.zeros((k, 3, 6))
    return State(ring, counters, ew, norm, last, np.zeros((6, hidden)), np.zeros((2, 6, k)))


@fast_inline
def _signals(pose, dt, last, estimates, k, d, out):
    """Each statistic's value (out (len(STATISTICS),), its order) for member k's DOF d at this pose, from its
    estimates (K, 2, 6) and its last pose, rate and acceleration (K, 3, 6)."""
    accel = estimates[k, 1, d]
    out[0] = accel * accel
    guess = last[k, 0, d] + dt * last[k, 1, d] + 0.5 * dt * dt * last[k, 2, d]
    residual = pose[d] - guess
    out[1] = residual * residual


@fast_inline
def _estimate(bank, buffer, count, newest, estimates):
    """Each member's rate and acceleration (K, 2, 6) into `estimates`: 0 for one not yet ready, a growing member's
    over every pose so far before it is full. (One loop over the members inside: an inlined call passes its
    arrays with a reference count each, which a call a member would pay K times.)"""
    for k in range(bank.lengths.shape[0]):
        n = bank.lengths[k]
        if count < bank.ready[k]:
            estimates[k] = 0.0
        elif count < n:
            for o in range(2):
                for d in range(6):
                    weights = bank.growth[bank.grow[k], count - 1, o, d]
                    total = 0.0
                    for j in range(count):
                        total += weights[j] * (buffer[d, newest - count + 1 + j] - buffer[d, newest])
                    estimates[k, o, d] = total
        else:
            first, start = newest - n + 1, bank.starts[k]
            for d in range(6):  # rate and acceleration in one pass: each pose is loaded once for both
                window = buffer[d, first : newest + 1]
                rate_taps = bank.taps[0, d, start : start + n]
                accel_taps = bank.taps[1, d, start : start + n]
                rate, accel = 0.0, 0.0
                for j in range(n):
                    rate += rate_taps[j] * window[j]
                    accel += accel_taps[j] * window[j]
                estimates[k, 0, d] = rate - bank.tap_sums[k, 0, d] * buffer[d, newest]
                estimates[k, 1, d] = accel - bank.tap_sums[k, 1, d] * buffer[d, newest]


@fast_inline
def _remember(pose, bank, memory, state, estimates, count, scratch):
    """Each ready member's memory after this pose: each time constant gathers its statistic from the member's
    ready pose plus its lag on (weights keep, gain (S,) in `scratch`: 1 and 0 until then); then its last pose,
    rate and acceleration. scratch (3, max(S, len(STATISTICS)))."""
    keep, gain, signals = scratch[0], scratch[1], scratch[2]
    for k in range(bank.lengths.shape[0]):
        since = count - bank.ready[k]
        if since < 0:
            continue
        for s in range(memory.decay.shape[0]):
            on = since >= memory.lag[s]
            keep[s] = memory.decay[s] if on else 1.0
            gain[s] = 1.0 - memory.decay[s] if on else 0.0
            state.norm[k, s] = keep[s] * state.norm[k, s] + gain[s]
        for d in range(6):
            _signals(pose, bank.dt, state.last, estimates, k, d, signals)
            for s in range(memory.decay.shape[0]):
                state.ew[k, d, s] = keep[s] * state.ew[k, d, s] + gain[s] * signals[memory.signal[s]]
            state.last[k, 0, d] = pose[d]
            state.last[k, 1, d] = estimates[k, 0, d]
            state.last[k, 2, d] = estimates[k, 1, d]


@fast_inline
def _advance(pose, bank, memory, state, estimates, scratch):
    """Push `pose` (6,); each member's rate and acceleration (K, 2, 6) into `estimates`; the ready members'
    memories updated. Returns the poses so far."""
    count, newest = push(pose, state.buffer, state.counters)
    _estimate(bank, state.buffer, count, newest, estimates)
    _remember(pose, bank, memory, state, estimates, count, scratch)
    return count


@fast_inline
def _features(count, ready, memory, state, features):
    """The raw memory features (6, K, S) of the ready members (0 for the others): the logs of their
    bias-corrected means plus each statistic's floor."""
    for k in range(ready.shape[0]):
        full = count >= ready[k]
        for d in range(6):
            for s in range(memory.decay.shape[0]):
                norm = state.norm[k, s]
                value = state.ew[k, d, s] / norm if full and norm > 0.0 else 0.0
                features[d, k, s] = log(value + memory.floor[s]) if full else 0.0


@fast_inline
def _silu(x):
    return x / (1.0 + exp(-x))


@fast_inline
def _sigmoid(x):
    return 1.0 / (1.0 + exp(-x))


@fast_inline
def _mlp(x, layers, h1, h2):
    """Two SiLU `layers` of x into h2 (h1 scratch): the memory gate's body and the correction's."""
    for u in range(layers.b1.shape[0]):
        total = layers.b1[u]
        for i in range(x.shape[0]):
            total += layers.w1[u, i] * x[i]
        h1[u] = _silu(total)
    for u in range(layers.b2.shape[0]):
        total = layers.b2[u]
        for i in range(h1.shape[0]):
            total += layers.w2[u, i] * h1[i]
        h2[u] = _silu(total)


@fast_inline
def _gru(x, cell, h, products):
    """The recurrent gate's body: one GRU step of x on h (H,) in place, as torch.nn.GRU's cell (rows of wi
    (3H, ·), wh (3H, H), bi, bh: reset, update, new). products (2, 3H): scratch for the input and hidden ones."""
    n = h.shape[0]
    for u in range(3 * n):
        total_i, total_h = cell.bi[u], cell.bh[u]
        for i in range(x.shape[0]):
            total_i += cell.wi[u, i] * x[i]
        for i in range(n):
            total_h += cell.wh[u, i] * h[i]
        products[0, u], products[1, u] = total_i, total_h
    for u in range(n):
        reset = _sigmoid(products[0, u] + products[1, u])
        update = _sigmoid(products[0, n + u] + products[1, n + u])
        new = tanh(products[0, 2 * n + u] + reset * products[1, 2 * n + u])
        h[u] = (1.0 - update) * new + update * h[u]


@fast_inline
def _gate_input(features, ready, count, memory, gate, d, x):
    """DOF d's gate input into x: its standardised memory features (0 for a member not ready), its one-hot and,
    for a gate of ages, each time constant's age 1 - decay^count (how full it is)."""
    n_members, n_stats = features.shape[1], features.shape[2]
    width = n_members * n_stats
    for k in range(n_members):
        full = count >= ready[k]
        for s in range(n_stats):
            i = k * n_stats + s
            x[i] = (features[d, k, s] - gate.mean[d, i]) / gate.std[d, i] if full else 0.0
    for i in range(6):
        x[width + i] = 1.0 if i == d else 0.0
    if gate.ages:
        for s in range(n_stats):
            x[width + 6 + s] = 1.0 - memory.decay[s] ** count


@fast_inline
def _softmax(logits, ready, count, out):
    """`out` (K,): softmax of `logits` (K,) over the ready members, 0 for the others."""
    top = -1e300
    for k in range(out.shape[0]):
        if count >= ready[k]:
            top = max(top, logits[k])
    total = 0.0
    for k in range(out.shape[0]):
        out[k] = exp(logits[k] - top) if count >= ready[k] else 0.0
        total += out[k]
    for k in range(out.shape[0]):
        out[k] /= total


@fast_inline
def _gate(features, ready, count, memory, gate, state, x, h1, h2, products, logits):
    """The gate's weights (2, 6, K) into state.weights: per DOF, its body over :func:`_gate_input` (a recurrent
    gate's stepping that DOF's hidden state, its output the new state), then softmax weights over the ready
    members, one set for the rate and one for the acceleration. x, h1, h2, products, logits (K,): scratch."""
    n_members = features.shape[1]
    for d in range(6):
        _gate_input(features, ready, count, memory, gate, d, x)
        if gate.recurrent:
            _gru(x, gate.gru, state.hidden[d], products)
            for u in range(h2.shape[0]):
                h2[u] = state.hidden[d, u]
        else:
            _mlp(x, gate.mlp, h1, h2)
        for o in range(2):
            for k in range(n_members):
                row = o * n_members + k
                total = gate.b3[row]
                for i in range(h2.shape[0]):
                    total += gate.w3[row, i] * h2[i]
                logits[k] = total
            _softmax(logits, ready, count, state.weights[o, d])


@fast_inline
def _correct(buffer, newest, correction, x, h1, h2, out):
    """The correction, in place on the gated rate and acceleration `out` (2, 6): per DOF, two SiLU layers over
    the standardised offsets of its C - 1 older poses from the newest (buffer[:, newest] the newest), its rate and
    acceleration and its one-hot, adding w3 · h + b3 in units of scale (2, 6). x (C + 7), h1, h2: scratch."""
    c, window = correction, correction.window
    for d in range(6):
        for j in range(window - 1):
            x[j] = (buffer[d, newest - window + 1 + j] - buffer[d, newest] - c.mean[d, j]) / c.std[d, j]
        for o in range(2):
            x[window - 1 + o] = (out[o, d] - c.mean[d, window - 1 + o]) / c.std[d, window - 1 + o]
        for i in range(6):
            x[window + 1 + i] = 1.0 if i == d else 0.0
        _mlp(x, c.mlp, h1, h2)
        for o in range(2):
            total = c.b3[o]
            for i in range(h2.shape[0]):
                total += c.w3[o, i] * h2[i]
            out[o, d] += total * c.scale[o, d]


@fast_inline
def _startup(bank, buffer, count, newest, out):
    """The estimate (2, 6) into `out` before the first member is ready: bank.startup's fit over every pose so far."""
    for o in range(2):
        for d in range(6):
            total = 0.0
            for j in range(count):
                total += bank.startup[count - 1, o, j] * (buffer[d, newest - count + 1 + j] - buffer[d, newest])
            out[o, d] = total


@fast_kernel
def bank_features(poses, estimates_out, features_out, bank, memory, every, first):
    """The bank and its memory over sequences (N, T, 6) from a fresh state, for training the gate: at the gate's
    steps (every `every`-th pose) from step `first` on, the members' estimates (N, S', K, 2, 6) and raw features
    (N, S', 6, K, S), or none where features_out has no slots (N, 0, …)."""
    n_members, n_stats = bank.lengths.shape[0], memory.decay.shape[0]
    span = np.max(bank.lengths)
    scratch = np.zeros((3, max(n_stats, N_SIGNALS)))
    for row in range(poses.shape[0]):
        state = fresh_state(span, n_members, n_stats, 0)
        estimates = np.zeros((n_members, 2, 6))
        slot = 0
        for t in range(poses.shape[1]):
            count = _advance(poses[row, t], bank, memory, state, estimates, scratch)
            if t >= first and count % every == 0 and slot < estimates_out.shape[1]:
                estimates_out[row, slot] = estimates
                if features_out.shape[1] > 0:
                    _features(count, bank.ready, memory, state, features_out[row, slot])
                slot += 1


@fast_kernel
def run(poses, bank, memory, gate, correction, guard, state, guard_state, rates_out, held_out):
    """The estimator over consecutive poses (T, 6) from `state` and `guard_state` (updated in place): rate and
    acceleration (T, 2, 6) into rates_out, and whether the guard held each row (T,) into held_out. The gate runs
    at every gate.every-th pose and when the first member is ready, its weights held in between (a recurrent
    gate's hidden state steps then too); until then bank.startup gives the estimate. A correction adds to the
    gated estimates from its window's C-th pose on; the guard then holds what has lain beyond its caps."""
    n_members, n_stats = bank.lengths.shape[0], memory.decay.shape[0]
    estimates = np.zeros((n_members, 2, 6))
    features = np.zeros((6, n_members, n_stats))
    scratch = np.zeros((3, max(n_stats, N_SIGNALS)))
    width = state.hidden.shape[1] if gate.recurrent else gate.mlp.b2.shape[0]
    x = np.zeros(gate.gru.wi.shape[1] if gate.recurrent else gate.mlp.w1.shape[1])
    h1, h2, products = np.zeros(gate.mlp.b1.shape[0]), np.zeros(width), np.zeros((2, gate.gru.bi.shape[0]))
    logits = np.zeros(n_members)
    shortest = np.min(bank.ready)
    span = state.buffer.shape[1] // 2
    units = correction.mlp.b1.shape[0]
    cx, ch1, ch2 = np.zeros(correction.window + 7), np.zeros(units), np.zeros(units)
    coefficients, reference = np.zeros(guard.fits.shape[1]), np.zeros((2, 6))
    for t in range(poses.shape[0]):
        count = _advance(poses[t], bank, memory, state, estimates, scratch)
        newest = (state.counters[1] - 1) % span + span
        if count < shortest:
            _startup(bank, state.buffer, count, newest, rates_out[t])
        else:
            if count % gate.every == 0 or count == shortest:
                _features(count, bank.ready, memory, state, features)
                _gate(features, bank.ready, count, memory, gate, state, x, h1, h2, products, logits)
            for o in range(2):
                for d in range(6):
                    total = 0.0
                    for k in range(n_members):
                        total += state.weights[o, d, k] * estimates[k, o, d]
                    rates_out[t, o, d] = total
            if correction.window and count >= correction.window:
                _correct(state.buffer, newest, correction, cx, ch1, ch2, rates_out[t])
        held_out[t] = guard_step(poses[t], guard, guard_state, rates_out[t], coefficients, reference)
