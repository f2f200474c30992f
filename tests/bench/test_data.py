"""The data benchmark generates what the composed config's overrides say."""

from stewart.bench.data import data_rows


def test_the_data_benchmark_generates_what_the_overrides_say():
    rows = data_rows(["data=smoke", "data.n_steps=30", "trajectory.frequency_hz=[0.03,0.04]"])
    assert rows[0].measurement == "generate 12 trajectories × 30 steps, storage memory"
    assert 0 < rows[2].value <= 1  # acceptance
