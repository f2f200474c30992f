"""How the commands answer a user's mistake: one line on stderr naming the problem, exit status 2, no traceback.

A missing run or file, a corrupt checkpoint or dataset, or a bad config value or override is the user's to
fix, and a traceback only hides the line that says how. ``HYDRA_FULL_ERROR=1`` still shows the whole trace.
A leaf module: everything may import it, it imports nothing of the project.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import TypeVar

from hydra.errors import HydraException, MissingConfigException


class CorruptFileError(Exception):
    """A stored file (a dataset, a checkpoint) cannot be read back intact."""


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


def user_errors(command: str) -> Callable[[F], F]:
    """Decorate a command's entry point so that a USER_ERRORS exception exits 2 with ``<command>: <message>``."""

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

        return wrapped  # type: ignore[return-value]

    return decorate
