# stewart-evaluate run=<MLflow run id or checkpoint path> [dataset=<export .npz>] [suite=<name>] [out=DIR]
# Typed by stewart.config.schemas.EvaluateSpec.
defaults:
  - evaluate_schema
  - eval: paper
  - logger: mlflow
  - _self_
  - suite: null   # suite=generalization: score the run on every family of conf/suite/generalization.yaml
  - override hydra/job_logging: stdout  # logs to the terminal only: no evaluate.log in the working folder

run: ???        # required
dataset: null   # null: the test split of the run's own data
out: null       # a folder for tables_7_9.csv and accuracy.csv (with a suite: suite.csv)
suite: null

hydra:
  run:
    dir: .
  output_subdir: null
