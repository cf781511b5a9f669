# Per-frame output of the segmentation node.
uint8 STATIC = 0
uint8 DYNAMIC = 1
# Stamp of the fused frame this state belongs to.
std_msgs/Header header
uint8 state
# Motion measures that drove the decision (normalised by their thresholds).
float64 velocity_ratio
float64 acceleration_ratio
uint32 seq
