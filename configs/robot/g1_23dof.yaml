# robot=g1_23dof: the Unitree G1 with 23 actuated joints (proact's default robot).
# Joints: proact.motion.g1_format.G1_23_JOINTS (legs 12, waist yaw, two 5-DoF arms).
# The MJCF: the file named by $mjcf_env, else MuJoCo Menagerie's unitree_g1 (its extra
# joints locked). A 29-DoF file loads too: its waist roll/pitch and wrist pitch/yaw are locked.
mjcf_env: PROACT_G1_MJCF
mjcf_file: g1_23dof.xml
