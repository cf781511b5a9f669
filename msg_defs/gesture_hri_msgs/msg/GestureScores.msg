# Per-class scores from a gesture classifier.
uint8 STATIC = 0
uint8 DYNAMIC = 1
# Stamp of the frame the scores were computed on.
std_msgs/Header header
uint8 kind
# Class names, in the order of scores.
string[] class_names
# Class probabilities, summing to 1; empty in a final of a block left unscored
# (it moved too little to be a dynamic gesture).
float32[] scores
uint32 segment_id
# Frames of the gesture seen so far (dynamic), 1 for static.
uint32 elapsed_frames
# True for the full-gesture classification at block end.
bool final
# True for the full-gesture classification of an open block as it would end at a pause
# of its motion (final false): the decision may take it there.
bool pause
# Name of the model that produced the scores.
string model
