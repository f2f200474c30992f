"""What every report shares: mean ± sd over seeds, and the runs its header lists by name."""

import pandas as pd

from stewart.reporting.common import built_from, mean_sd, run_list


def test_mean_and_sample_sd_over_seeds():
    assert mean_sd(pd.Series([1.0, 3.0])) == "2 ± 1.4"
    assert mean_sd(pd.Series([5e-6])) == "5e-06"


def test_a_header_lists_each_run_once_by_its_name_and_id_in_name_order():
    runs = pd.DataFrame(
        {
            "run_id": ["b2", "a1", "b2", "c3"],
            "tags.mlflow.runName": [
                "study #1: lr=0.1, seed=0",
                "study #0: lr=0.01, seed=0",
                "study #1: lr=0.1, seed=0",
                None,
            ],
            "tags.experiment_preset": ["paper"] * 4,
        }
    )
    assert run_list(runs) == "c3; study #0: lr=0.01, seed=0 (a1); study #1: lr=0.1, seed=0 (b2)"
    assert built_from(runs)["MLflow_runs"] == run_list(runs)
    assert built_from(runs.iloc[:0]) == {"presets": "none", "MLflow_runs": "none"}
