"""``rate_gate.md``: the rate estimator after NR whose gate remembers (docs/evaluation.md, "Where learning
pays"), from the rate_gate study: goal G2 at steady state and from 0.5 s at every resolution against the
tuned per family (the per-family oracle beside it), motion beyond the families, the estimator's step beside
NR's, ``stewart-fk``'s wall time on a 1,000-row log, training time, and what the study has not yet run."""

from __future__ import annotations

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import mlflow
import numpy as np
import pandas as pd

from stewart.config.compose import compose
from stewart.core._jit.rate_gate import STATISTICS
from stewart.core.atomic import staged
from stewart.core.channels import RATE
from stewart.core.kinematics import PlatformSpec
from stewart.core.metrics import EvalSpec
from stewart.core.plots import save_figure
from stewart.core.rate_gate import RateGate
from stewart.core.sensors import HEADLINE_RESOLUTION_UM
from stewart.core.tables import markdown
from stewart.reporting.common import minutes, write_markdown
from stewart.reporting.rate_gate_cost import FK_ROWS, FK_SECONDS, fk_wall_seconds, step_cost
from stewart.reporting.rate_gate_curve import CURVE_STUDY
from stewart.reporting.rate_gate_curve import FILE as CURVE_FILE
from stewart.reporting.rate_gate_g3 import G3_SEEDS_STUDY, RECURRENT_STUDIES, g3_section, g3_seeds_section
from stewart.reporting.rate_gate_goals import (
    DESIGN_ACCELERATION,
    NEVER_WORSE,
    STUDY,
    g2_table,
    generalization,
    goals,
    never_worse_goal,
    study_scores,
)
from stewart.reporting.rate_gate_sealed import sealed_section
from stewart.reporting.rate_gate_seeds import SEEDS_STUDY, seeds_section
from stewart.solvers.bar import bar_words
from stewart.solvers.learned_filter import FILTER_ARTIFACT
from stewart.solvers.rate_scores import ORACLE_WINDOW, STEADY_FROM_S, bank_scores, encoder_suite, suite_spec
from stewart.tracking.queries import study_runs

STRETCH = 1.5  # the stretch goal: within this factor of the per-family oracle
TRAINING_MINUTES = 30.0
CURVE_SECTION = (  # the curve is its own report: its study is the longest, rebuilt apart from the rest
    f"## Learning curve\n\nIn [`{CURVE_FILE}`]({CURVE_FILE}) (`stewart-report rate-gate-curve`, from"
    f" `sweeps/{CURVE_STUDY}.yaml` and this study's 10 µm run).\n"
)


def stretch_text(scores: pd.DataFrame) -> str:
    """The stretch goal at steady state: the estimator's RMSE within STRETCH of the oracle's on every family."""
    part = generalization(scores, "steady")
    factor = part["estimator rmse"] / part["oracle rmse"]
    worst = part.loc[factor.idxmax()]
    verdict = "met" if (factor <= STRETCH).all() else "NOT met"
    return (
        f"Stretch, within {STRETCH:g}x of the per-family oracle on every family, group and resolution: {verdict}"
        f" (the furthest: {worst['family']}, {worst['group']}, {worst['resolution_um']:g} µm, at"
        f" {factor.max():.2f}x the oracle's RMSE).\n"
    )


