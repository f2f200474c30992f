# The design suite: motion beside the families the rate estimator after NR trains on (docs/evaluation.md,
# "Where learning pays"), other bands and shapes, through the generalization suite's encoders. The estimator's
# design was chosen looking at it, so it does not say how the estimator does on motion it never saw (docs/data.md
# names the suite that does). Seeds differ from every other suite's.
defaults:
  - /trajectory/sine@families.sine_between.process
  - /trajectory/sine@families.sine_slow.process
  - /trajectory/multisine@families.multisine_fast.process
  - /trajectory/chirp@families.chirp_slow.process
  - /trajectory/smooth_random@families.smooth_random_wide.process
  - /trajectory/point_to_point@families.point_to_point_quick.process
  - /sensor/encoder@sensors.encoder_1um
  - /sensor/encoder@sensors.encoder_10um
  - /sensor/encoder@sensors.encoder_100um
  - _self_
name: design
families:
  sine_between:          # a band between the paper's sines and the faster families
    trajectories: 30
    seed: 2001
    process: {frequency_hz: [0.1, 0.2], position_amplitude: [0.0, 0.04], attitude_amplitude_deg: [0.0, 6.0]}
  sine_slow:             # slower than the paper's
    trajectories: 30
    seed: 2002
    process: {frequency_hz: [0.01, 0.025]}
  multisine_fast:        # three sines a DOF at twice to four times the paper's band
    trajectories: 30
    seed: 2003
    process: {frequency_hz: [0.1, 0.3], position_amplitude: [0.0, 0.02], attitude_amplitude_deg: [0.0, 3.0]}
  chirp_slow:            # a sweep that ends where the chirp family is halfway
    trajectories: 30
    seed: 2004
    process: {start_hz: 0.005, end_hz: 0.2}
  smooth_random_wide:    # band-limited motion over a wider band
    trajectories: 30
    seed: 2005
    process: {band_hz: [0.05, 0.6], position_rms: [0.0, 0.01], attitude_rms_deg: [0.0, 1.5]}
  point_to_point_quick:  # shorter moves and dwells
    trajectories: 30
    seed: 2006
    process: {move_s: [0.5, 1.5], dwell_s: [0.2, 1.0], position_amplitude: 0.03, attitude_amplitude_deg: 4.0}
sensors:  # the generalization suite's (its comment says how the windows were chosen)
  encoder_1um: {resolution_um: 1.0, window: 9}
  encoder_10um: {resolution_um: 10.0}
  encoder_100um: {resolution_um: 100.0, window: 25}
n_steps: 1000
dt: 0.02
