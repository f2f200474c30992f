# stewart-register run=<MLflow run id> [name=<registered model>] [alias=<alias>|null]
# Typed by stewart.config.schemas.RegisterSpec.
defaults:
  - register_schema
  - logger: mlflow
  - _self_
  - override hydra/job_logging: stdout  # logs to the terminal only

run: ???            # required: a run that logged its MLflow model
name: stewart-fk    # the registered model
alias: champion     # points at the new version; null: none

hydra:
  run:
    dir: .
  output_subdir: null
