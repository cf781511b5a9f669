# One raw data-glove frame (CyberGlove II, 22 bend sensors, 100 Hz).
# header.stamp is the sensor time of the frame; header.frame_id the glove's name.
std_msgs/Header header
# Raw sensor values, 0..255, proportional to the bend angle (UC2017 channel order).
float64[22] sensors
