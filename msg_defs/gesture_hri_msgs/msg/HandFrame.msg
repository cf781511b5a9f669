# One fused hand frame at the glove rate: the glove frame plus the tracker frame
# nearest to it in time. header.stamp is the glove frame's sensor time.
std_msgs/Header header
# The 28 UC2017 channels: 0-2 position x y z, 3 yaw, 4 pitch, 5 roll (degrees,
# intrinsic Z-Y-X), 6-27 the 22 glove sensors. With a stale tracker, channels
# 0-5 hold NaN: fusion never invents tracker data.
float64[28] channels
# Sensor time of the tracker frame used (zero when none).
builtin_interfaces/Time tracker_stamp
# |glove stamp - tracker stamp| in seconds (NaN when no tracker frame).
float64 tracker_offset
# True when no tracker frame lies within the fusion node's staleness timeout.
bool tracker_stale
# Index of this frame in the fused stream, counting from 0.
uint32 seq
