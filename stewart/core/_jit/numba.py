"""The numba decorators every compiled kernel module shares: caching, the GIL, inlining and fast math, set once."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

import numba as nb

from stewart.core.atomic import write_text


def purge_stale_caches(folder: Path) -> bool:
    """Delete the compiled caches in `folder`/__pycache__ (.nbi, .nbc) unless its sources (*.py) are those they
    were compiled from (a digest beside them says which); returns whether it deleted them. numba checks only the
    file of the cached function, so a kernel that inlines a helper from another of these files would keep running
    the helper's old code after it changed. Unwritable folders, and caches that NUMBA_CACHE_DIR moves elsewhere,
    are left alone."""
    sources = sorted(folder.glob("*.py"))
    digest = hashlib.sha256(b"".join(path.name.encode() + path.read_bytes() for path in sources)).hexdigest()
    caches, stamp = folder / "__pycache__", folder / "__pycache__" / "sources.sha256"
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return False
        for cached in [*caches.glob("*.nbi"), *caches.glob("*.nbc")]:
            cached.unlink(missing_ok=True)
        write_text(stamp, digest)
    except OSError:
        return False
    return True


purge_stale_caches(Path(__file__).parent)  # before the first kernel of the folder is decorated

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
