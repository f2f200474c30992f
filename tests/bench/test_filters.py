"""The filter benchmark: a tuned causal filter on NR's poses, far below differencing."""

import pytest

from stewart.bench.filters import filter_rows
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec


def test_the_filter_benchmark_sets_a_tuned_filter_far_below_differencing():
    run = RunSpec.from_config(compose(["sensor=encoder", "data.n_steps=300"]))
    rows = {row.measurement: row for row in filter_rows(run, [10.0], n=3)}
    differenced = rows["NR + backward differences, 10 µm"].value
    filtered = rows["NR + causal Savitzky-Golay, 10 µm"]
    assert filtered.value < differenced / 10
    assert "window" in filtered.reference
    assert 1 < rows["NR position error, 10 µm encoder"].value < 20  # µm: NR on 10 µm counts
    with pytest.raises(ValueError, match="sensor: the filter benchmark reads lengths with an encoder"):
        filter_rows(RunSpec.from_config(compose(["data.n_steps=300"])), [10.0], n=3)
