# Short session (about 20-30 s) for tests and quick demos: static holds and
# dynamic gestures alternating, with idle pauses. Format: docs/streams.md.
name: short
subjects: [3, 4]
seed: 0
start: {position_cm: [90.0, -10.0, 10.0], yaw_deg: -80.0}
glove: {rate_hz: 100, jitter_ms: 1.0}
tracker: {rate_hz: 120, jitter_ms: 1.0, clock_offset_ms: 3.0}
transition: {duration_s: [0.4, 0.8], move_cm: [1.0, 5.0], turn_deg: [0.0, 10.0], rest_after_dynamic_s: [0.3, 0.5]}
noise: {glove_std: 1.0, position_std_cm: 0.05, angle_std_deg: 0.2}
tremor: {glove_std: 0.5, position_std_cm: 0.05, angle_std_deg: 0.1}
sequence:
  - {idle: 1.0}
  - {static: SG1, hold_s: 1.5}
  - {dynamic: DG3}
  - {static: SG5, hold_s: 1.5}
  - {dynamic: DG1}
  - {idle: 1.0}
  - {static: SG10, hold_s: 1.5, subject: 4}
  - {dynamic: DG7, subject: 4}
  - {static: SG19, hold_s: 1.5}
  - {dynamic: DG9}
  - {static: SG24, hold_s: 1.5}
  - {idle: 1.0}
