"""Datasets: generation, normalisation, the `.npz` cache, loaders for Lightning, and evaluation suites."""
