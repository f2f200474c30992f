"""``stewart-export``: a run's (or a registered model's, or a checkpoint's) network as ONNX graphs, or a filter
run's (or a saved filter's) step.

    stewart-export run=<run id | models:/stewart-fk@champion | .ckpt> out=DIR
    stewart-export run=<filter run id | filter.npz> out=DIR
    stewart-export run=<rate_gate run id | rate_gate_10um.npz> out=DIR   # the rate estimator, its memory as state

What DIR holds: :mod:`stewart.deploy.onnx` for a network, :mod:`stewart.deploy.onnx_filter` for a filter,
:mod:`stewart.deploy.onnx_rate_gate` for the rate estimator after NR.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from stewart.commands.entry import hydra_command
from stewart.config.schemas import ExportSpec


@hydra_command("stewart-export", config_name="export", spec=ExportSpec)
def main(cfg: DictConfig) -> None:
    """Export a network, or a filter's step, to ONNX."""
    spec = ExportSpec.from_config(cfg)
    from stewart.tracking.store import resolve_reference  # the store loads here, once the overrides are checked

    resolve_reference(spec.logger, spec.run)
    # the work's layers (torch, Lightning) load here, once the run it names is found: see commands.entry
    from stewart.deploy.onnx import export_onnx
    from stewart.deploy.onnx_filter import export_filter_onnx
    from stewart.model.checkpoints import load_model
    from stewart.solvers.learned_filter import LearnedFilterFK, is_filter_run

    if is_filter_run(spec.run, spec.logger):
        path = export_filter_onnx(LearnedFilterFK.load(spec.run, spec.logger).filter, Path(spec.out), spec.run)
    else:
        path = export_onnx(load_model(spec.run, spec.logger), Path(spec.out), spec.run)
    print(f"wrote {', '.join(sorted(p.name for p in path.parent.iterdir()))} into {path.parent}")


if __name__ == "__main__":
    main()
