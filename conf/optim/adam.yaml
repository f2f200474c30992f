# Table 2: Adam, initial learning rate 0.005, × 0.2 every 100 epochs.
lr: 0.005
lr_decay: 0.2
lr_decay_every: 100   # epochs
weight_decay: 0.0