def beyond_table(scores: pd.DataFrame, suite: str = "design") -> tuple[pd.DataFrame, str]:
    """Motion beyond the families (the design or the sealed suite) at steady state: the velocity and acceleration
    ratios per family and resolution, the oracle's beside each (a FIR fitted on that very family: the linear
    ceiling), their goals, and the verdict."""
    groups = ("velocity", "acceleration")
    part = scores[(scores["suite"] == suite) & (scores["scoring"] == "steady") & scores["group"].isin(groups)]
    table = part.pivot(index=["family", "group"], columns="resolution_um", values="bar / estimator")
    oracle = part.pivot(index=["family", "group"], columns="resolution_um", values="bar / oracle")
    bars = pd.Series([never_worse_goal(f, g, "steady") for f, g in table.index], index=table.index)
    met = table.ge(bars, axis=0).all().all()
    shown = table.map(lambda v: f"{v:.2f}") + oracle.map(lambda v: f" (oracle {v:.2f})")
    shown.insert(0, "goal", bars.map(lambda b: f"≥ {b:g}"))
    shown.columns = [str(c) if c == "goal" else f"{c:g} µm" for c in shown.columns]
    sine_like = ", ".join(f"{f} {b:g}x" for f, b in DESIGN_ACCELERATION.items())
    verdict = (
        f"Never worse on the {suite} suite (velocity and acceleration ≥ {NEVER_WORSE['steady']:g}x the strongest"
        f" bar tuned for each family{'; acceleration ' + sine_like if suite == 'design' else ''}):"
        f" {'met' if met else 'NOT met'}.\n"
    )
    return shown.reset_index(), verdict


def plot_ratios(scores: pd.DataFrame, path: Path) -> None:
    """Acceleration, steady state: bar / estimator and bar / oracle per family, a panel a resolution."""
    part = scores[(scores["scoring"] == "steady") & (scores["group"] == "acceleration")]
    resolutions = sorted(part["resolution_um"].unique())
    fig, axes = plt.subplots(1, len(resolutions), figsize=(6 * len(resolutions), 4.5), squeeze=False)
    for ax, resolution in zip(axes[0], resolutions, strict=True):
        mine = part[part["resolution_um"] == resolution]
        x = np.arange(len(mine))
        ax.bar(x - 0.2, mine["bar / estimator"], 0.4, label="rate estimator")
        ax.bar(x + 0.2, mine["bar / oracle"], 0.4, label="per-family FIR oracle", alpha=0.6)
        ax.axhline(1.0, color="grey", linestyle="--", linewidth=1)
        ax.set_xticks(x, mine["family"], rotation=60, ha="right", fontsize=8)
        ax.set(
            yscale="log",
            ylabel="NR + the strongest bar, RMSE / RMSE",
            title=f"acceleration, steady state, {resolution:g} µm",
        )
        ax.legend(fontsize=8)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def memory_words(estimator: RateGate) -> str:
    """What the memory averages, statistic by statistic, with its time constants: "its squared acceleration
    (1, 5, 20 s) and of its squared one-step residual (2, 8 s)"."""
    gathered = [s for s in STATISTICS if s.name in estimator.taus]
    return " and of ".join(f"{s.what} ({', '.join(f'{t:g}' for t in estimator.taus[s.name])} s)" for s in gathered)


def correction_sentence(estimator: RateGate, steps: int) -> str:
    """The estimator's nonlinear correction, in a sentence, or that it has none; `steps` it trained for on its own
    once the gate was (0: with the gate, in the same fit, as runs before ``model.correction_steps`` did)."""
    window = estimator.correction_window
    if not window:
        return "It has no nonlinear correction (`model.correction_window=0`)."
    hidden = estimator.gate["c_b1"].shape[0]
    trained = f"trained on its own for {steps:,} Adam steps once the gate was" if steps else "trained with the gate"
    return (
        f"On top, per DOF, a nonlinear correction: two SiLU layers of {hidden} units over the offsets of the last"
        f" {window} poses from the newest and the gated rate and acceleration, adding to both from the {window}th"
        f" pose on, {trained}."
    )


