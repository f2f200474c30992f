"""Compiled kernels behind :mod:`stewart.core.rate_gate`: one step of the FIR bank and its exponentially weighted
memory, and the gate over that memory.

A step is one call for every member, DOF and statistic: called op by op from numpy, the bank's few hundred small
dot products would cost far more in calls than in arithmetic. The batch path runs the same step over every
sample, so a stream and a batch agree to rounding.
"""

from __future__ import annotations

from math import exp, log, tanh

import numpy as np

from stewart.core._jit.numba import fast_inline, fast_kernel

ACCEL_FLOOR = 1e-12  # (m/s²)², (rad/s²)²: a memory of squared accelerations is read as log(value + this)
RESIDUAL_FLOOR = 1e-18  # m², rad²: and one of squared one-step residuals as log(value + this)


@fast_inline
def _advance(pose, dt, buffer, counters, lengths, ready, grow, grow_taps, starts, taps, tap_sums, decay_a, decay_r,
             ew_a, norm_a, ew_r, norm_r, last, estimates):  # fmt: skip
    """Push `pose` (6,) into the ring `buffer` (6, 2M); write each member's rate and acceleration (K, 2, 6) at it;
    update the memories.

    counters (2,): poses so far, ring head. Member k reads the last lengths[k] poses as offsets from the newest,
    with taps[:, :, starts[k]: starts[k] + lengths[k]] (2, 6, ·), oldest first (tap_sums (K, 2, 6) their sums:
    the offsets' dot product is the poses' minus the newest pose's times the sum), from the ready[k]-th pose on;
    a growing member (grow[k] = g ≥ 0) estimates before it is full, over the c poses so far, with
    grow_taps[g, c - 1, :, :, :c] (2, 6, c). Its memories: ew_a (K, 6, A)
    of its squared acceleration under decays decay_a (A,), ew_r (K, 6, R) of its squared one-step residual (the
    pose against last step's prediction, constant acceleration from `last` (K, 3, 6): pose, rate, acceleration)
    under decay_r (R,); norm_* (K, ·) the weight each has gathered, so value = ew / norm is the bias-corrected
    mean. A member not yet ready estimates 0 and gathers nothing.
    """
    span = buffer.shape[1] // 2
    head = counters[1]
    for d in range(6):
        buffer[d, head] = pose[d]
        buffer[d, head + span] = pose[d]
    counters[0] += 1
    counters[1] = (head + 1) % span
    count = counters[0]
    newest = head + span
    for k in range(lengths.shape[0]):
        n = lengths[k]
        if count < ready[k]:
            estimates[k] = 0.0
            continue
        if count < n:  # a growing member, over every pose so far
            for o in range(2):
                for d in range(6):
                    weights = grow_taps[grow[k], count - 1, o, d]
                    total = 0.0
                    for j in range(count):
                        total += weights[j] * (buffer[d, newest - count + 1 + j] - buffer[d, newest])
                    estimates[k, o, d] = total
        else:
            first = newest - n + 1
            for d in range(6):  # rate and acceleration in one pass: each pose is loaded once for both
                window = buffer[d, first : newest + 1]
                rate_taps = taps[0, d, starts[k] : starts[k] + n]
                accel_taps = taps[1, d, starts[k] : starts[k] + n]
                rate, accel = 0.0, 0.0
                for j in range(n):
                    rate += rate_taps[j] * window[j]
                    accel += accel_taps[j] * window[j]
                estimates[k, 0, d] = rate - tap_sums[k, 0, d] * buffer[d, newest]
                estimates[k, 1, d] = accel - tap_sums[k, 1, d] * buffer[d, newest]
        predicted = count > ready[k]  # last step's prediction exists
        for s in range(decay_a.shape[0]):
            norm_a[k, s] = decay_a[s] * norm_a[k, s] + (1.0 - decay_a[s])
        if predicted:
            for s in range(decay_r.shape[0]):
                norm_r[k, s] = decay_r[s] * norm_r[k, s] + (1.0 - decay_r[s])
        for d in range(6):
            accel = estimates[k, 1, d]
            for s in range(decay_a.shape[0]):
                ew_a[k, d, s] = decay_a[s] * ew_a[k, d, s] + (1.0 - decay_a[s]) * accel * accel
            if predicted:
                guess = last[k, 0, d] + dt * last[k, 1, d] + 0.5 * dt * dt * last[k, 2, d]
                residual = pose[d] - guess
                for s in range(decay_r.shape[0]):
                    ew_r[k, d, s] = decay_r[s] * ew_r[k, d, s] + (1.0 - decay_r[s]) * residual * residual
            last[k, 0, d] = pose[d]
            last[k, 1, d] = estimates[k, 0, d]
            last[k, 2, d] = estimates[k, 1, d]


