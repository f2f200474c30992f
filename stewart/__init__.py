"""stewart: the forward kinematics of a Stewart platform, exact (Newton-Raphson) and learned (LSTM, MLP)."""
