# What the rate estimator after NR trains on: the five families of the generalization suite and the continuum
# between them, alike (docs/evaluation.md, "Where learning pays").
defaults:
  - mixture
  - continuum@members.continuum
  - _self_
weights:
  continuum: 1.0