def estimator_section(estimator: RateGate, correction_steps: int) -> str:
    """What the estimator is and how it is scored."""
    members = ", ".join(estimator.members)
    return (
        "## The estimator\n\n"
        f"A bank of {len(estimator.members)} least-squares FIRs over NR's poses ({members}: family/window in"
        f" samples at {estimator.dt:g} s), each member's exponentially weighted memory of {memory_words(estimator)},"
        " and a gate over that memory that weighs the"
        f" members per DOF every {estimator.gate_every} steps (`stewart/core/rate_gate.py`). "
        + correction_sentence(estimator, correction_steps)
        + " One estimator a resolution, trained by `stewart-sweep sweeps/rate_gate.yaml` and shipped by"
        " `stewart-ship` into `stewart/deploy/estimators/`, which `stewart-fk` uses by default.\n\n"
        "Scored on the generalization suite's families (and the design suite's) through the encoder of the run's"
        f" resolution, NR from the true first pose, against the strongest classical bar: the best of {bar_words()},"
        " each tuned per family, rate group and scoring on its validation trajectories (`stewart/solvers/bar.py`);"
        " the oracle a"
        f" least-squares FIR of {ORACLE_WINDOW} samples fitted per family. Steady state is from"
        f" {STEADY_FROM_S:g} s on. Ratios are the bar's RMSE over the estimator's (pooled over x, y, z, or roll,"
        " pitch, yaw): above 1 the estimator wins. The csv keeps each part's RMSE and the filter it chose.\n"
    )


def goal_sections(scores: pd.DataFrame) -> list[str]:
    """G2 at steady state and from 0.5 s, the ratios' figure, and beyond the families."""
    g2 = {scoring: g2_table(scores, scoring) for scoring in ("steady", "from_0.5s")}
    beyond, beyond_verdict = beyond_table(scores)
    return [
        f"## Goal G2 at steady state (from {STEADY_FROM_S:g} s on), the headline\n\n"
        + markdown(g2["steady"])
        + f"\nG2 at steady state is {'met' if (g2['steady']['G2'] == 'met').all() else 'NOT met'}. "
        + stretch_text(scores),
        "## Goal G2 from 0.5 s, the warm-up included\n\n"
        + markdown(g2["from_0.5s"])
        + f"\nG2 from 0.5 s is {'met' if (g2['from_0.5s']['G2'] == 'met').all() else 'NOT met'}.\n",
        "## Acceleration against the oracle\n\n![ratios](rate_gate_ratios.png)\n",
        "## The design suite (conf/suite/design.yaml), steady state\n\n" + markdown(beyond) + "\n" + beyond_verdict,
    ]


def cost_section(run_id: str, estimator: RateGate) -> str:
    """The estimator's step beside NR's, and stewart-fk's wall time, measured now."""
    cost = step_cost(estimator, PlatformSpec.from_config(estimator.meta["platform"]))
    with tempfile.TemporaryDirectory() as folder:
        wall = fk_wall_seconds(Path(folder))
    um = f"{HEADLINE_RESOLUTION_UM:g} µm"
    return (
        "## Cost\n\n"
        f"One step of the estimator of run {run_id} and NR's step, measured one after the other when this"
        f" report was written, over the generalization suite's first sine trajectory through its {um} encoder.\n\n"
        + markdown(cost.round(2))
        + f"\nCost goal, the step no dearer than NR's: {'met' if cost['/ NR'].iloc[1] <= 1.0 else 'NOT met'}"
        f" ({cost['/ NR'].iloc[1]:.2f}x NR's median).\n\n"
        f"`stewart-fk input=<{FK_ROWS}-row {um} log> out=…` with no model, in a fresh interpreter, imports"
        f" included: {wall:.2f} s wall (median of 3); goal ≤ {FK_SECONDS:g} s:"
        f" {'met' if wall <= FK_SECONDS else 'NOT met'}.\n"
    )


def training_section(runs: pd.DataFrame) -> str:
    """Each run's data, epochs and minutes against the training-time goal."""
    training = pd.DataFrame(
        {
            "resolution_um": runs["params.sensor.resolution_um"].astype(float),
            "run": runs["run_id"],
            "trajectories": runs["params.data.n_trajectories"],
            "epochs": runs["params.trainer.max_epochs"],
            "minutes": [minutes(run) for _, run in runs.iterrows()],
        }
    )
    slowest = training["minutes"].max()
    return (
        "## Training\n\n"
        + markdown(training.round(1))
        + f"\nTraining-time goal, ≤ {TRAINING_MINUTES:g} min on 2 cores each (data, fit, gate and suite scores"
        f" included): {'met' if slowest <= TRAINING_MINUTES else 'NOT met'} (the slowest {slowest:.1f} min).\n"
    )


