"""``rate_gate.md``'s goal G3, is learned memory worth it: each recurrent gate's study against the fixed-memory
gate per family and rate group, and, where ``sweeps/rate_gate_gru_seeds.yaml`` has run, both recurrent gates
seed by seed against the fixed-memory gate of the same seed."""

from __future__ import annotations

import pandas as pd

from stewart.core.tables import markdown
from stewart.model.specs import LEGACY_MODEL
from stewart.reporting.rate_gate_goals import study_scores

RECURRENT_STUDIES = {  # G3's recurrent gates (sweeps/<study>.yaml) -> what their GRU reads
    "rate_gate_gru": "its fixed memory one gate step long, so all it remembers it learned",
    "rate_gate_gru_fixed": "the MLP gate's fixed memory, so what it learns adds to that",
}
G3_SEEDS_STUDY = "rate_gate_gru_seeds"  # both recurrent gates at more seeds (sweeps/rate_gate_gru_seeds.yaml)
SCORINGS = ("steady", "from_0.5s")


def g3_table(fixed: pd.DataFrame, recurrent: pd.DataFrame, scoring: str) -> pd.DataFrame:
    """Per suite and family: the fixed-memory gate's RMSE over the recurrent gate's per rate group (above 1
    the recurrent gate wins), at one resolution and `scoring`."""
    keys = ["suite", "family", "group"]
    pick = lambda t: t[t["scoring"] == scoring].set_index(keys)["estimator rmse"]  # noqa: E731
    ratio = (pick(fixed) / pick(recurrent)).dropna().rename("ratio").reset_index()
    return ratio.pivot_table(index=["suite", "family"], columns="group", values="ratio").reset_index()


def g3_section(scores: pd.DataFrame, recurrent_runs: dict[str, pd.DataFrame]) -> str:
    """G3: each recurrent gate's run (RECURRENT_STUDIES: study -> its runs) against the fixed-memory gate's at
    the same resolution."""
    parts = []
    for study, runs in recurrent_runs.items():
        if runs.empty:
            parts.append(f"### `{study}`\n\nNo finished runs of `stewart-sweep sweeps/{study}.yaml` in this store.\n")
            continue
        recurrent = study_scores(runs)
        resolution = float(recurrent["resolution_um"].iloc[0])
        fixed = scores[scores["resolution_um"] == resolution]
        parts.append(
            f"### `{study}`\n\nThe GRU over {RECURRENT_STUDIES[study]} (run {runs.iloc[-1].run_id},"
            f" `sweeps/{study}.yaml`), against the fixed-memory gate above at {resolution:g} µm.\n"
        )
        for scoring in SCORINGS:
            table = g3_table(fixed, recurrent, scoring).set_index(["suite", "family"])
            numbers = table.loc["generalization"]
            verdict = "met" if (numbers >= 1.0).all().all() else "NOT met"
            name, spread = scoring.replace("_", " "), f"worst {numbers.min().min():.2f}, best {numbers.max().max():.2f}"
            parts.append(
                f"#### {name}\n\n"
                + markdown(table.map(lambda v: f"{v:.2f}").reset_index())
                + f"\nG3 for `{study}` on the generalization families, {name}: {verdict} ({spread}).\n"
            )
    return (
        "## Goal G3: is learned memory worth it?\n\n"
        "Each recurrent gate has the same bank, data, epochs, optimiser steps and schedule as the fixed-memory gate,"
        " and a GRU per DOF in the MLP's place. Each cell is the fixed-memory gate's RMSE over the recurrent gate's:"
        " at least 1 on every family is the goal. The pose LSTM on NR's raw poses, the old G3, is"
        " `reports/nr_filter.md`'s negative result, trained on fewer optimiser steps than these gates.\n\n"
        + "\n".join(parts)
    )


