"""Compiled single-step kernels behind :mod:`stewart.fk`: one LSTM or MLP step over trained weights.

At batch 1 a step is ~46 kFLOP, so the cost of calling torch op by op, not the
arithmetic, is what a streaming step pays; one compiled call removes it.
"""

from math import exp, tanh

import numba as nb

# Reassociation lets LLVM vectorise the dot products; the result still matches torch (float32) to 1e-5.
_jit = nb.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})


@_jit
def _sigmoid(x):
    return 1.0 / (1.0 + exp(-x))


@_jit
def lstm_step(x, in_scale, in_shift, w_ih, w_hh, bias, widths, head_w, head_b, out_scale, out_shift, h, c, gates, y):
    """One step of a stacked LSTM (torch gate order i, f, g, o) and its linear head, in physical units.

    x (18,) physical input; w_ih (L, 4H, W), w_hh (L, 4H, H), bias (L, 4H) = b_ih + b_hh, widths (L,)
    the input width of each layer; head (18, H), (18,); h, c (L, H) state, updated in place;
    gates (4H,) scratch; y (18,) physical output.
    """
    n_layers, hidden = h.shape
    for layer in range(n_layers):
        width = widths[layer]
        for g in range(4 * hidden):
            total = bias[layer, g]
            if layer == 0:
                for k in range(width):
                    total += w_ih[0, g, k] * (x[k] * in_scale[k] + in_shift[k])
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
    for j in range(y.shape[0]):
        total = head_b[j]
        for k in range(hidden):
            total += head_w[j, k] * h[n_layers - 1, k]
        y[j] = total * out_scale[j] + out_shift[j]


@_jit
def mlp_step(x, in_scale, in_shift, weights, biases, widths, head_w, head_b, out_scale, out_shift, a, b, y):
    """One step of a tanh MLP and its linear head, in physical units.

    weights (L, H, W), biases (L, H), widths (L,) input width of each layer; a, b (H,) scratch.
    """
    n_layers, hidden = biases.shape
    for k in range(widths[0]):
        a[k] = x[k] * in_scale[k] + in_shift[k]
    for layer in range(n_layers):
        for g in range(hidden):
            total = biases[layer, g]
            for k in range(widths[layer]):
                total += weights[layer, g, k] * a[k]
            b[g] = tanh(total)
        for g in range(hidden):
            a[g] = b[g]
    for j in range(y.shape[0]):
        total = head_b[j]
        for k in range(hidden):
            total += head_w[j, k] * a[k]
        y[j] = total * out_scale[j] + out_shift[j]
