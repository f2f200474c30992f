"""Where the Hydra config tree lives, and loading one group's preset from it."""

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


def load_preset(group: str, name: str) -> DictConfig:
    """``conf/<group>/<name>.yaml`` as a DictConfig; a missing preset names the ones there are."""
    path = CONF_DIR / group / f"{name}.yaml"
    if not path.is_file():
        available = sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))
        raise FileNotFoundError(f"no preset {name!r} in config group {group!r}; available: {available}")
    cfg = OmegaConf.load(path)
    if not isinstance(cfg, DictConfig):
        raise ValueError(f"{path} must hold a mapping of keys to values")
    return cfg
