# experiment=smoke with model=rate_gate: a tiny gate (conf/config.yaml picks this file by the preset and the model)
hidden_size: 8
