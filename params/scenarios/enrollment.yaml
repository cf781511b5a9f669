# Guided enrolment session (`gesture-hri enroll --live --prompts enrollment`): every static
# gesture SG1-SG24 and every dynamic gesture DG1-DG10 twice, in a shuffled order, short
# holds and a short rest after each dynamic gesture; about 2 min 15 s (must stay <= 3 min,
# checked by test/test_enroll_session.py). Also a `compose` scenario (docs/streams.md):
# the prompt schedule takes the middle of every duration range (docs/online.md, "Enrolment").
name: enrollment
subjects: [7]                 # performer when composed as a stand-in recording (tests)
seed: 0
start: {position_cm: [90.0, -10.0, 10.0], yaw_deg: -80.0}
glove: {rate_hz: 100, jitter_ms: 1.0}
tracker: {rate_hz: 120, jitter_ms: 1.0, clock_offset_ms: 3.0}
transition: {duration_s: 0.6, move_cm: [1.0, 5.0], turn_deg: [0.0, 10.0], rest_after_dynamic_s: 0.5}
noise: {glove_std: 1.0, position_std_cm: 0.05, angle_std_deg: 0.2}
tremor: {glove_std: 0.5, position_std_cm: 0.05, angle_std_deg: 0.1}
hold_s: 1.2
sequence:
  - {idle: 3.0}                 # countdown before the first prompt
  - repeat: 2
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
  - {idle: 1.0}
