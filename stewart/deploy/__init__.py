"""Shipping a model: the MLflow pyfunc and registry, ONNX graphs, and FK over a user's log."""
