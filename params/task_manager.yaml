# Task manager (gesture-hri run task_manager --ros-args --params-file params/task_manager.yaml).
# gestures.<command>: the gesture labels that trigger the command (UC2017 SG1-SG24, DG1-DG10);
# a label may trigger one command only. Units: m, rad, s; hand positions in cm.
# The frame names and speed limits are iiwa_sim's (read from servo_node at start-up, not set
# here); linear_speed, angular_speed and joystick_max_speed must not exceed them.
# Read-only (start-up): servo_node, servo_timeout, command_rate; the others apply at once.
task_manager:
  ros__parameters:
    gestures:
      stop: [SG1]
      jog_x_pos: [SG2]
      jog_x_neg: [SG3]
      jog_y_pos: [SG4]
      jog_y_neg: [SG5]
      jog_z_pos: [SG6]
      jog_z_neg: [SG7]
      rotate_x_pos: [SG8]
      rotate_x_neg: [SG9]
      rotate_y_pos: [SG10]
      rotate_y_neg: [SG11]
      rotate_z_pos: [SG12]
      rotate_z_neg: [SG13]
      gripper_open: [DG1]
      gripper_close: [DG2]
      joystick: [DG3]
      save_target: [DG4]
      goto_target: [DG5]
      confirm: [SG14]
    confirm_commands: [gripper_open, gripper_close, goto_target]
    confirm_timeout: 3.0
    servo_node: iiwa_sim             # frames and speed limits come from this node's parameters
    servo_timeout: 60.0
    linear_frame: base
    angular_frame: tool
    linear_speed: 0.05
    angular_speed: 0.3
    jog_hold_time: 0.6
    stop_messages: 3
    command_rate: 50.0
    decision_timeout: 0.5            # s; a decision delivered later than this after it was published is dropped
    joystick_gain: 0.01
    joystick_deadband: 1.0
    joystick_max_speed: 0.1
    joystick_axes: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    hand_timeout: 0.2
    goto_gain: 2.0
    goto_angular_gain: 2.0
    goto_tolerance: 0.005
    goto_angular_tolerance: 0.02
    goto_timeout: 30.0
