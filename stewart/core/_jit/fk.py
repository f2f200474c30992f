"""Compiled single-step kernels behind :mod:`stewart.solvers.learned`: one LSTM or MLP step over trained weights.

At batch 1 a step is ~46 kFLOP, so the cost of calling torch op by op, not the
arithmetic, is what a streaming step pays; one compiled call removes it. The weights come as namedtuples
(:class:`Affine`, :class:`Head`, :class:`LSTMWeights`, :class:`MLPWeights`), called through
:func:`stewart.core._jit.numba.compiled` so that their typing costs nothing a step.
"""

from __future__ import annotations

from math import exp, tanh
from typing import NamedTuple

import numpy as np

from stewart.core._jit.numba import fast_inline, fast_kernel


@fast_kernel
def _sigmoid(x):
    return 1.0 / (1.0 + exp(-x))


class Affine(NamedTuple):
    """The network's units: x_n = x · in_scale + in_shift in (C,), y = y_n · out_scale + out_shift out (18,)."""

    in_scale: np.ndarray
    in_shift: np.ndarray
    out_scale: np.ndarray
    out_shift: np.ndarray


class Head(NamedTuple):
    """The linear head w (18, H), b (18,) and the linear input-to-output path skip_w (18, C), skip_b (18,)
    (zeros without one)."""

    w: np.ndarray
    b: np.ndarray
    skip_w: np.ndarray
    skip_b: np.ndarray


class LSTMWeights(NamedTuple):
    """A stacked LSTM: w_ih (L, 4H, W), w_hh (L, 4H, H), bias (L, 4H) = b_ih + b_hh, widths (L,) the input width
    of each layer."""

    w_ih: np.ndarray
    w_hh: np.ndarray
    bias: np.ndarray
    widths: np.ndarray


class MLPWeights(NamedTuple):
    """A tanh (or, with `silu`, SiLU) MLP: weights (L, H, W), biases (L, H), widths (L,) the input width of each
    layer."""

    weights: np.ndarray
    biases: np.ndarray
    widths: np.ndarray
    silu: bool


@fast_kernel
def lstm_step(x, units, lstm, head, h, c, gates, xn, y):
    """One step of a stacked LSTM (torch gate order i, f, g, o) and its head, in physical units.

    x (C,) the physical input channels the network reads; h, c (L, H) state, updated in place; gates (4H,),
    xn (C,) scratch; y (18,) physical output.
    """
    _normalise(x, units, xn)
    n_layers, hidden = h.shape
    for layer in range(n_layers):
        width = lstm.widths[layer]
        for g in range(4 * hidden):
            total = lstm.bias[layer, g]
            if layer == 0:
                for k in range(width):
                    total += lstm.w_ih[0, g, k] * xn[k]
            else:
                for k in range(width):
                    total += lstm.w_ih[layer, g, k] * h[layer - 1, k]
            for k in range(hidden):
                total += lstm.w_hh[layer, g, k] * h[layer, k]
            gates[g] = total
        for k in range(hidden):
            i = _sigmoid(gates[k])
            f = _sigmoid(gates[hidden + k])
            cell = tanh(gates[2 * hidden + k])
            o = _sigmoid(gates[3 * hidden + k])
            c[layer, k] = f * c[layer, k] + i * cell
            h[layer, k] = o * tanh(c[layer, k])
    _head(h[n_layers - 1], xn, head, units, y)


@fast_kernel
def mlp_step(x, units, mlp, head, a, b, xn, y):
    """One step of an MLP and its head, in physical units: a (max(H, C),), b (H,), xn (C,) scratch."""
    _normalise(x, units, xn)
    n_layers, hidden = mlp.biases.shape
    for k in range(mlp.widths[0]):
        a[k] = xn[k]
    for layer in range(n_layers):
        for g in range(hidden):
            total = mlp.biases[layer, g]
            for k in range(mlp.widths[layer]):
                total += mlp.weights[layer, g, k] * a[k]
            b[g] = total * _sigmoid(total) if mlp.silu else tanh(total)
        for g in range(hidden):
            a[g] = b[g]
    _head(a[:hidden], xn, head, units, y)


@fast_inline
def _normalise(x, units, xn):
    for k in range(xn.shape[0]):
        xn[k] = x[k] * units.in_scale[k] + units.in_shift[k]


@fast_inline
def _head(features, xn, head, units, y):
    """y = (head.w features + head.b + head.skip_w xn + head.skip_b), back to physical units."""
    for j in range(y.shape[0]):
        total = head.b[j] + head.skip_b[j]
        for k in range(features.shape[0]):
            total += head.w[j, k] * features[k]
        for k in range(xn.shape[0]):
            total += head.skip_w[j, k] * xn[k]
        y[j] = total * units.out_scale[j] + units.out_shift[j]
