# DG classifier node (gesture-hri run dg_classifier --ros-args --params-file params/dg_classifier.yaml).
dg_classifier:
  ros__parameters:
    models_dir: models            # written by `gesture-hri train --out models`
    buffer_frames: 64             # recent frames kept to step a block from its first frame (> detection lag)
    min_excursion_cm: 6.5         # a block is scored only once the hand moved this far from its start (docs/online.md,
    #                               "Transition rejection"); training samples move 8 cm or this, the larger (above 8: retrain)
    final_online_weight: 0.25     # weight of the online model in a block's final scores (0: full-gesture model alone)
    full_lead_crops: [0, 15, 30, 45]  # frames left out of a block's start, one crop each: full-gesture scores = mean over crops
    full_motion_crop: false       # true: the full-gesture model scores the block's fast movement only (docs/online.md,
    #                               "Motion crop"); with it set full_lead_crops: [0], and retrain (`gesture-hri train`
    #                               cuts its segmented training blocks the same way)
    torch_threads: 1              # intra-op threads of the DG networks (a second one doubles the CPU for the same time)
