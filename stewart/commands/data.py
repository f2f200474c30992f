"""``stewart-data``: generate (or load from the cache) the dataset of a composed config, and report on it.

stewart-data data=paper data.n_trajectories=20 seed=3
stewart-data data=smoke data.export_dir=exported/
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
from omegaconf import DictConfig
from tqdm import tqdm

from stewart.commands.entry import hydra_command
from stewart.config.schemas import RunSpec
from stewart.core.channels import INPUT_NAMES, INPUT_UNITS, TARGET_NAMES, TARGET_UNITS
from stewart.data.dataset import build_dataset, write_splits
from stewart.data.spec import SPLITS


def channel_table(low: np.ndarray, high: np.ndarray) -> pd.DataFrame:
    """Min and max of the 36 channels (inputs then targets) as a table."""
    return pd.DataFrame(
        {"unit": INPUT_UNITS + TARGET_UNITS, "min": low, "max": high}, index=list(INPUT_NAMES + TARGET_NAMES)
    )


@hydra_command("stewart-data", config_name="config", spec=RunSpec)
def main(cfg: DictConfig) -> None:
    run = RunSpec.from_config(cfg)
    spec = run.data
    start = time.perf_counter()
    with tqdm(total=spec.n_trajectories, unit="traj", desc="trajectories") as bar:
        dataset = build_dataset(run.platform, run.trajectory, spec, run.seed, progress=bar.update)
    elapsed = time.perf_counter() - start
    steps = spec.n_trajectories * spec.n_steps
    counts = ", ".join(f"{name} {len(dataset.splits[name])}" for name in SPLITS)
    print(f"trajectories: {spec.n_trajectories} × {spec.n_steps} steps ({counts}); storage: {spec.storage}")
    print(f"stroke-limit acceptance: {dataset.acceptance_rate:.1%} ({int(dataset.candidates.sum())} candidates)")
    low = np.min([r[0] for r in dataset.ranges.values()], axis=0)
    high = np.max([r[1] for r in dataset.ranges.values()], axis=0)
    print(channel_table(low, high).to_string(float_format=lambda v: f"{v: .5g}"))
    print(f"time: {elapsed:.2f} s, {steps / elapsed:,.0f} steps/s (a cache hit skips generation)")
    if spec.export_dir is not None:
        for path in write_splits(dataset, spec.export_dir):
            print(f"wrote {path}")


if __name__ == "__main__":
    main()
