"""Robot side of gesture_hri, plain Python (no ROS).

- :mod:`model`: Pinocchio model of the arm (URDF from pybullet_data or example-robot-data).
- :mod:`status`: servo status codes, our own (same values as gesture_hri_msgs/ServoStatus).
- :mod:`servo_interface`: frame names and speed limits shared by the task manager and the servo.
- :mod:`jog_controller`: Cartesian jog -> joint motion (damped least squares, all limits).
- :mod:`rejections`: rejected commands counted by cause, with a log budget per cause.
- :mod:`scene`: the breakfast scene as simple shapes.
- :mod:`simulation`: pybullet world (arm, scene, grasp constraint, camera).
- :mod:`task_logic`: gesture label -> robot command state machine.
- :mod:`breakfast`: the scripted breakfast operator and its end-state check.
"""
