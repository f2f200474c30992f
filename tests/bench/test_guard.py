"""The guard benchmark: a row per family of the design and generalization suites, scoring and rate group, whose
figure is the bare estimator's RMSE over the guarded one's; on quick moves the guard helps."""

import pytest

from stewart.bench.guard import GROUPS, guard_rows
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.solvers.rate_scores import SUITES, suite_spec


@pytest.mark.slow
def test_every_family_scoring_and_group_has_its_row_and_the_guard_helps_on_quick_moves():
    rows = guard_rows(RunSpec.from_config(compose([])), 10.0, 1)
    families = sum(len(suite_spec(name).families) for name in SUITES)
    assert len(rows) == families * 2 * len(GROUPS)
    assert all(row.value > 0 and "rows held" in row.reference for row in rows)
    quick = {r.measurement: r.value for r in rows if r.measurement.startswith("design/point_to_point_quick, steady")}
    assert quick["design/point_to_point_quick, steady, velocity"] > 1.0


def test_a_step_no_estimator_is_shipped_for_is_refused_naming_what_is():
    with pytest.raises(ValueError, match=r"guard benchmark: no shipped rate estimator for a 7 µm encoder"):
        guard_rows(RunSpec.from_config(compose([])), 7.0, 1)
