"""Each study's table for its parent run: the rate estimator's seeds side by side, and one row a trial for a
study with no table of its own."""

import pandas as pd
import pytest

from stewart.reporting import rate_gate_seeds, study_tables


def scores(run_id: str, ratio: float, resolution: float = 10.0) -> list[dict]:
    """A run's suite rows: sine acceleration at steady state and from 0.5 s, and one design family's."""
    base = {"resolution_um": resolution, "run_id": run_id, "group": "acceleration"}
    return [
        base | {"suite": "generalization", "scoring": "steady", "family": "sine", "bar / estimator": ratio},
        base | {"suite": "generalization", "scoring": "from_0.5s", "family": "sine", "bar / estimator": 1.0},
        base | {"suite": "design", "scoring": "steady", "family": "sine_slow", "bar / estimator": 1.0},
    ]


def test_the_seeds_table_sets_each_seeds_steady_ratio_side_by_side_with_their_spread(monkeypatch):
    runs = pd.DataFrame({"run_id": ["a", "b"], "params.seed": ["1", "2"]})
    both = pd.DataFrame(scores("a", 8.0) + scores("b", 12.0))
    monkeypatch.setattr(rate_gate_seeds, "study_scores", lambda found: both)
    table = study_tables.TABLES["rate_gate_seeds"](runs)
    assert table.to_dict("records") == [
        {
            "resolution_um": 10.0,
            "group": "acceleration",
            "family": "sine",
            "seed 1": 8.0,
            "seed 2": 12.0,
            "max / min": pytest.approx(1.5),
        }
    ]


def test_a_study_with_no_table_of_its_own_gets_one_row_a_trial_with_the_params_that_differ():
    runs = pd.DataFrame(
        {
            "tags.trial": ["1", "0"],
            "tags.mlflow.runName": ["s #1: lr=0.1", "s #0: lr=0.01"],
            "params.optim.lr": ["0.1", "0.01"],
            "params.seed": ["0", "0"],
            "metrics.val/loss": [0.5, 0.25],
        }
    )
    table = study_tables.trial_table(runs, "val/loss")
    assert list(table.columns) == ["trial", "run", "optim.lr", "val/loss"]
    assert table["trial"].tolist() == [0, 1]
    assert table["val/loss"].tolist() == [0.25, 0.5]
