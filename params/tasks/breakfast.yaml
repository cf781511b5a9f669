# Breakfast as a closed-loop task for the simulated operator (gesture-hri run operator, scripts/run_pipeline.sh
# --operator breakfast; format: docs/pipeline.md, "The simulated operator"). Goals are done in order; each is
# reached when the observed robot / scene satisfies it, or given up after its time limit (then the task fails).
# Positions in m in the robot base frame; `at.object` = that object's pose as /scene/<object>/pose shows it
# (`point: grasp` = its grasp point, `where: start` = where it was when the task began), plus `offset`.
# The gestures the operator performs are those params/task_manager.yaml maps to each command.
name: breakfast
gestures: params/task_manager.yaml
stream: breakfast                 # rates, clocks, noise, tremor, transitions and hold times of this scenario
operator:
  subject: 3                      # UC2017 static subject (synthetic data: the first synthetic subject)
  dg_subject: null                # DG performer (null: the scenario's mapping)
  rest_shape: SG24                # the hand's shape before the first gesture (unmapped)
  reaction_time_s: [0.3, 0.8]     # drawn once per run
  goal_timeout_s: 150.0
  moving_speed: 0.005             # m/s (or rad/s over 0.1 m): faster than this the robot counts as moving
# task_manager parameters of the run (run_pipeline.sh --operator applies them; --set overrides): one jog
# gesture moves the tool linear_speed x jog_hold_time = 3 cm or turns it 17 deg (the operator's step)
task_manager: {linear_speed: 0.03, angular_speed: 0.3, jog_hold_time: 1.0}
goals:
  - {name: lift to carry height, move: {position: [null, null, 0.41]}, tolerance: 0.015}
  - {name: above the cereal box, move: {at: {object: cereal_box, point: grasp}, axes: [x, y]}, tolerance: 0.015}
  - {name: down to the cereal box, move: {at: {object: cereal_box, point: grasp, offset: [0, 0, 0.01]}, axes: [z]},
     tolerance: 0.015}
  - {name: grasp the cereal box, gripper: close, object: cereal_box}
  - {name: lift the box, move: {position: [null, null, 0.41]}, tolerance: 0.015}
  - {name: over the bowl, move: {at: {object: bowl}, axes: [x, y]}, tolerance: 0.015}
  - {name: pour (tilt 90 deg), rotate: {axis: x, angle_deg: 90}, tolerance_deg: 10}
  - {name: tilt back, rotate: {axis: x, angle_deg: -90}, tolerance_deg: 10}
  - {name: back over the box's place, move: {at: {object: cereal_box, point: grasp, where: start}, axes: [x, y]},
     tolerance: 0.015}
  - {name: back on the table, move: {at: {object: cereal_box, point: grasp, where: start, offset: [0, 0, 0.005]},
     axes: [z]}, tolerance: 0.015}
  - {name: release, gripper: open}
  - {name: up, move: {position: [null, null, 0.41]}, tolerance: 0.015}
