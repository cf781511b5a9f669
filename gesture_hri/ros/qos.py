"""QoS profiles of the graph, following ros2/demos.

- ``SENSOR``: high-rate sensor streams (glove, tracker, fused frames, motion
  state, per-frame scores): best effort, keep last, like ``qos_profile_sensor_data``
  but deep enough (200) to absorb a scheduling hiccup of a second at 120 Hz, or of
  a fraction of a second when replaying faster than real time.
- ``RELIABLE``: events, decisions and commands: reliable, keep last 50.
- ``LATCHED``: state topics a late joiner must see: reliable + transient local.
- ``EVENT_LOG``: a record of events a subscriber must see whole even when it matched the
  publisher after the first ones (the operator's events): reliable + transient local, keep
  the last 1000.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

RELIABLE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=50,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

EVENT_LOG = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
