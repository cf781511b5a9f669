# Decision node (gesture-hri run decision --ros-args --params-file params/decision.yaml).
# All of these can be changed while the node runs: gesture-hri param set decision tau_static 0.9
# Rule (docs/online.md): SG_t if p >= tau_static and motion static; DG_t if the block's final
# p >= tau_dynamic at its end (full-gesture and online scores fused, dg_classifier's
# final_online_weight); early commit of a dynamic gesture when the same class keeps an online
# score >= tau_early for early_frames consecutive frames, at least min_early_frames into the
# block; at a pause of the block's motion, DG_t if the block's final p as it would end there
# >= tau_pause (pause_commit; if the block then runs on, its final may name a second gesture); the
# non-gesture class NG is never accepted (its full-gesture score weighted by non_gesture_weight
# first), nor a block shorter than min_final_frames (a return; not fitted). At most one decision
# per segment otherwise; the
# static sample right after a classified dynamic block, accepted or rejected (perhaps only its
# end pose), only after end_pose_dwell_s still - after a rejected block at once if the hand
# changed shape by new_pose_change (raw glove units) as it came to rest (a new pose); after an
# accepted one only if it is such a new pose (the gesture's end pose is never a command).
# Written by `gesture-hri calibrate --decision --subjects 1 2 3 4 --seeds 10 11 12 13 14
# --online-weight 0.5` (grid search, early commits >= 95 % correct) for models trained as
# `gesture-hri train --exclude-subjects 5 6 7` (segmented streams, NG class, 12 synthetic DG
# performers x 11 per class; the base of
# bench/online.py's enrolment section, whose users 5-7 stay unseen), static model refitted
# without each stream's subjects, on: default (seed 10, subjects [1, 2], DG subjects [101, 102], 92 s);
# default (seed 11, subjects [2, 3], DG subjects [102, 103], 97 s); default (seed 12, subjects [3, 4],
# DG subjects [103, 104], 94 s); default (seed 13, subjects [4, 1], DG subjects [104, 101], 94 s);
# default (seed 14, subjects [1, 2], DG subjects [101, 102], 94 s). DG subjects: the composer's
# synthetic set (seed 1), unseen by the DG models (seed 0).
# Event F1 on these streams 0.834 (precision 0.894, recall 0.781), 15 early commits, 100 % correct
# (2026-12-17, before new_pose_change; the models of 6 DG performers x 22 before: F1 0.837 with
# early_frames 20).
# Re-run after retraining the models: the scores' scale depends on the model.
# new_pose_change (added 2026-12-17, same calibration streams, models retrained the same way,
# the exemption after rejected blocks only): event F1 0.844 / 0.863 / 0.865 / 0.865 / 0.862 /
# 0.859 for 256 (always the dwell) / 10 / 15 / 20 / 25 / 40 at the thresholds below; 20 (the
# calibration's tie-break keeps the larger). A full re-run on those models picks tau_dynamic 0.4;
# on the unseen users of bench/online.py that adds wrong decisions and no right ones, so 0.6
# stays.
# tau_pause (added 2026-12-18, the same streams and models, the others as below): event F1 0.865
# with no decisions at pauses, 0.863 / 0.865 / 0.865 / 0.865 for 0.6 / 0.7 / 0.8 / 0.9; 0.9 (the
# tie-break keeps the conservative end, as calibrate's grid does); with a merged block's second gesture
# decided at its end too: 0.863 / 0.865 / 0.865 / 0.865 again.
# tau_dynamic 0.6 -> 0.3 (2026-12-24, models trained on 24 segmented streams instead of 4, 2-core
# VM): a full re-run of the calibration above on those models picks tau_dynamic 0.3 (event F1
# 0.885) with early commits off; they stay on as below (a DG is classified while it happens), at
# the same F1 on the unseen users of bench/online.py's enrolment section (0.946, DG 127 of 135,
# 1 of 243 transitions accepted; 0.939, DG 121 at 0.6; on six streams per user, seeds 31-36: 0.939,
# DG 252 of 270, 5 of 484). With the non-gesture class trained on six times as many blocks a
# transition's top class is NG: a low threshold no longer takes them. 0.3 is the lowest tau_dynamic
# of calibrate's grid; the re-run left tau_static, new_pose_change and tau_pause as they were.
# tau_dynamic 0.3 -> 0.5 (2026-12-24, the models retrained with fusion's `preceding` policy, the
# new default): the same full re-run picks 0.5 (event F1 0.875 on its streams; early commits off
# there, kept on as above). On bench/online.py's enrolment section (none / 1 / 2 per class, six
# streams per user) 0.3 -> 0.5: users 5-7 F1 0.937 / 0.945 / 0.954 -> 0.939 / 0.945 / 0.956, DG
# 250 / 255 / 254 -> 249 / 252 / 252 of 270, transitions 7 / 6 / 6 -> 6 / 6 / 4 of 484; with
# performers 121-123 (--dg-offset 8) F1 0.933 / 0.945 / 0.949 -> 0.934 / 0.945 / 0.948, DG 246 /
# 245 / 250 -> 243 / 240 / 246, transitions 5 / 8 / 6 -> 3 / 6 / 5 of 488: the same F1, fewer
# transitions taken, a few DGs fewer.
# Re-runs (2026-12-24): with min_final_frames 70 (17:03 UTC; event F1 0.877 on its streams) and with
# the SG model on glove + pitch + the hand's up direction (18:25 UTC; F1 0.891): the same thresholds.
# tau_dynamic 0.5 -> 0.3 (2026-12-24 21:10 UTC, dg_full extra trees with sharpened votes and
# final_online_weight 0.25, docs/recognition.md "Extra trees for dg_full"): the same full re-run
# (--online-weight 0.25) picks 0.3, event F1 0.901 on its streams (0.879 with the extra trees at 0.5
# final weight, unsharpened; 0.891 with the ANN + LR before); the other thresholds unchanged. On
# bench/online.py's enrolment section (none / 1 / 2 per class): performers 121-123 (the set options
# are chosen on) tau 0.5 -> 0.3: DG 250 / 248 / 249 -> 253 / 250 / 254 of 270, F1 0.950 / 0.953 /
# 0.959 -> 0.951 / 0.953 / 0.961, transitions 0 -> 1 / 0 / 0 of 488; 113-115: DG 245 / 246 / 247 ->
# 247 / 248 / 251, F1 0.942 / 0.949 / 0.958 -> 0.941 / 0.948 / 0.959, transitions 0 / 2 / 2 -> 2 / 2 / 2.
# 0.3 is the lowest tau_dynamic of calibrate's grid (as in the first re-fit above); with the grid taken
# down to 0.15 (one-off, 22:33 UTC) the F1 is the same 0.901 at 0.15 (ties keep the grid's first):
# 0.3 is the most conservative of the equal ones. Re-run it with
# --online-weight 0.25 (params/dg_classifier.yaml's weight since then), not the 0.5 of the command above.
# new_pose_change 15 (one-off, 2026-12-25 00:25 UTC, these models): it ties with 20 on the calibration
# streams (F1 0.901) and adds F1 0.002-0.003 on bench/online.py's enrolment streams (2-3 static gestures
# held after a transition; both performer sets, none and 2 per class, no false activation), but the end
# poses of dynamic gestures reach 20.6 / 29.2 there / on the calibration streams (docs/online.md, "A new
# hand shape needs no dwell"): a rejected gesture's end pose must not become a command, so 20 stays.
# non_gesture_weight 0.5 (added 2026-12-25): NG's score in a block's full-gesture scores (at a pause or
# its end) weighted before the rule takes the top class. The calibration above (--online-weight 0.25,
# models `train --exclude-subjects 5 6 7`, 11:21 UTC) searches it last (1 / 0.5 / 0.3 / 0.15, the rest
# fixed) and picks 0.5: event F1 0.910 on its streams (0.908 at 1; the chosen set's own F1, both kinds
# replayed together, which calibrate reports since; its other thresholds as below, early commits off there
# as before). Why: an unseen performer's DG3 / DG7 whose final names NG first
# (0.5-0.8, the gesture second) was rejected; a transition's NG is near 1. On bench/online.py's
# enrolment streams (the same bases, enrolled models and streams, only this weight changed; 2026-12-25
# 11:22-11:32 UTC), none / 2 per class: users 1-7 with one base each (performers 113-119) F1 0.947 /
# 0.966 -> 0.947 / 0.967, DG 581 / 593 -> 581 / 597 of 630, transitions 2 / 2 of 1134 unchanged; users
# 5-7 with 113-115 DG 247 / 257 -> 248 / 258 of 270, F1 0.941 / 0.967 -> 0.941 / 0.968; with 121-123 all
# unchanged (DG 253 / 255). At 0.15 (113-115) 261 of 270 after enrolment, but 4 transitions instead of 2.
decision:
  ros__parameters:
    tau_static: 0.25
    tau_dynamic: 0.3
    tau_pause: 0.9
    tau_early: 0.995
    early_frames: 40
    min_early_frames: 10
    early_commit: true
    pause_commit: true
    end_pose_dwell_s: 1.5
    new_pose_change: 20.0
    non_gesture_weight: 0.5
    min_final_frames: 70  # not fitted: a shorter block's full-gesture scores never decide (docs/online.md, "Returns")
