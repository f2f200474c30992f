"""The compiled steps' ring of their last poses: each pose written twice, `span` apart, so any window of up to
`span` poses that ends at the newest is one slice."""

from __future__ import annotations

from stewart.core._jit.numba import fast_inline


@fast_inline
def push(pose, buffer, counters):
    """Write `pose` (6,) at the head of the ring `buffer` (6, 2·span); `counters` (2,) the poses so far and the
    head, advanced. Returns the poses so far and the newest's column."""
    span = buffer.shape[1] // 2
    head = counters[1]
    for d in range(6):
        buffer[d, head] = pose[d]
        buffer[d, head + span] = pose[d]
    counters[0] += 1
    counters[1] = (head + 1) % span
    return counters[0], head + span
