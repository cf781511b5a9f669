# Default composed session (about 90 s): every static gesture SG1-SG24 and
# every dynamic gesture DG1-DG10 of subjects 3 and 4, in a shuffled order, with
# idle pauses. Format: docs/streams.md.
name: default
subjects: [3, 4]              # static-data subjects whose recorded gestures are used
seed: 0
synthetic_seed: 1             # seed of the synthetic DG set when no DG10 file exists
start: {position_cm: [90.0, -10.0, 10.0], yaw_deg: -80.0, time_s: 1700000000.0}
glove: {rate_hz: 100, jitter_ms: 1.0}
tracker: {rate_hz: 120, jitter_ms: 1.0, clock_offset_ms: 3.0}
transition: {duration_s: [0.4, 0.8], move_cm: [1.0, 5.0], turn_deg: [0.0, 10.0], home_pull: 0.5, rest_after_dynamic_s: [0.3, 0.6]}
noise: {glove_std: 1.0, position_std_cm: 0.05, angle_std_deg: 0.2}
tremor: {glove_std: 0.5, position_std_cm: 0.05, angle_std_deg: 0.1, cutoff_hz: 2.0}
hold_s: [1.0, 2.0]            # default static hold duration
sequence:
  - {idle: 1.0}
  - repeat: 1
    shuffle: true
    items:
      - {static: SG1}
      - {static: SG2}
      - {static: SG3}
      - {static: SG4}
      - {static: SG5}
      - {static: SG6}
      - {static: SG7}
      - {static: SG8}
      - {static: SG9}
      - {static: SG10}
      - {static: SG11}
      - {static: SG12}
      - {static: SG13}
      - {static: SG14}
      - {static: SG15}
      - {static: SG16}
      - {static: SG17}
      - {static: SG18}
      - {static: SG19}
      - {static: SG20}
      - {static: SG21}
      - {static: SG22}
      - {static: SG23}
      - {static: SG24}
      - {dynamic: DG1}
      - {dynamic: DG2}
      - {dynamic: DG3}
      - {dynamic: DG4}
      - {dynamic: DG5}
      - {dynamic: DG6}
      - {dynamic: DG7}
      - {dynamic: DG8}
      - {dynamic: DG9}
      - {dynamic: DG10}
  - {idle: [0.5, 1.5]}
  - repeat: 1
    shuffle: true
    items:
      - {static: SG1, hold_s: 1.5}
      - {static: SG5, hold_s: 1.5}
      - {static: SG10, hold_s: 1.5}
      - {static: SG19, hold_s: 1.5}
      - {dynamic: DG1}
      - {dynamic: DG3}
      - {dynamic: DG5}
      - {dynamic: DG7}
      - {dynamic: DG9}
      - {idle: 1.0}
  - {idle: 1.0}