def rate_gate_sections(staging: Path) -> tuple[list[str], pd.DataFrame]:
    """The report's sections and figure (into `staging`), and the study's runs; LookupError without any."""
    runs = study_runs(STUDY)
    if runs.empty:
        raise LookupError(
            f"no finished runs of study {STUDY} in {mlflow.get_tracking_uri()}: run `stewart-sweep sweeps/{STUDY}.yaml`"
        )
    scores = study_scores(runs)
    seeded = study_runs(SEEDS_STUDY)
    recurrent = {study: study_runs(study) for study in RECURRENT_STUDIES}
    recurrent_seeded = study_runs(G3_SEEDS_STUDY)
    scores.to_csv(staging / "rate_gate.csv", index=False, float_format="%.6g")
    plot_ratios(scores, staging / "rate_gate_ratios.png")
    headline = runs[runs["params.sensor.resolution_um"].astype(float) == HEADLINE_RESOLUTION_UM]
    chosen = headline.iloc[-1] if not headline.empty else runs.iloc[-1]
    artifact = mlflow.artifacts.download_artifacts(run_id=chosen.run_id, artifact_path=FILTER_ARTIFACT)
    estimator = RateGate.read(Path(artifact))
    logged = chosen.get("params.model.correction_steps")  # a string; absent (None, NaN) in a run that predates it
    best = best_members(runs, scores)
    sections = [
        estimator_section(estimator, int(logged) if isinstance(logged, str) else 0),
        *goal_sections(scores),
        cost_section(chosen.run_id, estimator),
        training_section(runs),
        members_section(best),
        warm_up_section(best),
        CURVE_SECTION,
        g3_section(scores, recurrent)
        + "\n"
        + g3_seeds_section(pd.concat([runs, seeded]), pd.concat([*recurrent.values(), recurrent_seeded])),
        seeds_section(runs, seeded),
        sealed_section(pd.concat([runs, seeded], ignore_index=True)),
    ]
    return sections, pd.concat([runs, *recurrent.values(), recurrent_seeded, seeded], ignore_index=True)


def scored_trajectories(run: pd.Series) -> int | None:
    """The trajectories of each suite part run `run` was scored on (``eval.suite_trajectories``; None: all)."""
    logged = run.get("params.eval.suite_trajectories")  # absent (NaN) in a run that predates the key
    return int(logged) if isinstance(logged, str) and logged != "None" else None


def best_members(runs: pd.DataFrame, scores: pd.DataFrame) -> pd.DataFrame:
    """Per run and generalization family and rate group, bar / estimator beside bar / the bank's best on the same
    trajectories (:func:`stewart.solvers.rate_scores.bank_scores`): at steady state its best member alone, and
    which member that is; from 0.5 s its best member at each warm-up stage."""
    frames = []
    for _, run in runs.iterrows():
        estimator = RateGate.read(
            Path(mlflow.artifacts.download_artifacts(run_id=run.run_id, artifact_path=FILTER_ARTIFACT))
        )
        platform = PlatformSpec.from_config(estimator.meta["platform"])
        step = float(run["params.sensor.resolution_um"])
        suite, sensor = encoder_suite(suite_spec("generalization", scored_trajectories(run)), step)
        protocol = compose([f"eval.warmup_rates_s={run['params.eval.warmup_rates_s']}"]).eval
        warm = EvalSpec.from_config(protocol).first_step(RATE.start, estimator.dt)
        mine = scores[(scores["suite"] == "generalization") & (scores["run_id"] == run.run_id)]
        for family in suite.families:
            bank = bank_scores(platform, estimator, suite, family, sensor, warm)
            best = bank.loc[bank.groupby(["scoring", "group"])["member rmse"].idxmin()]
            rows = best.merge(mine[mine["family"] == family], on=["scoring", "group"])
            rows["bar / member"] = rows["bar rmse"] / rows["member rmse"]
            frames.append(rows)
    return pd.concat(frames, ignore_index=True)