def _keyed(runs: pd.DataFrame) -> pd.DataFrame:
    """`runs` with the seed, resolution (µm) and recurrent memory each was trained with (a run that predates
    the memory's key had LEGACY_MODEL's)."""
    memory = runs.reindex(columns=["params.model.memory"])["params.model.memory"].astype(object)
    return runs.assign(
        seed=runs["params.seed"].astype(int),
        resolution_um=runs["params.sensor.resolution_um"].astype(float),
        memory=memory.fillna(LEGACY_MODEL["memory"]),
    )


def g3_seeds(fixed_runs: pd.DataFrame, recurrent_runs: pd.DataFrame) -> pd.DataFrame:
    """One row a recurrent run of `recurrent_runs` that has a fixed-memory run of its seed and resolution among
    `fixed_runs`: its memory, seed and resolution, both runs, and at each scoring the worst and best of the
    fixed-memory gate's RMSE over its own across the generalization families and rate groups."""
    if fixed_runs.empty or recurrent_runs.empty:
        return pd.DataFrame()
    fixed, recurrent = _keyed(fixed_runs), _keyed(recurrent_runs)
    pairs = recurrent.merge(
        fixed[["seed", "resolution_um", "run_id"]], on=["seed", "resolution_um"], suffixes=("", "_fixed")
    )
    if pairs.empty:
        return pd.DataFrame()
    paired = set(pairs["run_id"]) | set(pairs["run_id_fixed"])
    both = pd.concat([fixed, recurrent], ignore_index=True)
    scores = study_scores(both[both["run_id"].isin(paired)].drop_duplicates("run_id"))
    by_run = dict(tuple(scores.groupby("run_id")))
    rows = []
    for _, pair in pairs.sort_values(["memory", "resolution_um", "seed"]).iterrows():
        row = {
            "memory": pair["memory"],
            "resolution_um": pair["resolution_um"],
            "seed": pair["seed"],
            "recurrent run": pair["run_id"],
            "fixed run": pair["run_id_fixed"],
        }
        for scoring in SCORINGS:
            table = g3_table(by_run[pair["run_id_fixed"]], by_run[pair["run_id"]], scoring)
            numbers = table[table["suite"] == "generalization"].drop(columns=["suite", "family"])
            name = scoring.replace("_", " ")
            row[f"{name} worst"], row[f"{name} best"] = numbers.min().min(), numbers.max().max()
        rows.append(row)
    return pd.DataFrame(rows)


def g3_seeds_section(fixed_runs: pd.DataFrame, recurrent_runs: pd.DataFrame) -> str:
    """G3 seed by seed (:func:`g3_seeds`) and, per memory, at how many seeds it is met at steady state; what to
    run where the store has no recurrent gate beyond seed 0."""
    table = g3_seeds(fixed_runs, recurrent_runs)
    heading = "### Seed by seed\n\n"
    if table.empty or table["seed"].nunique() < 2:
        return heading + f"No finished runs of `stewart-sweep sweeps/{G3_SEEDS_STUDY}.yaml` in this store.\n"
    met = table["steady worst"] >= 1.0
    verdicts = "; ".join(
        f"memory={memory}: met at {int(met[rows.index].sum())} of {len(rows)} seeds"
        f" (worst {rows['steady worst'].min():.2f})"
        for memory, rows in table.groupby("memory", sort=True)
    )
    shown = table.copy()
    numbers = [c for c in shown.columns if c.endswith((" worst", " best"))]
    shown[numbers] = shown[numbers].map(lambda v: f"{v:.2f}")
    return (
        heading + "Each recurrent gate against the fixed-memory gate of its own seed (the data, the noise and both"
        f" gates' first weights drawn anew; seeds beyond 0 from `sweeps/{G3_SEEDS_STUDY}.yaml` and"
        " `sweeps/rate_gate_seeds.yaml`): the worst and best of the fixed-memory gate's RMSE over the recurrent"
        " gate's across the generalization families and rate groups (memory=step: the GRU over one gate step's"
        " memory; fixed: over the MLP gate's).\n\n"
        + markdown(shown)
        + f"\nG3 at steady state, seed by seed: {verdicts}.\n"
    )
