# The paper-budget dataset: 100 trajectories × 1000 steps = 100,000 time-step samples, the size that
# fits Table 3's 1.05 s/epoch (docs/spec.md, "Training data").
n_trajectories: 100
n_steps: 1000        # §3.2
dt: 0.02             # s, §3.2
split: [0.7, 0.15, 0.15]  # train / val / test by trajectory, §3.2
batch_size: 32       # Table 2: trajectories a batch (windows a batch when window is set)
window: null         # null: train on whole trajectories, as the paper; N: on shuffled N-step windows
burn_in: 0           # steps of each training window that warm the LSTM's state and are left out of the loss
inputs: lengths_rates_accels  # what a model reads: the paper's 18 leg channels, or `lengths` alone
storage: memory
chunk_trajectories: 64
num_workers: 0
cache_dir: .cache/data
export_dir: null
