# Breakfast by gestures (scripts/demo.sh): the moves of gesture_hri.robot.breakfast — up, over
# the cereal box, down, grasp + confirm, lift, over the bowl, pour (tool x +100 deg), back, over
# the box's place, down, release + confirm, up — as a composed gesture stream. Labels follow
# params/task_manager.yaml: SG6/SG7 jog z+/z-, SG2/SG3 x+/x-, SG4/SG5 y+/y-, SG8/SG9 rotate
# about tool x +/-, DG2 gripper close, DG1 gripper open, SG14 confirm. The demo runs the task
# manager with linear_speed 0.03 m/s, angular_speed 0.3 rad/s and jog_hold_time 1.0 s, so each
# jog gesture moves the tool 3 cm (or turns it 17 deg): a move is that gesture repeated.
# Start: tool at (0.58, 0.00, 0.32) m; box grasp point (0.55, -0.25, 0.21); bowl (0.60, 0.12).
name: breakfast
subjects: [3, 4]
seed: 7
start: {position_cm: [90.0, -10.0, 10.0], yaw_deg: -80.0}
glove: {rate_hz: 100, jitter_ms: 1.0}
tracker: {rate_hz: 120, jitter_ms: 1.0, clock_offset_ms: 3.0}
transition: {duration_s: [0.5, 0.7], move_cm: [2.0, 4.0], turn_deg: [0.0, 5.0], rest_after_dynamic_s: [0.3, 0.5]}
noise: {glove_std: 1.0, position_std_cm: 0.05, angle_std_deg: 0.2}
tremor: {glove_std: 0.5, position_std_cm: 0.05, angle_std_deg: 0.1}
hold_s: [1.2, 1.4]
sequence:
  - {idle: 1.0}
  - {static: SG24}                                # opening hand shape (unmapped: no command)
  - {repeat: 3, items: [{static: SG6}]}           # up 9 cm (z 0.41)
  - {repeat: 1, items: [{static: SG3}]}           # x -3 cm (0.55)
  - {repeat: 8, items: [{static: SG5}]}           # y -24 cm (-0.24)
  - {repeat: 7, items: [{static: SG7}]}           # down 21 cm (z 0.20): at the grasp point
  - {dynamic: DG2}                                # gripper close ...
  - {static: SG14}                                # ... confirmed
  - {repeat: 7, items: [{static: SG6}]}           # lift 21 cm
  - {repeat: 2, items: [{static: SG2}]}           # x +6 cm (0.61)
  - {repeat: 12, items: [{static: SG4}]}          # y +36 cm (0.12): over the bowl
  - {repeat: 6, items: [{static: SG8}]}           # pour: tool x +103 deg
  - {repeat: 6, items: [{static: SG9}]}           # and back
  - {repeat: 12, items: [{static: SG5}]}          # y -36 cm
  - {repeat: 2, items: [{static: SG3}]}           # x -6 cm
  - {repeat: 7, items: [{static: SG7}]}           # down 21 cm
  - {dynamic: DG1}                                # gripper open ...
  - {static: SG14}                                # ... confirmed
  - {repeat: 3, items: [{static: SG6}]}           # up 9 cm
  - {static: SG1}                                 # stop
  - {idle: 1.0}
