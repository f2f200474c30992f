"""stewart: learned and exact forward kinematics of a Stewart platform."""
