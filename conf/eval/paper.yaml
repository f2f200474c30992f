# The test protocol of §4.1.
warmup_pose_s: 0.25     # pose Max Error leaves out the first 0.25 s (Table 7)
warmup_rates_s: 0.5     # velocity and acceleration leave out 0.5 s (Tables 8, 9)
max_lag_s: 1.0          # phase delay (eq. 4-5) searched within ± this lag
figure_trajectory: 0    # the test trajectory Figures 6 and 7 show
figures: true           # draw Figures 5-7 into each run; false skips them (many quick trials, the tests)
# Trajectories of each suite family (conf/suite/) a rate estimator's training scores it on, tunes SG on and fits
# the oracle on (experiment=rate_gate); null: the suite's own sizes. make reports' smoke scale sets 2.
suite_trajectories: null
