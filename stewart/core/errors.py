"""How the commands answer a user's mistake, and a stop: one line on stderr, no traceback.

A missing run or file, a corrupt checkpoint or dataset, or a bad config value or override is the user's to
fix, and a traceback only hides the line that says how: exit status 2. Ctrl-C or SIGTERM ends a command with
one line saying how to go on (the run it left KILLED and how to resume it, say) and exit status 128 + the
signal's number, 130 or 143, as a shell reports a process the signal ended. ``HYDRA_FULL_ERROR=1`` still shows
the whole trace. A leaf module: everything may import it, it imports nothing of the project.
"""

from __future__ import annotations

import functools
import os
import signal
import sys
from collections.abc import Callable
from typing import TypeVar

from hydra.errors import HydraException, MissingConfigException


class CorruptFileError(Exception):
    """A stored file (a dataset, a checkpoint) cannot be read back intact."""


class Stopped(KeyboardInterrupt):
    """Ctrl-C or SIGTERM on its way up to the command: the signal's number, and the run it ended KILLED, once
    one had started. A KeyboardInterrupt, so that everything which ends its work on Ctrl-C ends it on this."""

    def __init__(self, signum: int = signal.SIGINT, run_id: str | None = None) -> None:
        super().__init__(signum, run_id)
        self.signum, self.run_id = int(signum), run_id

    @property
    def signal_name(self) -> str:
        """``Ctrl-C`` or the signal's name (``SIGTERM``)."""
        return "Ctrl-C" if self.signum == signal.SIGINT else signal.Signals(self.signum).name

    @property
    def exit_status(self) -> int:
        """128 + the signal's number: 130 for Ctrl-C, 143 for SIGTERM."""
        return 128 + self.signum


def stopped(interrupt: KeyboardInterrupt, run_id: str | None = None) -> Stopped:
    """`interrupt` as a :class:`Stopped` (a bare KeyboardInterrupt is Ctrl-C), naming `run_id` where given."""
    if isinstance(interrupt, Stopped):
        return Stopped(interrupt.signum, run_id or interrupt.run_id)
    return Stopped(signal.SIGINT, run_id)


# The errors a command's user can cause (HydraException: a bad override where a command composes the config
# itself); anything else, a KeyError included, is a bug and keeps its traceback.
USER_ERRORS: tuple[type[BaseException], ...] = (
    LookupError,
    FileNotFoundError,
    ValueError,
    CorruptFileError,
    HydraException,
)


F = TypeVar("F", bound=Callable[..., object])


def one_line(error: BaseException) -> str:
    """The error's message on one line; a missing config option's without Hydra's search path, which says only
    where Hydra looked (the message names the options there are)."""
    message = str(error)
    if isinstance(error, MissingConfigException):
        message = message.split("Config search path", 1)[0]
    return " ".join(message.split()) or type(error).__name__


def user_errors(command: str, on_stop: Callable[[Stopped], str] | None = None) -> Callable[[F], F]:
    """Decorate a command's entry point so that a USER_ERRORS exception exits 2 with ``<command>: <message>``,
    and Ctrl-C or SIGTERM exits 130 or 143 with ``<command>: stopped by <signal>; <on_stop(it)>``: how to go
    on."""

    def decorate(entry: F) -> F:
        @functools.wraps(entry)
        def wrapped(*args: object, **kwargs: object) -> object:
            try:
                return entry(*args, **kwargs)
            except USER_ERRORS as error:
                if isinstance(error, KeyError) or os.environ.get("HYDRA_FULL_ERROR") == "1":
                    raise
                print(f"{command}: {one_line(error)}", file=sys.stderr)
                sys.exit(2)
            except KeyboardInterrupt as interrupt:
                if os.environ.get("HYDRA_FULL_ERROR") == "1":
                    raise
                stop = stopped(interrupt)
                how = on_stop(stop) if on_stop is not None else ""
                print(f"{command}: stopped by {stop.signal_name}" + (f"; {how}" if how else ""), file=sys.stderr)
                sys.exit(stop.exit_status)

        return wrapped  # type: ignore[return-value]

    return decorate