@fast_inline
def _features(count, ready, ew_a, norm_a, ew_r, norm_r, features):
    """The raw memory features (6, K, A + R) of the ready members (0 for the others): the logs of their
    bias-corrected means (module floors)."""
    n_a = ew_a.shape[2]
    for k in range(ready.shape[0]):
        full = count >= ready[k]
        for d in range(6):
            for s in range(n_a):
                features[d, k, s] = log(ew_a[k, d, s] / norm_a[k, s] + ACCEL_FLOOR) if full else 0.0
            for s in range(ew_r.shape[2]):
                value = ew_r[k, d, s] / norm_r[k, s] if full and norm_r[k, s] > 0.0 else 0.0
                features[d, k, n_a + s] = log(value + RESIDUAL_FLOOR) if full else 0.0


@fast_inline
def _silu(x):
    return x / (1.0 + exp(-x))


@fast_inline
def _sigmoid(x):
    return 1.0 / (1.0 + exp(-x))


@fast_inline
def _mlp(x, w1, b1, w2, b2, h1, h2):
    """The memory gate's body: two SiLU layers of x into h2 (h1 scratch)."""
    for u in range(b1.shape[0]):
        total = b1[u]
        for i in range(x.shape[0]):
            total += w1[u, i] * x[i]
        h1[u] = _silu(total)
    for u in range(b2.shape[0]):
        total = b2[u]
        for i in range(h1.shape[0]):
            total += w2[u, i] * h1[i]
        h2[u] = _silu(total)


@fast_inline
def _gru(x, wi, wh, bi, bh, h, gates):
    """The recurrent gate's body: one GRU step of x on h (H,) in place, as torch.nn.GRU's cell (rows of wi (3H,
    ·), wh (3H, H), bi, bh: reset, update, new). gates (2, 3H): scratch for the input and hidden products."""
    n = h.shape[0]
    for u in range(3 * n):
        total_i, total_h = bi[u], bh[u]
        for i in range(x.shape[0]):
            total_i += wi[u, i] * x[i]
        for i in range(n):
            total_h += wh[u, i] * h[i]
        gates[0, u], gates[1, u] = total_i, total_h
    for u in range(n):
        reset = _sigmoid(gates[0, u] + gates[1, u])
        update = _sigmoid(gates[0, n + u] + gates[1, n + u])
        new = tanh(gates[0, 2 * n + u] + reset * gates[1, 2 * n + u])
        h[u] = (1.0 - update) * new + update * h[u]


