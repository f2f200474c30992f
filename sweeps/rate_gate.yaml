# The rate estimator after NR whose gate remembers (docs/evaluation.md, "Where learning pays"), trained at each
# encoder resolution of the generalization suite: one estimator a resolution, the one stewart-fk ships for it
# (stewart/deploy/estimators/). Each run scores itself on the generalization and design suites through its
# encoder; `stewart-report rate-gate` reads them.
study: rate_gate
sampler: grid
metric: suite/generalization/sine/steady/acceleration/bar_over_estimator
direction: maximize
space:
  sensor.resolution_um: [10.0, 1.0, 100.0]
seeds: [0]
overrides: [experiment=rate_gate]
