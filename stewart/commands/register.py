"""``stewart-register``: register a run's MLflow model as a new version, and point an alias at it.

stewart-register run=<run id>                                  # as stewart-fk, alias champion
stewart-register run=<run id> name=my-platform alias=candidate
"""

from __future__ import annotations

from omegaconf import DictConfig

from stewart.commands.entry import hydra_command
from stewart.config.schemas import RegisterSpec


@hydra_command("stewart-register", config_name="register", spec=RegisterSpec)
def main(cfg: DictConfig) -> None:
    """Register a run's model; print the version and the URI to load it by."""
    spec = RegisterSpec.from_config(cfg)
    from stewart.deploy.registry import model_uri, register  # the store loads here, once the overrides are checked

    version = register(spec.logger, spec.run, spec.name, spec.alias)
    uri = model_uri(spec.name, spec.alias, version)
    print(f"registered run {spec.run} as {spec.name} version {version.version}: {uri}")


if __name__ == "__main__":
    main()
