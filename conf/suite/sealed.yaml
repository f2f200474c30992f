# The sealed suite: motion of four kinds that no training family and no design suite (conf/suite/design.yaml)
# has, for scoring the rate estimator on motion neither it nor its design ever saw (stewart/core/trajectories/
# sealed.py). Only the report's scoring may name it: no preset, sweep or design choice reads it
# (tests/core/test_trajectories_sealed.py holds that no config but this one names it or its kinds). Its kinds
# have no option in conf/trajectory/, so every value is here; seeds differ from every other suite's.
defaults:
  - /trajectory/hops_schema@families.hops.process
  - /trajectory/plateau_schema@families.plateau.process
  - /trajectory/drift_schema@families.drift.process
  - /trajectory/cruise_schema@families.cruise.process
  - /sensor/encoder@sensors.encoder_1um
  - /sensor/encoder@sensors.encoder_10um
  - /sensor/encoder@sensors.encoder_100um
  - _self_
name: sealed
families:
  hops:      # one sine a DOF, its frequency hopping within 0.02–0.3 Hz every 3–6 s through 1 s ramps
    trajectories: 30
    seed: 3001
    process:
      name: hops
      position_amplitude: 0.05       # m
      attitude_amplitude_deg: 8.0    # deg
      frequency_hz: [0.02, 0.3]      # Hz
      hold_s: [3.0, 6.0]             # s between hops
      ramp_s: 1.0                    # s a hop takes
      max_draws: 1000
  plateau:   # a saturated sine a DOF: flat tops, quick transitions
    trajectories: 30
    seed: 3002
    process:
      name: plateau
      position_amplitude: 0.05       # m
      attitude_amplitude_deg: 8.0    # deg
      frequency_hz: [0.03, 0.1]      # Hz
      sharpness: [2.0, 6.0]          # β: tanh(β sin) / tanh β, a square wave as β grows
      max_draws: 1000
  drift:     # a constant-velocity drift with a small fast vibration on it
    trajectories: 30
    seed: 3003
    process:
      name: drift
      drift_position: 0.05           # m: from -D to +D over the trajectory
      drift_attitude_deg: 8.0        # deg
      vibration_position: 0.001      # m
      vibration_attitude_deg: 0.1    # deg
      vibration_hz: [0.8, 2.0]       # Hz
      max_draws: 1000
  cruise:    # moves that cruise at constant speed between smooth accelerations, with dwells
    trajectories: 30
    seed: 3004
    process:
      name: cruise
      position_amplitude: 0.05       # m: each waypoint within home ± this, per axis
      attitude_amplitude_deg: 8.0    # deg
      move_s: [1.5, 4.0]             # s
      dwell_s: [0.5, 2.0]            # s
      blend: [0.1, 0.3]              # of a move spent accelerating, and as much decelerating
      max_draws: 1000
sensors:  # the generalization suite's (its comment says how the windows were chosen)
  encoder_1um: {resolution_um: 1.0, window: 9}
  encoder_10um: {resolution_um: 10.0}
  encoder_100um: {resolution_um: 100.0, window: 25}
n_steps: 1000
dt: 0.02
