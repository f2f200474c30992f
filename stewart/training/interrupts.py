"""Ctrl-C during training, and SIGTERM as Ctrl-C: deferred to the next step, so that a run always ends KILLED with
its store intact. SLURM and most schedulers send SIGTERM before SIGKILL; :func:`terminate_as_interrupt` makes a
command take it as it takes Ctrl-C. Lightning's side, a callback that ends training at the next batch, is
:class:`stewart.training.fitting.StopOnInterrupt`; this module loads without torch, so sweep workers and
commands take signals before the trainer loads. Either signal arrives as :class:`~stewart.core.errors.Stopped`, a
KeyboardInterrupt that keeps its number, so that the command ends with the exit status a shell expects."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

from stewart.core.errors import Stopped

DEFERRED = (signal.SIGINT, signal.SIGTERM)  # the signals a command takes as Ctrl-C, where it opted in


@contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Take SIGTERM while the block runs as Ctrl-C (KeyboardInterrupt, deferred in training by
    :func:`deferred_interrupts`) rather than dying at once; on the main thread only, elsewhere a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _stop_now)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _stop_now(signum: int, _frame: FrameType | None) -> None:
    """SIGTERM taken as Ctrl-C is, where nothing defers it: raised where the program is."""
    raise Stopped(signum)


# the handlers under which a signal already is a KeyboardInterrupt: Python's own for Ctrl-C, and SIGTERM's above
AS_INTERRUPT = (signal.default_int_handler, _stop_now)


class Interrupt:
    """Ctrl-C (or SIGTERM), deferred to the points that `check` it: the first is noted, a second raises at once."""

    def __init__(self) -> None:
        self.requested = False
        self.signum = int(signal.SIGINT)

    def handle(self, signum: int, _frame: FrameType | None) -> None:
        if self.requested:
            raise Stopped(signum)
        self.requested, self.signum = True, signum
        name = Stopped(signum).signal_name
        print(f"\n{name}: stopping after this step (again to stop at once)", file=sys.stderr, flush=True)

    def check(self) -> None:
        """Raise :class:`Stopped` (a KeyboardInterrupt) here if Ctrl-C or SIGTERM came."""
        if self.requested:
            raise Stopped(self.signum)


@contextmanager
def deferred_interrupts() -> Iterator[Interrupt]:
    """Defer Ctrl-C (and SIGTERM, where :func:`terminate_as_interrupt` made it one) while the block runs, on the
    main thread where Python takes it as KeyboardInterrupt.

    A KeyboardInterrupt raised in the middle of a write to a sqlite MLflow store can leave the database
    locked, so that the run can no longer end KILLED; deferred, it is raised between steps instead.
    """
    interrupt = Interrupt()
    if threading.current_thread() is not threading.main_thread():
        yield interrupt
        return
    taken = [s for s in DEFERRED if signal.getsignal(s) in AS_INTERRUPT]
    previous = {s: signal.signal(s, interrupt.handle) for s in taken}
    try:
        yield interrupt
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
