"""The node graph of scripts/run_pipeline.sh, plain Python (no ROS).

- :mod:`config`: params/pipeline.yaml, validated, and each node's command line.
- :mod:`summary`: what a run recorded, scored against ground truth.
- :mod:`plots`: the trajectory and gesture-timeline plot of a run.
"""
