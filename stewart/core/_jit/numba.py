"""The numba decorators every compiled kernel module shares: caching, the GIL, inlining and fast math, set once."""

from __future__ import annotations

from collections.abc import Callable

import numba as nb

# Compiled code is cached on disk (the first run compiles, about 10 s), and kernels release the GIL so
# stewart._parallel.run_rows can split a batch across threads.
kernel = nb.njit(cache=True, nogil=True)


# Helpers are inlined at numba IR level: called as separate compiled functions they are not inlined by
# LLVM, and the kernels run about twice as slow.
inline = nb.njit(cache=True, nogil=True, inline="always")


# Reassociation and contraction let LLVM vectorise dot products. For the learned FK steps only: they
# still match torch (float32) to 1e-5, while the exact kinematics keep IEEE order.
FASTMATH = {"reassoc", "contract"}


fast_kernel = nb.njit(cache=True, nogil=True, fastmath=FASTMATH)


fast_inline = nb.njit(cache=True, nogil=True, inline="always", fastmath=FASTMATH)


def compiled(kernel: nb.core.dispatcher.Dispatcher, *args: object) -> Callable[..., None]:
    """`kernel`'s compiled overload for the types of `args`, to call with arguments of exactly those types: it skips
    the dispatcher's typing of each call, which for namedtuples of arrays is done in Python and costs more than
    one step itself."""
    signature = tuple(nb.typeof(arg) for arg in args)
    kernel.compile(signature)
    return kernel.get_overload(signature)
