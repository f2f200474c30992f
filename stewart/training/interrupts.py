"""Ctrl-C during training: deferred to the next step, so that a run always ends KILLED with its store intact."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import lightning as L
from lightning.pytorch.callbacks import Callback


class Interrupt:
    """Ctrl-C, deferred to the points that `check` it: the first SIGINT is noted, a second raises at once."""

    def __init__(self) -> None:
        self.requested = False

    def handle(self, _signum: int, _frame: object) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print("\nCtrl-C: stopping after this step (again to stop at once)", file=sys.stderr, flush=True)

    def check(self) -> None:
        """Raise KeyboardInterrupt here if Ctrl-C was pressed."""
        if self.requested:
            raise KeyboardInterrupt


@contextmanager
def deferred_interrupts() -> Iterator[Interrupt]:
    """Defer Ctrl-C while the block runs, on the main thread where Python takes it as KeyboardInterrupt.

    A KeyboardInterrupt raised in the middle of a write to a sqlite MLflow store can leave the database
    locked, so that the run can no longer end KILLED; deferred, it is raised between steps instead.
    """
    interrupt = Interrupt()
    takes_ctrl_c = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    if not takes_ctrl_c or threading.current_thread() is not threading.main_thread():
        yield interrupt
        return
    previous = signal.signal(signal.SIGINT, interrupt.handle)
    try:
        yield interrupt
    finally:
        signal.signal(signal.SIGINT, previous)


class StopOnInterrupt(Callback):
    """Ends training at the next batch once Ctrl-C was pressed; `train` then raises KeyboardInterrupt."""

    def __init__(self, interrupt: Interrupt) -> None:
        self.interrupt = interrupt

    def on_train_batch_end(self, trainer: L.Trainer, *_args: object) -> None:
        if self.interrupt.requested:
            trainer.should_stop = True
