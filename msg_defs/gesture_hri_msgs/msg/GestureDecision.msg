# A gesture accepted by the decision node.
uint8 STATIC = 0
uint8 DYNAMIC = 1
# Stamp of the frame that triggered the decision.
std_msgs/Header header
uint8 kind
string label
float32 score
uint32 segment_id
# True when a dynamic gesture was committed before its block ended.
bool early
uint32 elapsed_frames
# The publisher's clock when the decision was published (zero: not set). A consumer drops a
# decision that reaches it too late to act on (task_manager's decision_timeout).
builtin_interfaces/Time decided_at
