# The joint check of a G1 motion, measured on the output angles whatever produced them
# (proact.robot.retarget.violations.count_joint_violations): the retarget report, the
# retarget speed suite and the deployment check (python -m proact.runtime check) all count
# with these thresholds.
range_tol_rad: 0.0        # a joint-frame beyond [q_lower - tol, q_upper + tol] is a range violation
vel_factor: 1.01          # a joint-step faster than vel_factor x the operating limit (G1Model.vel_limit) is a velocity violation
# a joint-frame whose second difference x fps^2 exceeds this (rad/s^2) is an acceleration
# violation. REFERENCE.md documents no G1 acceleration limit: 80 is the bound the simulator
# shapes its references to (SimConfig.acc_limit) and the retargeter's default acc_limit,
# below the torque ceiling the MJCF gives the arm joints (185-900 rad/s^2, see
# experiments/retarget_real/README.md); the same 1 % tolerance as the velocity
acc_limit_rad_s2: 80.0
acc_factor: 1.01
contact_distance_m: 0.0   # a frame whose closest capsule-proxy pair is nearer than this is a self-contact frame
