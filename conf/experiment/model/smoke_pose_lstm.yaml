# experiment=smoke with model=pose_lstm: a tiny network (conf/config.yaml picks this file by the preset and the model)
num_layers: 1
hidden_size: 8
