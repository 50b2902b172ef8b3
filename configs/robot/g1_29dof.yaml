# robot=g1_29dof: the Unitree G1 with 29 actuated joints, the robot of the authors' release.
# Joints: proact.motion.g1_format.G1_29_JOINTS (legs 12, waist yaw/roll/pitch, two 7-DoF arms
# with wrist roll/pitch/yaw). No Dex3 hands: the authors' 14 hand values pass through
# (proact.data.official.motion_layout).
# The MJCF: the file named by $mjcf_env; else mjcf_file in the folder of $PROACT_G1_MJCF (so
# PROACT_G1_MJCF=.../g1_23dof.xml finds .../g1_29dof.xml beside it); else MuJoCo Menagerie's
# unitree_g1 (g1.xml is the 29-DoF robot).
mjcf_env: PROACT_G1_29DOF_MJCF
mjcf_file: g1_29dof.xml