@fast_inline
def _gate(features, ready, count, decay_a, decay_r, mean, std, w1, b1, w2, b2, wi, wh, bi, bh, w3, b3, hidden, x,
          h1, h2, gates, weights):  # fmt: skip
    """The gate: per DOF, its body over that DOF's standardised memory features (6, K, S), its one-hot and, where
    x has room for them, the memories' ages (S: 1 - decay^count, how full each time constant is), then softmax
    weights (2, 6, K) over the ready members (0 for the others), one set for the rate and one for the
    acceleration. The body is the two-layer SiLU MLP w1 … b2, or, where wh has rows, a GRU step on that DOF's
    hidden state hidden[d] (its output the new state). x, h1, h2, gates: scratch."""
    n_members, n_stats = features.shape[1], features.shape[2]
    width = n_members * n_stats
    recurrent = wh.shape[0] > 0
    aged = x.shape[0] > width + 6
    for d in range(6):
        for k in range(n_members):
            full = count >= ready[k]
            for s in range(n_stats):
                i = k * n_stats + s
                x[i] = (features[d, k, s] - mean[d, i]) / std[d, i] if full else 0.0
        for i in range(6):
            x[width + i] = 1.0 if i == d else 0.0
        if aged:
            for s in range(decay_a.shape[0]):
                x[width + 6 + s] = 1.0 - decay_a[s] ** count
            for s in range(decay_r.shape[0]):
                x[width + 6 + decay_a.shape[0] + s] = 1.0 - decay_r[s] ** count
        if recurrent:
            _gru(x, wi, wh, bi, bh, hidden[d], gates)
            for u in range(h2.shape[0]):
                h2[u] = hidden[d, u]
        else:
            _mlp(x, w1, b1, w2, b2, h1, h2)
        for o in range(2):
            top = -1e300
            for k in range(n_members):
                if count >= ready[k]:
                    row = w3[o * n_members + k]
                    total = b3[o * n_members + k]
                    for i in range(h2.shape[0]):
                        total += row[i] * h2[i]
                    weights[o, d, k] = total
                    top = max(top, total)
            weight_sum = 0.0
            for k in range(n_members):
                if count >= ready[k]:
                    weights[o, d, k] = exp(weights[o, d, k] - top)
                    weight_sum += weights[o, d, k]
                else:
                    weights[o, d, k] = 0.0
            for k in range(n_members):
                weights[o, d, k] /= weight_sum


@fast_inline
def _correct(buffer, newest, c_mean, c_std, c_w1, c_b1, c_w2, c_b2, c_w3, c_b3, c_scale, x, h1, h2, out):
    """The correction, in place on the gated rate and acceleration `out` (2, 6): per DOF, two SiLU layers over
    the standardised offsets of its C - 1 older poses from the newest (buffer[:, newest] the newest), its rate and
    acceleration and its one-hot, adding c_w3 · h + c_b3 in units of c_scale (2, 6). x (C + 7), h1, h2: scratch."""
    window = c_mean.shape[1] - 1
    for d in range(6):
        for j in range(window - 1):
            x[j] = (buffer[d, newest - window + 1 + j] - buffer[d, newest] - c_mean[d, j]) / c_std[d, j]
        for o in range(2):
            x[window - 1 + o] = (out[o, d] - c_mean[d, window - 1 + o]) / c_std[d, window - 1 + o]
        for i in range(6):
            x[window + 1 + i] = 1.0 if i == d else 0.0
        _mlp(x, c_w1, c_b1, c_w2, c_b2, h1, h2)
        for o in range(2):
            total = c_b3[o]
            for i in range(h2.shape[0]):
                total += c_w3[o, i] * h2[i]
            out[o, d] += total * c_scale[o, d]


@fast_kernel
def bank_features(poses, estimates_out, features_out, dt, lengths, ready, grow, grow_taps, starts, taps, tap_sums,
                  decay_a, decay_r, every, first):  # fmt: skip
    """The bank and its memory over sequences (N, T, 6) from a fresh state, for training the gate: at the gate's
    steps (every `every`-th pose) from step `first` on, the members' estimates (N, S, K, 2, 6) and raw features
    (N, S, 6, K, A + R), or none where features_out has no slots (N, 0, …)."""
    n_members, n_a, n_r = lengths.shape[0], decay_a.shape[0], decay_r.shape[0]
    span = np.max(lengths)
    for row in range(poses.shape[0]):
        buffer = np.zeros((6, 2 * span))
        counters = np.zeros(2, np.int64)
        ew_a, norm_a = np.zeros((n_members, 6, n_a)), np.zeros((n_members, n_a))
        ew_r, norm_r = np.zeros((n_members, 6, n_r)), np.zeros((n_members, n_r))
        last = np.zeros((n_members, 3, 6))
        estimates = np.zeros((n_members, 2, 6))
        slot = 0
        for t in range(poses.shape[1]):
            _advance(poses[row, t], dt, buffer, counters, lengths, ready, grow, grow_taps, starts, taps, tap_sums,
                     decay_a, decay_r, ew_a, norm_a, ew_r, norm_r, last, estimates)  # fmt: skip
            if t >= first and counters[0] % every == 0 and slot < estimates_out.shape[1]:
                estimates_out[row, slot] = estimates
                if features_out.shape[1] > 0:
                    _features(counters[0], ready, ew_a, norm_a, ew_r, norm_r, features_out[row, slot])
                slot += 1


