# Where learning pays (docs/evaluation.md): the causal filter after NR at a 10 µm encoder, over its window W
# (51 … 501 samples: 1 … 10 s at 0.02 s), its learner (the least-squares FIR, or the gated bank of FIRs) and
# the process it is trained on (the paper's sine, or the mixture of families), 2 seeds each. The metric is the
# test split's linear acceleration RMSE after the warm-up, on the run's own process. The LSTM on NR's pose
# stream is sweeps/nr_filter_lstm.yaml; the chosen configuration at each resolution, nr_filter_resolution.yaml.
# stewart-report --nr-filter reads all three.
study: nr_filter
sampler: grid
metric: test/rmse_after_warmup/acceleration
direction: minimize
space:
  experiment: [nr_filter_sine, nr_filter]
  model: [fir, gated_fir]
  model.window: [51, 101, 251, 501]
seeds: [0, 1]
overrides: []
