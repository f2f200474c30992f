"""The Hydra entry point of a command: a bad override exits 2 with one line, as every command's user errors do.

Hydra reports a bad override over several lines and exits 1. So :func:`hydra_command` reads the
command line's overrides first, composes them (each value of a ``--multirun`` sweep), checks each against the
command's spec, and exits 2 with one line if one is bad; then Hydra's own ``main`` runs the task, inside
:func:`~stewart.core.errors.user_errors`. A command imports the store (MLflow) inside its task, and its work's
layers (torch, Lightning, the trainer) after what it can check without them (the runs and files it names), so
that the check, which needs only the configs, answers a mistake before those slow imports.
"""

from __future__ import annotations

import argparse
import functools
import gc
import sys
from collections.abc import Callable, Sequence

import hydra

from stewart.config.compose import check_overrides, has_hydra_overrides
from stewart.core.errors import Stopped, user_errors
from stewart.core.paths import CONF_DIR
from stewart.core.spec import Spec

# Hydra answers these itself, without composing the task's config.
HYDRA_ANSWERS = ("help", "hydra_help", "version", "info", "shell_completion")


def hydra_arguments(argv: Sequence[str]) -> tuple[argparse.Namespace, list[str]]:
    """Hydra's command line (``--help`` prints it): its options and overrides, and what this parser does not
    know. Hydra keeps its own parser private, so its flags are restated here; anything unknown is left to it."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("overrides", nargs="*")
    for flags in (("--help", "-h"), ("--hydra-help",), ("--version",), ("--resolve",), ("--run", "-r")):
        parser.add_argument(*flags, action="store_true")
    parser.add_argument("--multirun", "-m", action="store_true")
    parser.add_argument("--shell-completion", "-sc", action="store_true")
    for flags in (("--cfg", "-c"), ("--package", "-p"), ("--config-path", "-cp"), ("--config-dir", "-cd")):
        parser.add_argument(*flags)
    parser.add_argument("--config-name", "-cn")
    parser.add_argument("--experimental-rerun")
    parser.add_argument("--info", "-i", nargs="?", const="all")
    return parser.parse_known_intermixed_args(list(argv))


def hydra_command(
    command: str,
    config_name: str,
    spec: type[Spec] | None = None,
    on_stop: Callable[[Stopped], str] | None = None,
    app: bool = True,
) -> Callable[[Callable[..., object]], Callable[[], object]]:
    """Make `task(cfg)` the Hydra entry point `command` over ``conf/<config_name>.yaml``, whose composed configs
    are checked against `spec` first; stopped, it says `on_stop` (:func:`~stewart.core.errors.user_errors`).

    With `app` False, a plain run (overrides alone: no Hydra option, ``hydra.*`` override or ``--multirun``) calls
    `task` on the config the check composed, without Hydra's app around it, which composes twice more and sets up
    its logging and output folder: time that a quick command (``stewart-fk``) has no use for. Any Hydra option
    still goes through Hydra's ``main``. Such a command also moves what it has loaded, and at its end what it
    made, out of the cycle collector's sight (``gc.freeze``): modules and configs live until the process ends,
    and walking them again, as each full collection does, is much of a short command's time.
    """

    def decorate(task: Callable[..., object]) -> Callable[[], object]:
        run = user_errors(command, on_stop)(task)
        # a stop outside the task (a parallel launcher's process, waiting on its jobs) ends on one line too
        hydra_main = user_errors(command)(
            hydra.main(config_path=str(CONF_DIR), config_name=config_name, version_base="1.3")(run)
        )

        @functools.wraps(task)
        def entry() -> object:
            if not app:
                gc.freeze()
            args, unknown = hydra_arguments(sys.argv[1:])
            options = [name for name, value in vars(args).items() if name != "overrides" and value]
            if unknown or any(name in HYDRA_ANSWERS for name in options):
                return hydra_main()
            check = None if spec is None else spec.from_config
            cfg = user_errors(command)(check_overrides)(
                args.overrides, args.config_name or config_name, args.multirun, check
            )
            if app or options or has_hydra_overrides(args.overrides):
                return hydra_main()
            done = run(cfg)
            gc.freeze()  # the interpreter's exit need not walk the run's objects either
            return done

        return entry

    return decorate
