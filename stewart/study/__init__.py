"""Sweeps: Optuna studies over Hydra overrides, each trial one training run."""
