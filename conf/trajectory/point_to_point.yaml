# A positioning hexapod: dwell, move to a random pose on a minimum-jerk profile, dwell, and so on.
defaults:
  - point_to_point_schema
  - _self_
name: point_to_point
position_amplitude: 0.07      # m: each waypoint within home ± this, per axis
attitude_amplitude_deg: 10.0  # deg: and within ± this, per angle
move_s: [1.0, 4.0]            # s, a move's duration
dwell_s: [0.5, 2.0]           # s, a dwell's duration
max_draws: 1000
