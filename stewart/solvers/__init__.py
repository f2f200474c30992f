"""Forward-kinematics solvers behind one interface: learned, Newton-Raphson (with a causal filter), hybrid."""
