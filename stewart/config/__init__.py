"""The composed Hydra configs: their typed schemas, and composing them."""
