# The rate estimator after NR at two more seeds (the data's trajectories and noise, and the gate's first weights,
# all drawn anew), beside the rate_gate study's seed 0: how far one run's ratios can be trusted, and G2's goals met
# or not at three seeds at each of its resolutions. At 10 µm, then 1 µm, where two seed-0 trainings that differed
# only in the order the gate's layers drew their first weights scored far apart on sine acceleration, then 100 µm.
study: rate_gate_seeds
sampler: grid
metric: suite/generalization/sine/steady/acceleration/bar_over_estimator
direction: maximize
space:
  sensor.resolution_um: [10.0, 1.0, 100.0]
seeds: [1, 2]
overrides: [experiment=rate_gate]
