"""``rate_gate.md``'s seeds section: how far one run of the rate estimator can be trusted, its ratios seed by seed
beside the seeds study's at each of its resolutions, at steady state and from 0.5 s."""

from __future__ import annotations

import numpy as np
import pandas as pd

from stewart.core.tables import markdown
from stewart.reporting.rate_gate_goals import generalization, goals, study_scores

SEEDS_STUDY = "rate_gate_seeds"  # more seeds beside the study's (sweeps/rate_gate_seeds.yaml)


def seed_spread(runs: pd.DataFrame, scoring: str = "steady", scores: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per resolution, rate group and family on the generalization suite at `scoring` (steady, from_0.5s): bar /
    estimator of each seed's run, and the largest over the smallest (1: the seed does not matter); `scores` the
    runs' suite tables where already read."""
    scores = study_scores(runs) if scores is None else scores
    seeds = runs.set_index("run_id")["params.seed"].astype(int)
    part = generalization(scores, scoring)
    part = part.assign(seed=part["run_id"].map(seeds))
    table = part.pivot_table(
        index=["resolution_um", "group", "family"], columns="seed", values="bar / estimator", sort=True
    )
    table.columns = [f"seed {seed}" for seed in table.columns]
    table["max / min"] = table.max(axis=1) / table.min(axis=1)
    return table.reset_index()


def spread_text(table: pd.DataFrame) -> str:
    """:func:`seed_spread`'s `table` as the report prints it, and its widest spread in a sentence."""
    widest = table.loc[table["max / min"].idxmax()]
    numbers = [c for c in table.columns if c.startswith("seed ") or c == "max / min"]
    shown = table.copy()
    shown[numbers] = shown[numbers].map(lambda v: f"{v:.2f}")
    return (
        markdown(shown) + f"\nThe widest spread: {widest['family']}, {widest['group']}, {widest['resolution_um']:g} µm,"
        f" {widest['max / min']:.2f}x between seeds.\n\n"
    )


def seed_goals(table: pd.DataFrame) -> str:
    """G2 at steady state seed by seed, from :func:`seed_spread`'s `table`: per resolution, each seed's verdict
    and, where it misses, its cell furthest below its bar."""
    lines = []
    for resolution, rows in table.groupby("resolution_um", sort=True):
        bars = goals(rows)
        verdicts = []
        for column in [c for c in table.columns if c.startswith("seed ") and rows[c].notna().all()]:  # its runs
            margin = rows[column].to_numpy() / bars
            if (margin >= 1).all():
                verdicts.append(f"{column} met")
                continue
            worst = int(np.argmin(margin))
            cell = rows.iloc[worst]
            verdicts.append(
                f"{column} NOT met ({cell['family']} {cell['group']} {cell[column]:.2f}, goal {bars[worst]:g})"
            )
        lines.append(f"- {resolution:g} µm: " + "; ".join(verdicts) + ".\n")
    return "G2 at steady state, seed by seed:\n\n" + "".join(lines)


def seeds_section(runs: pd.DataFrame, seeded: pd.DataFrame) -> str:
    """How far one run can be trusted: the seeds study's runs `seeded` beside the rate_gate study's `runs` at
    their resolutions, bar / estimator seed by seed at steady state, then from 0.5 s (what to run without the
    former)."""
    if seeded.empty:
        return f"## Seeds\n\nNo finished runs of `stewart-sweep sweeps/{SEEDS_STUDY}.yaml` in this store.\n"
    resolutions = set(seeded["params.sensor.resolution_um"].astype(float))
    base = runs[runs["params.sensor.resolution_um"].astype(float).isin(resolutions)]
    both = pd.concat([base, seeded], ignore_index=True)
    scores = study_scores(both)
    steady = seed_spread(both, "steady", scores)
    text = (
        "## Seeds\n\nSteady-state bar / estimator on the generalization families, the rate_gate study's run beside"
        f" `sweeps/{SEEDS_STUDY}.yaml`'s at the same resolution, each seed drawing the data, the noise and the"
        " gate's first weights anew; `max / min` is the widest over the narrowest (1: the seed does not"
        " matter).\n\n" + spread_text(steady) + seed_goals(steady)
    )
    warm = seed_spread(both, "from_0.5s", scores)
    if warm.empty:
        return text
    return text + "\nFrom 0.5 s, the warm-up included, the same runs:\n\n" + spread_text(warm)
