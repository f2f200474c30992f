# experiment=nr_filter, the configuration sweeps/nr_filter.yaml chose, trained at each encoder resolution of
# the generalization suite: the runs goal G2 scores (stewart-evaluate run=<id> suite=generalization on each).
study: nr_filter_resolution
sampler: grid
metric: test/rmse_after_warmup/acceleration
direction: minimize
space:
  sensor.resolution_um: [1.0, 10.0, 100.0]
seeds: [0]
overrides: [experiment=nr_filter]
