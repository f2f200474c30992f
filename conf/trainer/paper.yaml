# Table 2 and §3.3.
max_epochs: 150          # Table 2
max_steps: null          # optimiser steps; null: max_epochs alone ends training. Both set: whichever comes first
gradient_clip_norm: 1.0  # Table 2: gradient threshold 1, L2 norm
val_every_n_steps: 20    # Table 2: validation every 20 iterations
patience: 30             # validations without improvement before stopping (§3.3: 20–50, MATLAB-style)
deterministic: true
progress_bar: true
threads: null            # torch intra-op threads; null: torch's default
accelerator: auto        # Lightning's: auto (a GPU when there is one), cpu, gpu, cuda, mps
devices: auto            # auto, or how many devices
precision: null          # Lightning's, e.g. 16-mixed or bf16-mixed on a GPU; null: 32-bit
