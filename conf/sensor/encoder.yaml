# A length encoder: only L is measured, in counts; the rates are estimated causally from it.
defaults:
  - encoder_schema
  - _self_
name: encoder
resolution_um: 10.0   # µm a count: 0.1 µm on precision hexapods, about 250 µm on Hall-sensor actuators
noise_um: 0.5         # µm of Gaussian jitter before counting
rates: savgol         # backward (differences) or savgol (causal Savitzky-Golay)
window: 15            # samples the Savitzky-Golay polynomial is fitted to (savgol only): the best at 10 µm
                      # (conf/suite/generalization.yaml says how the windows were chosen)
order: 2              # its degree (savgol only)
