"""What a run is called in MLflow: what it is, set explicitly, never a name MLflow draws from Python's seeded
`random` (which gave every seed-0 run the same name)."""

from __future__ import annotations

from collections.abc import Sequence

# overrides that say where a run is stored and how it runs (its threads, its progress bar, whether it draws
# figures, its launcher), not what it is: no name shows them
RUNTIME = (
    "logger.",
    "data.cache_dir=",
    "trainer.threads=",
    "trainer.progress_bar=",
    "eval.figures=",
    "hydra.",
    "hydra/",
)
UNNAMED = ("experiment=", "preset=", "seed=", "resume=", *RUNTIME)  # and those a training's name says already


def run_name(preset: str, model: str, seed: int, overrides: Sequence[str] = ()) -> str:
    """``<preset>·<model> [overrides that say how it differs] s<seed>``: ``paper·lstm loss=D s2``."""
    shown = [o for o in overrides if not o.lstrip("+~").startswith(UNNAMED)]
    return " ".join([f"{preset}·{model}", *shown, f"s{seed}"])


def sweep_name(overrides: Sequence[str]) -> str:
    """A multirun's parent run name: its overrides as given, sweeps included, less the :data:`RUNTIME` ones
    (``experiment=smoke model.hidden_size=4,8``)."""
    return " ".join(o for o in overrides if not o.lstrip("+~").startswith(RUNTIME))
