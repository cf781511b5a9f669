# Start or end of a dynamic block, or a static sample (first frame after a
# dynamic-to-static transition). DYNAMIC_ABORT: the open block ended without
# valid motion data (e.g. a tracker dropout); it must not be classified.
# DYNAMIC_NOISE: the open block was the motion measures' noise (the hand neither
# moved nor changed shape): it must not be classified, no static sample follows,
# and what came before it stands as if it had never opened.
# DYNAMIC_PAUSE: the open block's motion stopped; the block ends with `length`
# frames unless it moves again before DYNAMIC_END (a hint: the DG classifier
# classifies ahead, so the end's scores are ready when it comes; no decision).
uint8 DYNAMIC_START = 0
uint8 DYNAMIC_END = 1
uint8 STATIC_SAMPLE = 2
uint8 DYNAMIC_ABORT = 3
uint8 DYNAMIC_PAUSE = 4
uint8 DYNAMIC_NOISE = 5
# Stamp of the frame that produced the event.
std_msgs/Header header
uint8 event
# Identifier of the block (increments per dynamic block).
uint32 segment_id
# Stamp of the block's first frame.
builtin_interfaces/Time start_stamp
# Frames in the block so far (DYNAMIC_END: its full length).
uint32 length
# For STATIC_SAMPLE: the 28-channel frame that is the static sample.
float64[] frame
# For STATIC_SAMPLE: the largest glove-sensor change (raw units) from the frame
# pose_change_frames before the sample to the sample: a hand that changed shape
# as it came to rest holds a new pose, not the one its movement was made in.
float32 pose_change
