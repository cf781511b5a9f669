# Segmentation node (gesture-hri run segmentation --ros-args --params-file params/segmentation.yaml).
# Written by `gesture-hri calibrate` (differential evolution, seed 0) on: default (seed 10, 89 s), default (seed 11, 90 s).
# Frame accuracy on these streams 98.86 %, over-segmentation 0.52 %, under-segmentation 0.62 % (the default
# scenario had no pause after dynamic gestures then).
# static_sample_frames 5 (the mean of the first 5 still frames): event F1 of `calibrate --decision` on
# the calibration streams 0.747 / 0.745 / 0.749 / 0.747 for 1 / 3 / 5 / 9 frames; 5 was set by hand afterwards.
# Units: cm/s, cm/s^2, raw/s, raw/s^2 per frame at frame_rate_hz; lengths in frames. See docs/online.md.
segmentation:
  ros__parameters:
    position_velocity: 1.7651647761709113
    position_acceleration: 2127.5073573890263
    glove_velocity: 51.62253638315976
    glove_acceleration: 24287.71406751063
    window: 15
    frame_rate_hz: 100.0
    min_dynamic_frames: 10
    min_static_frames: 11
    margin_frames: 2
    static_sample_frames: 5
