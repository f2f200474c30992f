"""Goals G2 and G3 as first set in the generalization report: the encoder networks' rates against NR + a tuned
causal filter. The learned causal filter after NR has its own, raised G2 and reframed G3
(:mod:`stewart.reporting.nr_filter`)."""

from __future__ import annotations

import math

import pandas as pd

from stewart.core.tables import markdown
from stewart.data.suite import SuiteSpec
from stewart.reporting.scores import SENSOR_PRESETS, encoder_sensors, pooled, sensor_columns

# G2: the best learned rate estimator at least 2x better than NR + filter on the training process, no worse
# on the other families, with a pose within 1.5x of NR's. G3: the lengths-only LSTM the best at 10 µm.
FILTER_GOAL, POSE_GOAL, G3_SENSOR = 2.0, 1.5, "encoder_10um"


def learned_rate_columns(runs: dict[str, pd.Series]) -> dict[str, tuple[pd.Series, str]]:
    """The sensor section's estimators whose rates are learned (through an encoder): each model and each hybrid."""
    return {
        label: (run, estimator)
        for label, (run, estimator) in sensor_columns(runs).items()
        if estimator in ("model", "hybrid")
    }


def sensor_goal_table(runs: dict[str, pd.Series], suite: SuiteSpec, home: str = "sine") -> pd.DataFrame:
    """G2, per encoder resolution and rate quantity: the best learned estimator on the training process `home`
    (RMSE after the warm-up), NR + filter / it there (goal ≥ 2), its worst RMSE / NR + filter's on the other
    families (goal ≤ 1), and its worst pose RMSE / NR's, position or attitude (goal ≤ 1.5). A model and its
    hybrid share their rates: the better pose breaks the tie."""
    columns, learned = sensor_columns(runs), learned_rate_columns(runs)
    filtered, newton = columns["NR + filter"], columns["Newton-Raphson"]
    others = [f for f in suite.families if f != home]
    rows = []
    for sensor, resolution in encoder_sensors(suite):

        def score(column: tuple[pd.Series, str], family: str, quantity: str, at: str = sensor) -> float:
            return pooled(column[0], column[1], family, quantity, at, "rmse_after_warmup")

        def pose(column: tuple[pd.Series, str], at: str = sensor) -> float:
            return max(score(column, home, q, at) / score(newton, home, q, at) for q in ("position", "attitude"))

        for quantity in ("velocity", "acceleration"):
            label = min(learned, key=lambda name, q=quantity: (score(learned[name], home, q), pose(learned[name])))
            best = learned[label]
            factor = score(filtered, home, quantity) / score(best, home, quantity)
            elsewhere = max((score(best, f, quantity) / score(filtered, f, quantity) for f in others), default=math.nan)
            met = factor >= FILTER_GOAL and not elsewhere > 1.0 and pose(best) <= POSE_GOAL
            rows.append(
                {
                    "resolution_um": resolution,
                    "quantity": quantity,
                    "best learned": label,
                    "RMSE": score(best, home, quantity),
                    "NR + filter": score(filtered, home, quantity),
                    "filter / learned": factor,
                    "worst other family, learned / filter": elsewhere,
                    "pose / NR's": pose(best),
                    "G2": "met" if met else "NOT met",
                }
            )
    return pd.DataFrame(rows)


def sensor_goal_section(runs: dict[str, pd.Series], suite: SuiteSpec, home: str = "sine") -> str:
    """G2 (:func:`sensor_goal_table`) and G3: is the lengths-only LSTM the best acceleration estimator at 10 µm?"""
    table = sensor_goal_table(runs, suite, home)
    g2 = "met" if (table["G2"] == "met").all() else "NOT met"
    lines = [
        "## Goals G2 and G3 as first set: the encoder networks against NR + a tuned causal filter\n",
        f"G2, at every encoder resolution: the best learned estimator of velocity and of acceleration (a model, or"
        f" its hybrid: the same rates, NR's pose) at least {FILTER_GOAL:g}x better than NR + filter on the training"
        f" process ({home}), no worse on the other families, with a pose within {POSE_GOAL:g}x of NR's. RMSE after"
        " the warm-up, in table units.\n",
        markdown(table.map(lambda v: format(v, ".3g") if isinstance(v, float) else v)),
        f"\nG2 as first set is {g2}.\n",
    ]
    lengths_only = SENSOR_PRESETS["encoder_lstm_lengths"]
    columns = sensor_columns(runs)
    if lengths_only in columns and G3_SENSOR in suite.sensors:
        scores = {
            label: pooled(run, est, home, "acceleration", G3_SENSOR, "rmse_after_warmup")
            for label, (run, est) in columns.items()
        }
        best = min(scores, key=scores.__getitem__)
        ratio = scores[lengths_only] / scores[best]
        verdict = (
            "met" if best == lengths_only else f"NOT met: it is {ratio:.3g}x the best, {best} ({scores[best]:.3g})"
        )
        lines.append(
            f"G3 as first set, the {lengths_only} the best acceleration estimator at {G3_SENSOR} on {home}: its RMSE"
            f" {scores[lengths_only]:.3g} m/s²; G3 as first set is {verdict}.\n"
        )
    return "\n".join(lines)
