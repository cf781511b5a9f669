# Simulated KUKA iiwa (gesture-hri run iiwa_sim --ros-args --params-file params/iiwa_sim.yaml).
# Units: m, rad, s. Status codes: docs/robot.md. The frame names and max_*_speed here are the
# one source: task_manager reads them from this node at start-up (docs/robot.md, "One source").
# Read-only (start-up): robot, tool_offset, initial_positions, control_rate, gui, base_frame,
# tool_frame, report_period; all others can be set at run time and apply at once.
iiwa_sim:
  ros__parameters:
    robot: kuka_iiwa                 # or panda (example-robot-data)
    tool_offset: [0.0, 0.0, 0.15]    # tool frame origin in the flange frame
    control_rate: 250.0
    gui: false
    grasp_distance: 0.03
    base_frame: lbr_iiwa_link_0
    tool_frame: tool0
    max_linear_speed: 0.25
    max_angular_speed: 1.0
    reject_linear_speed: 2.0
    reject_angular_speed: 6.0
    linear_acceleration: 5.0
    angular_acceleration: 20.0
    incoming_command_timeout: 0.1
    lower_singularity_threshold: 17.0
    hard_stop_singularity_threshold: 30.0
    singular_value_threshold: 0.05
    max_damping: 0.05
    joint_limit_margin: 0.05
    joint_braking_distance: 0.25
    workspace_min: [0.15, -0.7, 0.03]
    workspace_max: [0.9, 0.7, 1.1]
    workspace_braking_distance: 0.03
    nullspace_gain: 0.3
    # collisions (docs/robot.md, "Collisions"; MoveIt Servo's names where it has one)
    check_collisions: true
    collision_check_rate: 100.0                 # Hz; distances predicted in between
    scene_collision_proximity_threshold: 0.05   # m; closing on the scene slows inside this
    self_collision_proximity_threshold: 0.03    # m; closing two links of the arm slows inside this
    scene_collision_stop_distance: 0.01         # m; ... and halts here
    self_collision_stop_distance: 0.005
    collision_scaling_law: braking              # braking, linear, smoothstep or exponential
    collision_deceleration: 5.0                 # m/s^2 (braking law)
    contact_force_threshold: 20.0               # N; contact stop above this
    grasp_zone: 0.06                            # m; the gripper may touch the object it is grasping
    status_rate: 10.0
    object_pose_rate: 20.0
    still_pose_rate: 10.0            # Hz; tool_pose / joint_states while the arm is still
    idle_rate: 50.0                  # Hz; control loop while nothing moves (<= control_rate)
    image_width: 320
    image_height: 240
    report_period: 10.0              # s between reports of the rejected-command counts
