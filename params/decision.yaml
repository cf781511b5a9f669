# Decision node (gesture-hri run decision --ros-args --params-file params/decision.yaml).
# All of these can be changed while the node runs: gesture-hri param set decision tau_static 0.9
# Rule (docs/online.md): SG_t if p >= tau_static and motion static; DG_t if the full-gesture
# p >= tau_dynamic at the block's end; early commit of a dynamic gesture when the same class
# keeps an online score >= tau_early for early_frames consecutive frames, at least
# min_early_frames into the block. At most one decision per segment.
# Written by `gesture-hri calibrate --decision` (grid search, early commits >= 95 % correct) for bench/online.py's held-out models (make_deployable,
# static subjects 6-7 held out), static model
# refitted without each stream's subjects, on: default (seed 10, subjects [1, 2], DG subjects [101, 102], 87 s); default (seed 11, subjects [2, 3], DG subjects [102, 103], 88 s); default (seed 12, subjects [3, 4], DG subjects [103, 104], 86 s); default (seed 13, subjects [4, 5], DG subjects [104, 101], 88 s); default (seed 14, subjects [5, 1], DG subjects [101, 102], 89 s).
# Event F1 on these streams 0.729 (precision 0.861, recall 0.633), no early commits.
# Re-run after retraining the models: the scores' scale depends on the model.
decision:
  ros__parameters:
    tau_static: 0.35
    tau_dynamic: 0.8
    tau_early: 0.9
    early_frames: 5
    min_early_frames: 10
    early_commit: false
