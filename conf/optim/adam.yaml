# Table 2: Adam, initial learning rate 0.005, × 0.2 every 100 epochs.
lr: 0.005
schedule: step        # step: × lr_decay every lr_decay_every epochs (Table 2); cosine: from lr to 0 over the run, by step
lr_decay: 0.2         # step schedule only
lr_decay_every: 100   # epochs; step schedule only
weight_decay: 0.0
