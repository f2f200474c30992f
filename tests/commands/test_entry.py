"""A command's Hydra entry point: a quick command's plain run skips Hydra's app, on the config its check
composed; any Hydra option or ``hydra.*`` override still goes through Hydra."""

import pytest
from hydra.core.hydra_config import HydraConfig

from stewart.commands.entry import hydra_command
from tests.conftest import run_command


@pytest.mark.parametrize(
    ("extra", "in_hydra"),
    [((), False), (("hydra.job.name=through-hydra",), True)],
    ids=["plain", "hydra-override"],
)
def test_a_quick_commands_plain_run_skips_hydras_app_and_a_hydra_override_goes_through_it(monkeypatch, extra, in_hydra):
    seen = []

    @hydra_command("stewart-x", config_name="fk", app=False)
    def main(cfg):
        seen.append((HydraConfig.initialized(), cfg.input, cfg.resolution_um))

    run_command(main, monkeypatch, "input=a.csv", "out=b.csv", "resolution_um=1", *extra)
    assert seen == [(in_hydra, "a.csv", 1.0)]


def test_a_command_in_hydras_app_runs_there_on_a_plain_run_too(monkeypatch):
    seen = []

    @hydra_command("stewart-x", config_name="fk")
    def main(cfg):
        seen.append(HydraConfig.initialized())

    run_command(main, monkeypatch, "input=a.csv", "out=b.csv")
    assert seen == [True]
