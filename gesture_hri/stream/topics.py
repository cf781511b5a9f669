"""Topic names, message types and frame ids of the sensor streams (live graph and bags)."""

GLOVE_TOPIC = "/glove/raw"
TRACKER_TOPIC = "/tracker/pose"
GROUND_TRUTH_TOPIC = "/ground_truth"

GLOVE_TYPE = "gesture_hri_msgs/msg/GloveFrame"
TRACKER_TYPE = "geometry_msgs/msg/PoseStamped"
GROUND_TRUTH_TYPE = "gesture_hri_msgs/msg/GroundTruth"

GLOVE_FRAME_ID = "glove"
TRACKER_FRAME_ID = "tracker_base"

STREAM_TOPICS = {
    GLOVE_TOPIC: GLOVE_TYPE,
    TRACKER_TOPIC: TRACKER_TYPE,
    GROUND_TRUTH_TOPIC: GROUND_TRUTH_TYPE,
}
