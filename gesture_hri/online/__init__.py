"""Online recognition logic shared by the nodes and the offline scorer, plain Python (no ROS).

- :mod:`motion`: velocities and accelerations over a sliding window.
- :mod:`segmentation`: static / dynamic blocks of a fused stream; :mod:`calibration` fits its thresholds.
- :mod:`dynamic_block`: online classification of a dynamic block from its first frame.
- :mod:`decision`: the thresholded decision rule; :mod:`decision_calibration` fits its thresholds.
- :mod:`pipeline`: segmentation -> classifiers -> decision in one process, on :mod:`offline` streams.
- :mod:`scoring`: gesture-by-gesture scoring of decisions against ground truth.
- :mod:`params_file`: ROS 2 parameter files read and written without ROS.
"""
