"""Gesture recognition core: feature pipelines, classifiers, training and evaluation.

Plain Python (numpy / scipy / scikit-learn / torch); no ROS. See docs/recognition.md.
"""
