"""The numba kernels behind the kinematics, the trajectories, the samples and the learned steps."""
