"""``stewart-export``: a run's (or a registered model's, or a checkpoint's) network as ONNX graphs.

    stewart-export run=<run id | models:/stewart-fk@champion | .ckpt> out=DIR

What DIR holds: :mod:`stewart.deploy.onnx`.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from stewart.commands.entry import hydra_command
from stewart.config.schemas import ExportSpec
from stewart.deploy.onnx import export_onnx
from stewart.model.checkpoints import load_model


@hydra_command("stewart-export", config_name="export")
def main(cfg: DictConfig) -> None:
    """Export a run's (or registered model's, or checkpoint's) network to ONNX."""
    spec = ExportSpec.from_config(cfg)
    path = export_onnx(load_model(spec.run, spec.logger), Path(spec.out), spec.run)
    print(f"wrote {', '.join(sorted(p.name for p in path.parent.iterdir()))} into {path.parent}")


if __name__ == "__main__":
    main()
