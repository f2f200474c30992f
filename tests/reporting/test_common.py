"""What every report shares: mean ± sd over seeds."""

import pandas as pd

from stewart.reporting.common import mean_sd


def test_mean_and_sample_sd_over_seeds():
    assert mean_sd(pd.Series([1.0, 3.0])) == "2 ± 1.4"
    assert mean_sd(pd.Series([5e-6])) == "5e-06"
