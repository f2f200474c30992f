# stewart-evaluate run=<MLflow run id or checkpoint path> [dataset=<export .npz>] [out=DIR]
# Typed by stewart.settings.EvaluateSpec.
defaults:
  - evaluate_schema
  - eval: paper
  - logger: mlflow
  - override hydra/job_logging: stdout  # logs to the terminal only: no evaluate.log in the working folder
  - _self_

run: ???        # required
dataset: null   # null: the test split of the run's own data
out: null       # a folder for tables_7_9.csv and accuracy.csv

hydra:
  run:
    dir: .
  output_subdir: null
