# A learned causal filter after Newton-Raphson (docs/evaluation.md, "Where learning pays"): NR gives the pose from
# the measured lengths, and a least-squares FIR from its last `window` poses gives the pose rate and acceleration
# at the newest, per DOF, fitted in closed form on the training split read through the run's sensor.
name: fir
window: 251        # samples: 5 s at data.dt = 0.02 s
num_layers: 1      # a linear filter has no layers, units, dropout or state: these keep the schema's shape
hidden_size: 1
dropout: 0.0
activation: tanh
skip: false
initial_state: zero
correction_window: 0   # a rate gate's alone (conf/model/rate_gate.yaml)
correction_hidden: 0
correction_steps: 0
