# The literal reading of §3.2: 100,000 trajectories × 1000 steps = 1e8 steps (14 GB as float32).
# Streamed: only the trajectory parameters are kept, batches are generated on the fly.
defaults:
  - paper
  - _self_
n_trajectories: 100000
storage: stream