def members_section(best: pd.DataFrame) -> str:
    """How much of its bank the gate uses at steady state: `best` (:func:`best_members`) as a table, a row a
    resolution and rate group."""
    best = best[best["scoring"] == "steady"].copy()
    best["cell"] = [
        f"{row['bar / estimator']:.2f} ({row['bar / member']:.2f}, {row['member']})" for _, row in best.iterrows()
    ]
    table = best.pivot(index=["resolution_um", "group"], columns="family", values="cell").reset_index()
    beaten = best[best["bar / member"] > best["bar / estimator"]]
    worst = beaten.loc[(beaten["bar / member"] / beaten["bar / estimator"]).idxmax()] if len(beaten) else None
    summary = (
        "The gate beats its best member alone on every family, group and resolution.\n"
        if worst is None
        else f"The best member alone beats the gate in {len(beaten)} of {len(best)} cells; furthest on"
        f" {worst['family']}, {worst['group']}, {worst['resolution_um']:g} µm: {worst['bar / member']:.2f}"
        f" ({worst['member']}) against the gate's {worst['bar / estimator']:.2f}.\n"
    )
    return (
        "## The gate against its own members\n\nSteady-state bar / estimator on each generalization family, and in"
        " brackets bar / the bank's best member alone on the same trajectories, with its name: the member chosen"
        " knowing the family and the very trajectories scored, so a bar the gate, which knows neither, need not"
        " reach; where it is far above the gate, the gate is not choosing what its bank holds.\n\n"
        + markdown(table)
        + "\n"
        + summary
    )


def warm_up_section(best: pd.DataFrame) -> str:
    """Where G2 from 0.5 s is lost, from `best` (:func:`best_members`): the estimator beside the bank's best
    member at each warm-up stage, a row a resolution and rate group, and the cells where even that misses G2."""
    best = best[best["scoring"] == "from_0.5s"].copy()
    best["goal"] = goals(best)
    best["cell"] = [f"{row['bar / estimator']:.2f} ({row['bar / member']:.2f})" for _, row in best.iterrows()]
    table = best.pivot(index=["resolution_um", "group"], columns="family", values="cell").reset_index()
    missed = best[best["bar / estimator"] < best["goal"]]
    bank_bound = missed[missed["bar / member"] < missed["goal"]]
    gate_short = missed[missed["bar / member"] >= missed["goal"]]
    lines = [
        f"Of the {len(missed)} cells where the estimator misses G2 from 0.5 s: in {len(bank_bound)} the bank's best"
        " by stage misses it too, so no gate over this bank meets it there (what is missing is in the bank: a"
        f" better estimate from the first seconds' few poses); in {len(gate_short)} the bank holds what G2 asks and"
        " the gate does not choose it."
    ]
    if len(gate_short):
        worst = gate_short.loc[(gate_short["bar / member"] / gate_short["bar / estimator"]).idxmax()]
        lines.append(
            f" The furthest: {worst['family']}, {worst['group']}, {worst['resolution_um']:g} µm, the gate's"
            f" {worst['bar / estimator']:.2f} against its bank's {worst['bar / member']:.2f}."
        )
    return (
        "## Where the warm-up loses G2\n\nFrom 0.5 s, bar / estimator on each generalization family, and in brackets"
        " bar / the bank's best at each stage of the warm-up: between one member's window filling and the next's, the"
        " ready member with the least error there, chosen knowing the family and the very trajectories scored"
        " (`bank_scores` in `stewart/solvers/rate_scores.py`).\n\n" + markdown(table) + "\n" + "".join(lines) + "\n"
    )


def build_rate_gate_report(out: Path) -> Path:
    """Write rate_gate.md, rate_gate.csv and its figure into `out`; returns the Markdown path."""
    with staged(out) as staging:
        sections, runs = rate_gate_sections(staging)
        write_markdown(
            staging / "rate_gate.md",
            "Memory where it pays: the rate estimator after NR whose gate remembers, from MLflow",
            sections,
            runs,
            trained_at_commits=", ".join(sorted({str(c) for c in runs["tags.git_commit"]})),
            tracking_uri=mlflow.get_tracking_uri(),
        )
    return out / "rate_gate.md"
