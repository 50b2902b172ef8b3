# python data_prep/retarget_to_g1.py: human motion (a clip corpus or BVH files) onto the G1.
src: null                 # a clip corpus folder, or
bvh: null                 # one BVH file or a folder of them
out: null                 # required
report: null              # the report folder (null: <out>/report)
format: npz               # bvh= input: npz (always written) plus csv (the authors' joint CSV) and/or official_bvh (their G1-hierarchy BVH): npz | csv | official_bvh | csv,official_bvh | all
hierarchy: null           # official_bvh: the authors' hierarchy_g1.bvh (null: $PROACT_OFFICIAL_HIERARCHY, else ../shared/data/official_proact/)
joint_map: auto           # auto (detected from the joint names) | a preset | a JSON/YAML map file | inline JSON
map: {}                   # map.<robot_frame>=<joint> sets one field, map.<robot_frame>=- drops it
hip_joints: null          # ["Left", "Right"]: the joints that define the pelvis width
legs: true                # false: an upper-body map (every leg frame dropped)
robot: g1_23dof           # g1_23dof | g1_29dof (configs/robot/): the 29-DoF G1 adds waist roll/pitch and wrist pitch/yaw to the IK (npz output only)
pelvis: pinned            # pinned | tracked (a floating base following the source root)
source_up: null           # null: detected from the root->head chain
source_forward: null      # null: detected from ankle->toe, else hips x up
source_scale: auto
iterations: 1
# solver (proact.robot.retarget): whole_clip looks ahead over the clip (an IK pass with the
# range and collision bounds, then the nearest joint trajectory within every bound);
# causal puts every bound in the per-frame IK, as streaming does
mode: whole_clip
collision_avoidance: true
velocity_limits: true     # false: no velocity bound (the output is still counted against it)
vel_fraction: 0.2         # the operating velocity limit, of the URDF motor maxima
acc_limit: 80.0           # rad/s^2 per joint, null: off (the output is still counted, configs/robot/joint_check.yaml)
vel_margin: 0.99          # whole_clip plans within this fraction of the velocity and acceleration bounds
range_margin: 0.02        # rad kept inside each joint range
min_distance: 0.01        # m kept between capsule proxies by the IK
detection_distance: 0.08  # m: proxy pairs closer than this enter the IK
max_penetration: 0.0      # m: the post-check repairs frames deeper than this
limb_metric: true         # whole_clip weighs joint error by how much it turns the limbs
limb_metric_eps: 0.2
filter_cutoff_hz: null
limb_threshold_deg: 25.0  # a limb whose p95 direction error exceeds this FAILs the report
max_clips: null
adversarial: 4            # adversarial clips of the report's robustness section
adversarial_frames: 150
sim_clips: 3              # clips played through the MuJoCo G1 for the report
mujoco_render: false
render_frames: 5          # frames of the human | G1 side-by-side render
mjcf: null                # the G1 MJCF (null: PROACT_G1_MJCF, else mujoco_menagerie)
force: false
progress: true
