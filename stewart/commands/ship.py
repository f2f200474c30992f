"""``stewart-ship``: each finished run of a rate_gate study, its estimator copied into the package with its
provenance, the file ``stewart-fk`` then uses by default for that encoder resolution (a step of ``make reports``);
with ``--classical``, the classical fallback's table for every other step instead (:mod:`stewart.deploy.classical`);
with ``--guard``, the guard of each estimator already shipped calibrated afresh, in place
(:mod:`stewart.core.rate_guard`).

    stewart-ship [--study rate_gate] [--out stewart/deploy/estimators] [--tracking-uri sqlite:///…]
    stewart-ship --classical [--out stewart/deploy/estimators] [--trajectories N] [--steps 0.5 1 …]
    stewart-ship --guard [--out stewart/deploy/estimators]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from stewart.core.errors import user_errors


@user_errors("stewart-ship")
def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="stewart-ship", description=__doc__.splitlines()[0])
    parser.add_argument("--study", default="rate_gate", help="the rate_gate study whose runs to ship")
    parser.add_argument("--out", type=Path, help="the folder (default: the package's stewart/deploy/estimators)")
    parser.add_argument("--tracking-uri", help="MLflow store (default: the composed logger config's)")
    parser.add_argument("--classical", action="store_true", help="the classical fallback's table, no study's runs")
    parser.add_argument("--trajectories", type=int, help="--classical: validation trajectories a family (default all)")
    parser.add_argument("--steps", type=float, nargs="+", help="--classical: the encoder steps, µm (default the grid)")
    parser.add_argument("--guard", action="store_true", help="the shipped estimators' guards, calibrated in place")
    args = parser.parse_args(argv)
    if args.classical and args.guard:
        raise ValueError("--classical and --guard are two jobs: run them one after the other")
    if args.classical:
        ship_classical(args.out, args.trajectories, args.steps)
        return
    if args.guard:
        ship_guards(args.out)
        return
    # the store and the estimators load here, once the arguments are read
    import mlflow

    from stewart.config.compose import compose
    from stewart.deploy.ship import ship
    from stewart.deploy.shipped import ESTIMATORS
    from stewart.tracking.spec import LoggerSpec

    mlflow.set_tracking_uri(args.tracking_uri or LoggerSpec.from_config(compose().logger).uri)
    for path in ship(args.study, args.out or ESTIMATORS):
        print(f"shipped {path} ({path.stat().st_size / 1024:.0f} KiB)")


def ship_classical(folder: Path | None, trajectories: int | None, steps: list[float] | None) -> None:
    """The classical fallback's table into `folder` (default the package's estimators), tuned on `trajectories`
    of each family at each of `steps` (default :data:`stewart.deploy.classical.STEPS_UM`)."""
    from stewart.config.compose import compose
    from stewart.config.schemas import RunSpec
    from stewart.deploy.classical import CLASSICAL, STEPS_UM, write_classical
    from stewart.deploy.ship import build_classical

    if trajectories is not None and trajectories < 1:
        raise ValueError(f"--trajectories must be at least 1, got {trajectories}")
    if steps is not None and min(steps) <= 0:
        raise ValueError(f"--steps must be positive (µm), got {min(steps):g}")
    spec = RunSpec.from_config(compose(["sensor=encoder"]))
    table = build_classical(spec, tuple(steps or STEPS_UM), trajectories)
    path = write_classical(table, folder / CLASSICAL.name if folder else CLASSICAL)
    steps_um = [entry["step_um"] for entry in table["steps"]]
    print(f"shipped {path}: {len(steps_um)} steps, {min(steps_um):g}–{max(steps_um):g} µm")


def ship_guards(folder: Path | None) -> None:
    """Each estimator shipped in `folder` (default the package's estimators) with its guard calibrated afresh."""
    from stewart.config.compose import compose
    from stewart.config.schemas import RunSpec
    from stewart.core import channels
    from stewart.deploy.ship import guard_shipped
    from stewart.deploy.shipped import ESTIMATORS

    spec = RunSpec.from_config(compose(["sensor=encoder"]))
    for path in guard_shipped(folder or ESTIMATORS, spec.eval.first_step(channels.RATE.start, spec.data.dt)):
        print(f"guarded {path}: its guard calibrated, its check scores recomputed")


if __name__ == "__main__":
    main()
