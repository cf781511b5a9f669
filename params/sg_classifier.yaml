# SG classifier node (gesture-hri run sg_classifier --ros-args --params-file params/sg_classifier.yaml).
sg_classifier:
  ros__parameters:
    models_dir: models            # written by `gesture-hri train --out models`