@fast_kernel
def run(poses, dt, lengths, ready, grow, grow_taps, starts, taps, tap_sums, decay_a, decay_r, every, startup, mean,
        std, w1, b1, w2, b2, wi, wh, bi, bh, w3, b3, c_mean, c_std, c_w1, c_b1, c_w2, c_b2, c_w3, c_b3, c_scale,
        buffer, counters, ew_a, norm_a, ew_r, norm_r, last, hidden, weights, rates_out):  # fmt: skip
    """The estimator over consecutive poses (T, 6) from the state it is given (buffer … weights, updated in
    place): rate and acceleration (T, 2, 6) into rates_out. The gate runs at every `every`-th pose and when the
    first member is ready, its weights (2, 6, K) held in between (a recurrent gate's state `hidden` (6, H) steps
    then too; an MLP gate's is (6, 0)). Until the first member is ready, `startup`
    (L, 2, L) gives them: row c holds the newest-sample weights over the first c + 1 poses. A correction
    (c_w1 with rows; :func:`_correct`) adds to the gated estimates from its window's C-th pose on."""
    n_members, n_stats = lengths.shape[0], decay_a.shape[0] + decay_r.shape[0]
    estimates = np.zeros((n_members, 2, 6))
    features = np.zeros((6, n_members, n_stats))
    width = hidden.shape[1] if wh.shape[0] > 0 else b2.shape[0]
    x, h1, h2 = np.zeros(wi.shape[1] if wh.shape[0] > 0 else w1.shape[1]), np.zeros(b1.shape[0]), np.zeros(width)
    gates = np.zeros((2, bi.shape[0]))
    shortest = np.min(ready)
    span = buffer.shape[1] // 2
    corrected = c_w1.shape[0] > 0
    window = c_mean.shape[1] - 1 if corrected else 0
    cx, ch1, ch2 = np.zeros(window + 7), np.zeros(c_b1.shape[0]), np.zeros(c_b1.shape[0])
    for t in range(poses.shape[0]):
        _advance(poses[t], dt, buffer, counters, lengths, ready, grow, grow_taps, starts, taps, tap_sums, decay_a,
                 decay_r, ew_a, norm_a, ew_r, norm_r, last, estimates)  # fmt: skip
        count = counters[0]
        if count >= shortest:
            if count % every == 0 or count == shortest:
                _features(count, ready, ew_a, norm_a, ew_r, norm_r, features)
                _gate(features, ready, count, decay_a, decay_r, mean, std, w1, b1, w2, b2, wi, wh, bi, bh, w3, b3,
                      hidden, x, h1, h2, gates, weights)  # fmt: skip
            for o in range(2):
                for d in range(6):
                    total = 0.0
                    for k in range(n_members):
                        total += weights[o, d, k] * estimates[k, o, d]
                    rates_out[t, o, d] = total
            if corrected and count >= window:
                newest = (counters[1] - 1) % span + span
                _correct(buffer, newest, c_mean, c_std, c_w1, c_b1, c_w2, c_b2, c_w3, c_b3, c_scale, cx, ch1, ch2,
                         rates_out[t])  # fmt: skip
            continue
        newest = (counters[1] - 1) % span + span
        for o in range(2):
            for d in range(6):
                total = 0.0
                for j in range(count):
                    total += startup[count - 1, o, j] * (buffer[d, newest - count + 1 + j] - buffer[d, newest])
                rates_out[t, o, d] = total
