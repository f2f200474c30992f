"""The torch-free core: platform and kinematics, trajectories, sensors, channels, metrics, the paper's numbers,
and the infrastructure every layer shares (errors, atomic writes, random streams, specs). Imports neither torch
nor lightning."""
