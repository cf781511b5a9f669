# SYNTHETIC dynamic gestures DG1-DG10: the definitions gesture_hri.data.synthetic
# uses to generate stand-in DG10 data. These are NOT the UC2017 recordings (which
# are not available here); they follow the paper's description of the library:
# DG1-DG6 are made with the open hand and mostly move one way and come back (the
# second half of DG1 resembles the first half of DG2), DG7-DG10 also change the
# hand shape. See docs/data.md.
#
# Frames: local frame of the user {L}: x forward, y left, z up, origin at the
# gesture's first frame; the generator rotates {L} by the user's heading (yaw)
# and places it at a random world position. Units as in the UC2017 files:
# position cm, angles degrees, time seconds, glove raw 0-255.

rate_hz: 100.0            # glove rate = DG frame rate
tracker_rate_hz: 120.0    # tracker frames are under-sampled to the glove clock (nearest in time)
frames: [20, 224]         # sample length limits (frames), as in the release

# Hand shapes come from the real static data: a gesture names SG classes, the
# generator draws real SG frames of those classes (from the real subject assigned
# to each synthetic subject) and interpolates their glove channels.
# SG19 has the lowest mean glove reading (open hand), SG7 the highest (fist),
# SG2 flexes middle/ring/little fingers with the index straight (pointing).

subject:                  # drawn once per synthetic subject
  amplitude_log_sd: 0.25        # lognormal scale of all motion amplitudes
  speed_log_sd: 0.25            # lognormal scale of all durations
  style_rotation_deg: 20.0      # random tilt of the subject's motion axes (sd, about a random axis)
  style_anisotropy_sd: 0.20     # per-axis scale of the subject's motions
  glove_offset_sd: 6.0          # per-sensor offset (raw units)
  glove_gain_sd: 0.05           # per-sensor gain around 1
  tremor_cm: [0.05, 0.30]       # physiological tremor amplitude range
  tremor_hz: [7.0, 11.0]
  pitch_deg: [20.0, 12.0]       # hand pitch, mean and sd, in {L}
  roll_deg: [-85.0, 20.0]       # hand roll, mean and sd (palm facing sideways)
  yaw_offset_sd_deg: 15.0       # hand yaw relative to the heading

world:                    # drawn once per sample: where and facing what the user stands
  heading_deg: [-180.0, 180.0]
  position_cm:
    x: [55.0, 125.0]
    y: [-80.0, 75.0]
    z: [-65.0, 50.0]

sample:                   # drawn once per sample
  amplitude_log_sd: 0.30
  duration_log_sd: 0.30
  timing_jitter: 0.12           # relative jitter of each segment's duration
  waypoint_jitter: 0.25         # per-waypoint displacement, in units of the amplitude
  hand_change_jitter: 0.10      # jitter of the hand-shape change start/end fractions
  epenthesis_probability: 0.5   # sample starts with the transition from the previous hand shape
  epenthesis_fraction: [0.04, 0.15]
  hand_change_reach: [0.6, 1.0]  # fraction of the way to the end shape the hand gets
  yaw_jitter_deg: 8.0           # per-sample hand yaw relative to the subject's habit
  pitch_jitter_deg: 6.0
  roll_jitter_deg: 10.0

noise:
  position_cm: 0.05
  angle_deg: 0.3
  glove: 1.5

gestures:
  DG1:
    description: open hand, move right and come back
    duration_s: 0.9
    amplitude_cm: 22.0
    path: [[0, -1, 0], [0, 0, 0]]
    hand: {start: SG19, end: SG19}
  DG2:
    description: open hand, move left and come back (its first half moves like DG1's second half)
    duration_s: 0.9
    amplitude_cm: 22.0
    path: [[0, 1, 0], [0, 0, 0]]
    hand: {start: SG19, end: SG19}
  DG3:
    description: open hand, push forward and come back
    duration_s: 0.9
    amplitude_cm: 20.0
    path: [[1, 0, 0], [0, 0, 0]]
    hand: {start: SG19, end: SG19}
  DG4:
    description: open hand, raise and come back down
    duration_s: 0.9
    amplitude_cm: 20.0
    path: [[0, 0, 1], [0, 0, 0]]
    hand: {start: SG19, end: SG19}
  DG5:
    description: open hand, lower and come back up
    duration_s: 0.9
    amplitude_cm: 20.0
    path: [[0, 0, -1], [0, 0, 0]]
    hand: {start: SG19, end: SG19}
  DG6:
    description: open hand, wave right-left-right and back to the middle, wrist rolling
    duration_s: 1.4
    amplitude_cm: 14.0
    path: [[0, -1, 0], [0, 1, 0], [0, -1, 0], [0, 0, 0]]
    rotation_deg: [[0, 0, -15], [0, 0, 15], [0, 0, -15], [0, 0, 0]]   # (yaw, pitch, roll) added at each waypoint
    hand: {start: SG19, end: SG19}
  DG7:
    description: grab, reach forward closing the hand into a fist and pull back
    duration_s: 1.1
    amplitude_cm: 20.0
    path: [[1, 0, 0], [0, 0, 0]]
    hand: {start: SG19, end: SG7, change: [0.25, 0.6]}
  DG8:
    description: release, reach forward opening the fist and pull back (DG7's motion, reverse hand change)
    duration_s: 1.1
    amplitude_cm: 20.0
    path: [[1, 0, 0], [0, 0, 0]]
    hand: {start: SG7, end: SG19, change: [0.25, 0.6]}
  DG9:
    description: point, form a pointing hand and sweep right and back (DG1's motion)
    duration_s: 1.1
    amplitude_cm: 22.0
    path: [[0, -1, 0], [0, 0, 0]]
    hand: {start: SG19, end: SG2, change: [0.0, 0.4]}
  DG10:
    description: point, form a pointing hand and sweep left and back (DG2's motion)
    duration_s: 1.1
    amplitude_cm: 22.0
    path: [[0, 1, 0], [0, 0, 0]]
    hand: {start: SG19, end: SG2, change: [0.0, 0.4]}
