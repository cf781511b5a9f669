# Decision node (gesture-hri run decision --ros-args --params-file params/decision.yaml).
# All of these can be changed while the node runs: gesture-hri param set decision tau_static 0.9
# Rule (docs/online.md): SG_t if p >= tau_static and motion static; DG_t if the full-gesture
# p >= tau_dynamic at the block's end; early commit of a dynamic gesture when the same class
# keeps an online score >= tau_early for early_frames consecutive frames, at least
# min_early_frames into the block. At most one decision per segment.
decision:
  ros__parameters:
    tau_static: 0.8
    tau_dynamic: 0.8
    tau_early: 0.9
    early_frames: 5
    min_early_frames: 10
    early_commit: true
