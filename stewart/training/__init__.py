"""Training a model into an MLflow run, evaluating it, and its figures."""
