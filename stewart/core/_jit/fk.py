"""Compiled single-step kernels behind :mod:`stewart.solvers.learned`: one LSTM or MLP step over trained weights.

At batch 1 a step is ~46 kFLOP, so the cost of calling torch op by op, not the
arithmetic, is what a streaming step pays; one compiled call removes it.
"""

from __future__ import annotations

from math import exp, tanh

from stewart.core._jit.numba import fast_inline, fast_kernel


@fast_kernel
def _sigmoid(x):
    return 1.0 / (1.0 + exp(-x))


@fast_kernel
def lstm_step(
    x, in_scale, in_shift, w_ih, w_hh, bias, widths, head_w, head_b, skip_w, skip_b, out_scale, out_shift,
    h, c, gates, xn, y,
):  # fmt: skip
    """One step of a stacked LSTM (torch gate order i, f, g, o) and its linear head, in physical units.

    x (C,) the physical input channels the network reads; w_ih (L, 4H, W), w_hh (L, 4H, H), bias (L, 4H) =
    b_ih + b_hh, widths (L,) the input width of each layer; head (18, H), (18,); skip (18, C), (18,) the
    linear input-to-output path (zeros without one); h, c (L, H) state, updated in place; gates (4H,),
    xn (C,) scratch;
    y (18,) physical output.
    """
    _normalise(x, in_scale, in_shift, xn)
    n_layers, hidden = h.shape
    for layer in range(n_layers):
        width = widths[layer]
        for g in range(4 * hidden):
            total = bias[layer, g]
            if layer == 0:
                for k in range(width):
                    total += w_ih[0, g, k] * xn[k]
            else:
                for k in range(width):
                    total += w_ih[layer, g, k] * h[layer - 1, k]
            for k in range(hidden):
                total += w_hh[layer, g, k] * h[layer, k]
            gates[g] = total
        for k in range(hidden):
            i = _sigmoid(gates[k])
            f = _sigmoid(gates[hidden + k])
            cell = tanh(gates[2 * hidden + k])
            o = _sigmoid(gates[3 * hidden + k])
            c[layer, k] = f * c[layer, k] + i * cell
            h[layer, k] = o * tanh(c[layer, k])
    _head(h[n_layers - 1], xn, head_w, head_b, skip_w, skip_b, out_scale, out_shift, y)


@fast_kernel
def mlp_step(
    x, in_scale, in_shift, weights, biases, widths, silu, head_w, head_b, skip_w, skip_b, out_scale, out_shift,
    a, b, xn, y,
):  # fmt: skip
    """One step of a tanh (or, with `silu`, SiLU) MLP and its linear head, in physical units.

    weights (L, H, W), biases (L, H), widths (L,) input width of each layer; skip as in
    :func:`lstm_step`; a (max(H, C),), b (H,), xn (C,) scratch.
    """
    _normalise(x, in_scale, in_shift, xn)
    n_layers, hidden = biases.shape
    for k in range(widths[0]):
        a[k] = xn[k]
    for layer in range(n_layers):
        for g in range(hidden):
            total = biases[layer, g]
            for k in range(widths[layer]):
                total += weights[layer, g, k] * a[k]
            b[g] = total * _sigmoid(total) if silu else tanh(total)
        for g in range(hidden):
            a[g] = b[g]
    _head(a[:hidden], xn, head_w, head_b, skip_w, skip_b, out_scale, out_shift, y)


@fast_inline
def _normalise(x, in_scale, in_shift, xn):
    for k in range(xn.shape[0]):
        xn[k] = x[k] * in_scale[k] + in_shift[k]


@fast_inline
def _head(features, xn, head_w, head_b, skip_w, skip_b, out_scale, out_shift, y):
    """y = (head_w features + head_b + skip_w xn + skip_b), back to physical units."""
    for j in range(y.shape[0]):
        total = head_b[j] + skip_b[j]
        for k in range(features.shape[0]):
            total += head_w[j, k] * features[k]
        for k in range(xn.shape[0]):
            total += skip_w[j, k] * xn[k]
        y[j] = total * out_scale[j] + out_shift[j]
