# stewart-export run=<MLflow run id | models:/<name>@<alias> | checkpoint path> out=<folder>
# Typed by stewart.config.schemas.ExportSpec.
defaults:
  - export_schema
  - logger: mlflow
  - _self_
  - override hydra/job_logging: stdout  # logs to the terminal only

run: ???   # required
out: ???   # required: the folder for sequence.onnx, step.onnx (start.onnx) and channels.json

hydra:
  run:
    dir: .
  output_subdir: null
