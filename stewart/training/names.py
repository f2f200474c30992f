"""What a training run is called in MLflow: what it is, set explicitly, never a name MLflow draws from Python's
seeded `random` (which gave every seed-0 run the same name)."""

from __future__ import annotations

from collections.abc import Sequence

# overrides a name leaves out: the preset and seed it already says, where the run is stored, how it runs (its
# threads, its progress bar, whether it draws figures, its launcher)
UNNAMED = (
    "experiment=", "preset=", "seed=", "resume=", "logger.", "data.cache_dir=", "trainer.threads=",
    "trainer.progress_bar=", "eval.figures=", "hydra.", "hydra/",
)  # fmt: skip


def run_name(preset: str, model: str, seed: int, overrides: Sequence[str] = ()) -> str:
    """``<preset>·<model> [overrides that say how it differs] s<seed>``: ``paper·lstm loss=D s2``."""
    shown = [o for o in overrides if not o.lstrip("+~").startswith(UNNAMED)]
    return " ".join([f"{preset}·{model}", *shown, f"s{seed}"])
