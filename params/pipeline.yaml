# The node graph that scripts/run_pipeline.sh starts (one process per node, in this order).
# Per node: `params` = its parameter file (relative to the repository root; omit when the
# node has none), `models: true` = gets `-p models_dir:=<--models DIR>`, and the topics it
# publishes / subscribes to: the graph counts as up when every one of them is matched
# (docs/pipeline.md). The drivers start last, once the graph is up, with a common start_at.
# `groups`: with `scripts/run_pipeline.sh --composed` the nodes of each group run in one process
# (`gesture-hri run-group`, one executor), constructed in the order listed here; `intra_process: true`
# hands the messages between them over in the process (run-group --intra-process; docs/pipeline.md),
# not for a group whose nodes call each other's services (task_manager calls iiwa_sim's).
nodes:
  - name: iiwa_sim
    params: params/iiwa_sim.yaml
    publishes: [/joint_states, /tool_pose, /servo/status, /gripper/grasped]
    subscribes: [/servo/twist_cmd, /gripper/command]
  - name: task_manager
    params: params/task_manager.yaml
    publishes: [/servo/twist_cmd, /gripper/command, /task/state]
    subscribes: [/gesture/decision, /hand/frame, /tool_pose]
  - name: decision
    params: params/decision.yaml
    publishes: [/gesture/decision]
    subscribes: [/gesture/static_scores, /gesture/dynamic_scores, /segment/events, /motion/state]
  - name: sg_classifier
    params: params/sg_classifier.yaml
    models: true
    publishes: [/gesture/static_scores]
    subscribes: [/segment/events]
  - name: dg_classifier
    params: params/dg_classifier.yaml
    models: true
    publishes: [/gesture/dynamic_scores]
    subscribes: [/hand/frame, /segment/events]
  - name: segmentation
    params: params/segmentation.yaml
    publishes: [/motion/state, /segment/events]
    subscribes: [/hand/frame]
  - name: fusion
    publishes: [/hand/frame]
    subscribes: [/glove/raw, /tracker/pose]
drivers:
  - name: glove_driver
    publishes: [/glove/raw, /ground_truth]
  - name: tracker_driver
    publishes: [/tracker/pose]
operator:   # run_pipeline.sh --operator TASK: the simulated operator in place of the drivers
  name: operator
  publishes: [/glove/raw, /tracker/pose, /ground_truth, /operator/events]
  subscribes: [/tool_pose, /task/state, /gripper/grasped]
groups:
  recognition: {nodes: [fusion, segmentation, sg_classifier, dg_classifier, decision], intra_process: true}
  robot: [iiwa_sim, task_manager]
