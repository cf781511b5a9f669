"""ROS 2 nodes: thin adapters around the gesture_hri core library.

``NODES`` maps each node's executable name (``ros2 run gesture_hri <name>``) to its
``module:function`` entry point; setup.py installs one console script per entry.
"""

NODES = {
    "glove_driver": "gesture_hri.nodes.glove_driver:main",
    "tracker_driver": "gesture_hri.nodes.tracker_driver:main",
    "fusion": "gesture_hri.nodes.fusion:main",
    "iiwa_sim": "gesture_hri.nodes.iiwa_sim:main",
    "task_manager": "gesture_hri.nodes.task_manager:main",
    "segmentation": "gesture_hri.nodes.segmentation:main",
    "sg_classifier": "gesture_hri.nodes.sg_classifier:main",
    "dg_classifier": "gesture_hri.nodes.dg_classifier:main",
    "decision": "gesture_hri.nodes.decision:main",
    "operator": "gesture_hri.nodes.operator:main",
}
