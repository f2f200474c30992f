"""How the commands answer a user's mistake: one line on stderr naming the problem, exit status 2, no traceback.

A missing run or file, a corrupt checkpoint or dataset, or a bad config value or override is the user's to
fix, and a traceback only hides the line that says how. ``HYDRA_FULL_ERROR=1`` still shows the whole trace.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable, Sequence
from typing import TypeVar

import hydra
from hydra._internal.utils import get_args_parser
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException

from stewart.config import CONF_DIR
from stewart.datastore import CorruptFileError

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
    """The error's message on one line."""
    return " ".join(str(error).split()) or type(error).__name__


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


def hydra_command(command: str, config_name: str) -> Callable[[Callable[..., object]], Callable[[], object]]:
    """Make `task(cfg)` the Hydra entry point `command` over ``conf/<config_name>.yaml``.

    Hydra reports a bad override over several lines and exits 1; so the command
    line's overrides are composed first (each value of a ``--multirun`` sweep),
    and a bad one exits 2 with one line. Then Hydra's own main runs the task,
    inside :func:`user_errors`.
    """

    def decorate(task: Callable[..., object]) -> Callable[[], object]:
        hydra_main = hydra.main(config_path=str(CONF_DIR), config_name=config_name, version_base="1.3")(
            user_errors(command)(task)
        )

        @functools.wraps(task)
        def entry() -> object:
            args, unknown = get_args_parser().parse_known_args(sys.argv[1:])
            asks = args.help or args.hydra_help or args.info or args.shell_completion
            if not (unknown or asks):  # Hydra itself answers those
                user_errors(command)(check_overrides)(args.overrides, args.config_name or config_name, args.multirun)
            return hydra_main()

        return entry

    return decorate


def check_overrides(overrides: Sequence[str], config_name: str, multirun: bool) -> None:
    """Compose `overrides` as Hydra would (with ``--multirun``, each sweep value with the others at their first);
    Hydra's or the schema's error if one is bad. ``hydra.*`` overrides are Hydra's own, left to it."""
    from stewart.settings import compose  # settings imports the model, which imports this module

    parsed = [o for o in OverridesParser.create().parse_overrides(list(overrides)) if not o.is_hydra_override()]
    if not multirun:
        compose([o.input_line for o in parsed], config_name)
        return
    choices = [
        [f"{o.get_key_element()}={v}" for v in o.sweep_string_iterator()] if o.is_sweep_override() else [o.input_line]
        for o in parsed
    ]
    first = [values[0] for values in choices]
    variants = {(*first[:k], value, *first[k + 1 :]) for k, values in enumerate(choices) for value in values}
    for variant in sorted(variants) or [()]:
        compose(list(variant), config_name)
