# What the rate estimator after NR trains on: the five families of the generalization suite and the continuum
# between and beyond them, alike (docs/evaluation.md, "Where learning pays"). The continuum comes twice: over its
# whole band, and over its slow end alone, below the paper's sines, so the bank holds members fitted there: a
# member fitted over the whole band must serve fast sines too, and on the slowest motion it is no better than SG.
defaults:
  - mixture
  - continuum@members.continuum
  - continuum@members.continuum_slow
  - _self_
members:
  continuum_slow:
    frequency_hz: [0.005, 0.03]  # Hz, log-uniform: from a tenth of a period in a 20 s trajectory up past 0.025
weights:
  continuum: 1.0
  continuum_slow: 1.0
