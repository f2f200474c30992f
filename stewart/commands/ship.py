"""``stewart-ship``: each finished run of a rate_gate study, its estimator copied into the package with its
provenance, the file ``stewart-fk`` then uses by default for that encoder resolution (a step of ``make reports``).

    stewart-ship [--study rate_gate] [--out stewart/deploy/estimators] [--tracking-uri sqlite:///…]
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
    args = parser.parse_args(argv)
    # the store and the estimators load here, once the arguments are read
    import mlflow

    from stewart.config.compose import compose
    from stewart.deploy.ship import ship
    from stewart.deploy.shipped import ESTIMATORS
    from stewart.tracking.spec import LoggerSpec

    mlflow.set_tracking_uri(args.tracking_uri or LoggerSpec.from_config(compose().logger).uri)
    for path in ship(args.study, args.out or ESTIMATORS):
        print(f"shipped {path} ({path.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
