"""The classical fallback: a table of the bar's filters at encoder steps from 0.5 to 200 µm, built on the
generalization suite's validation trajectories, served at the nearest step in ratio, refused (with the reason)
at another time step or outside its steps, and named when damaged."""

import itertools
import json
import math

import numpy as np
import pytest

from stewart.commands import ship as ship_command
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.errors import CorruptFileError
from stewart.core.sensors import causal_savgol
from stewart.deploy.classical import CLASSICAL, FORMAT, STEPS_UM, classical_filter, read_classical, write_classical
from stewart.deploy.ship import build_classical
from stewart.solvers import bar as bar_module
from stewart.solvers.bar import GROUPS, Candidate, part_rates
from stewart.solvers.rate_scores import encoder_suite, nr_truth, suite_spec
from tests.conftest import run_command

SPEC = RunSpec.from_config(compose(["sensor=encoder"]))


def table(*entries: tuple[float, str, int, float]) -> dict:
    """A table of SG choices: (step µm, part, order, window) an entry, every group alike."""
    steps = []
    for step, part, order, window in entries:
        pick = {"part": part, "order": order, "setting": window, "taper": 0.0, "rmse": 1.0}
        steps.append({"step_um": step, "noise": [step * 1e-6] * 6, "choices": dict.fromkeys(GROUPS, pick)})
    return {"format": FORMAT, "dt": 0.02, "suite": "generalization", "steps": steps}


def test_the_grid_spans_half_a_micron_to_200_with_neighbours_at_most_one_and_a_half_times_apart():
    assert (STEPS_UM[0], STEPS_UM[-1]) == (0.5, 200.0)
    assert max(b / a for a, b in itertools.pairwise(STEPS_UM)) <= 1.5 + 1e-9


def test_a_step_is_served_by_the_tables_nearest_in_ratio(tmp_path):
    path = write_classical(table((3.0, "savgol", 2, 11), (30.0, "savgol", 3, 41)), tmp_path / "classical.json")
    for step, window in ((4.0, 11), (9.0, 11), (10.0, 41), (30.0, 41)):  # √(3 · 30) ≈ 9.49 µm is the boundary
        fallback, said = classical_filter(step, 0.02, SPEC.platform, path)
        assert {c.setting for c in fallback.chosen.values()} == {window}, step
        assert f"for a {3 if window == 11 else 30} µm step" in said
    poses = np.cumsum(np.random.default_rng(0).normal(size=(1, 200, 6)), axis=1) * 1e-5
    fallback = classical_filter(4.0, 0.02, SPEC.platform, path)[0]
    for got, expected in zip(fallback.apply(poses), causal_savgol(poses, 0.02, 11, 2), strict=True):
        np.testing.assert_array_equal(got, expected)
    assert fallback.window == 11


@pytest.mark.parametrize(
    ("step", "dt", "reason"),
    [
        (0.3, 0.02, "the classical fallback covers 3–30 µm, not 0.3 µm"),
        (300.0, 0.02, "the classical fallback covers 3–30 µm, not 300 µm"),
        (10.0, 0.001, "the classical fallback is tuned at 0.02 s, not 0.001 s"),
    ],
)
def test_outside_its_steps_or_at_another_time_step_it_serves_nothing_and_says_why(tmp_path, step, dt, reason):
    path = write_classical(table((3.0, "savgol", 2, 11), (30.0, "savgol", 3, 41)), tmp_path / "classical.json")
    assert classical_filter(step, dt, SPEC.platform, path) == (None, reason)
    assert classical_filter(10.0, 0.02, SPEC.platform, tmp_path / "none.json")[0] is None


def test_a_damaged_table_is_named(tmp_path):
    path = tmp_path / "classical.json"
    for text in ("{", json.dumps({"format": "other"}), json.dumps({"format": FORMAT, "steps": []})):
        path.write_text(text)
        with pytest.raises(CorruptFileError, match=str(path)):
            read_classical(path)


SMALL = [Candidate("savgol", 3, 21), Candidate("savgol", 5, 101), Candidate("kalman", 4, 8.0),
         Candidate("adaptive", 2, 3.0), Candidate("algebraic", 5, 101, 2.0)]  # fmt: skip


def test_each_groups_filter_has_the_least_geometric_mean_rmse_over_the_families(monkeypatch):
    monkeypatch.setattr(bar_module, "grid", lambda: iter(SMALL))
    built = build_classical(SPEC, (20.0,), 1)["steps"][0]
    suite, sensor = encoder_suite(suite_spec("generalization", 1), 20.0)
    sets = [nr_truth(SPEC.platform, suite, family, sensor, "validation") for family in suite.families]
    noise = np.sqrt(np.mean([np.mean((p - t[..., :6]) ** 2, axis=(0, 1)) for p, t in sets], axis=0))
    np.testing.assert_allclose(built["noise"], noise, rtol=1e-9)
    first = SPEC.eval.first_step(6, 0.02)
    for group, rows in GROUPS.items():
        mean_rmse = {}
        for candidate in SMALL:
            logs = []
            for poses, truth in sets:
                estimate = np.concatenate(part_rates(candidate, poses, 0.02, noise), axis=-1)
                logs.append(math.log(np.sqrt(np.mean((estimate - truth[..., 6:])[:, first:, rows] ** 2))))
            mean_rmse[candidate] = math.exp(np.mean(logs))
        best = min(mean_rmse, key=mean_rmse.get)
        pick = dict(built["choices"][group])
        assert pytest.approx(mean_rmse[best], rel=1e-9) == pick.pop("rmse")
        assert Candidate(**pick) == best


@pytest.mark.slow
def test_stewart_ship_classical_writes_the_table_stewart_fk_reads(tmp_path, monkeypatch):
    run_command(ship_command.main, monkeypatch, "--classical", "--out", str(tmp_path), "--trajectories", "1",
                "--steps", "5", "50")  # fmt: skip
    built = read_classical(tmp_path / CLASSICAL.name)
    assert [entry["step_um"] for entry in built["steps"]] == [5.0, 50.0]
    assert built["git_commit"]
    assert built["validation_trajectories"] == 1
    assert classical_filter(7.0, 0.02, SPEC.platform, tmp_path / CLASSICAL.name)[0] is not None
