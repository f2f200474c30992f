# The paper's platform, Table 1 (lengths in m, angles in deg).
base_radius: 1.5      # R_b
platform_radius: 1.0  # R_p
height: 2.0           # h: home height of {P} above {B}
nominal_leg: 2.1      # L0, taken as mid-stroke (docs/spec.md: the home legs are 2.157 m)
stroke: 0.25          # ± stroke: legal legs 1.85 … 2.35 m
# The paper gives no joint angles. This is the non-singular paired layout with the
# Table 1 offset α = 30° (stewart.kinematics.paired_joint_angles(30)); two regular
# hexagons would be architecturally singular (docs/spec.md, "Platform and kinematics").
base_angles_deg: [15, 105, 135, 225, 255, 345]
platform_angles_deg: [45, 75, 165, 195, 285, 315]
