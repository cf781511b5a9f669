"""Robot side of gesture_hri, plain Python (no ROS).

- :mod:`model`: Pinocchio model of the arm (URDF from pybullet_data or example-robot-data).
- :mod:`status`: servo status codes (same values as gesture_hri_msgs/ServoStatus).
- :mod:`jog_controller`: Cartesian jog -> joint motion (damped least squares, all limits).
- :mod:`scene`: the breakfast scene as simple shapes.
- :mod:`simulation`: pybullet world (arm, scene, grasp constraint, camera).
- :mod:`task_logic`: gesture label -> robot command state machine.
- :mod:`breakfast`: the scripted breakfast operator and its end-state check.
"""
