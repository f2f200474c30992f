"""Where the project's own files live: the checkout root and its Hydra config tree."""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[2]  # stewart/core/paths.py -> the checkout
CONF_DIR = PROJECT_ROOT / "conf"
