# Per-frame ground truth of a composed stream (on its own topic).
uint8 IDLE = 0
uint8 STATIC = 1
uint8 DYNAMIC = 2
uint8 TRANSITION = 3
# Stamp of the glove frame it labels.
std_msgs/Header header
uint8 phase
# Gesture label ("" when idle or in transition), e.g. "SG5" or "DG3".
string label
# Index of the gesture in the scenario (-1 when none).
int32 gesture_index
# Fraction of the dynamic gesture elapsed at this frame (0..1), 0 otherwise.
float32 completion
string subject
