# Decision node (gesture-hri run decision --ros-args --params-file params/decision.yaml).
# All of these can be changed while the node runs: gesture-hri param set decision tau_static 0.9
# Rule (docs/online.md): SG_t if p >= tau_static and motion static; DG_t if the full-gesture
# p >= tau_dynamic at the block's end; early commit of a dynamic gesture when the same class
# keeps an online score >= tau_early for early_frames consecutive frames, at least
# min_early_frames into the block; the non-gesture class NG is never accepted. At most one
# decision per segment; the static sample right after a classified dynamic block, accepted or
# rejected (perhaps only its end pose), only after end_pose_dwell_s still.
# Written by `gesture-hri calibrate --decision` (grid search, early commits >= 95 % correct) for bench/online.py's held-out models (make_deployable,
# static subjects 6-7 held out; DG with movement-epenthesis augmentation), static model
# refitted without each stream's subjects, on: default (seed 10, subjects [1, 2], DG subjects [101, 102], 92 s); default (seed 11, subjects [2, 3], DG subjects [102, 103], 97 s); default (seed 12, subjects [3, 4], DG subjects [103, 104], 94 s); default (seed 13, subjects [4, 5], DG subjects [104, 101], 94 s); default (seed 14, subjects [5, 1], DG subjects [101, 102], 94 s).
# Event F1 on these streams 0.747 (precision 0.688, recall 0.819), 31 early commits, 100 % correct.
# Re-run after retraining the models: the scores' scale depends on the model.
decision:
  ros__parameters:
    tau_static: 0.35
    tau_dynamic: 0.7
    tau_early: 0.99
    early_frames: 40
    min_early_frames: 10
    early_commit: true
    end_pose_dwell_s: 1.5
