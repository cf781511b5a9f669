# SYNTHETIC static gestures SG1-SG24: the definitions gesture_hri.data.synthetic_static
# uses to generate a stand-in static set when the UC2017 SG24 files are not on the
# machine. These are NOT the UC2017 recordings and not their hand shapes: they are
# designed hand poses (finger flexions, thumb, spread, wrist) read through a model of
# the 22-sensor glove. See docs/data.md.
#
# Consistency with the SYNTHETIC dynamic gestures (params/dg10_gestures.yaml), which
# use these classes as hand shapes: SG19 is the open hand (lowest mean glove reading),
# SG7 the fist (highest), SG2 the pointing hand (index straight, other fingers flexed).
#
# Pose degrees of freedom of a class, all in [0, 1]:
#   thumb:  [mcp, ip, abduction]   flexion of the thumb joints, abduction away from the palm
#   index, middle, ring, little: flexion, either one number (MCP = PIP) or [mcp, pip]
#   spread: abduction between neighbouring fingers, one number or
#           [index-middle, middle-ring, ring-little]
#   wrist:  [flexion, deviation], 0.5 neutral (default [0.5, 0.5])
#   arch:   palm arch (default: mean MCP flexion of ring and little)
# Orientation: pitch_deg, roll_deg (class mean, degrees, intrinsic Z-Y-X as in UC2017).
# As in UC2017, some classes share a hand shape and differ only in pitch.

glove:
  dip_coupling: 0.75          # DIP flexion = dip_coupling * PIP flexion (the joints are coupled)
  abduction_flex_coupling: 0.6  # an abduction sensor also bends when its two fingers flex differently
  # One entry per glove channel g1..g22 (channels 6-27): the pose DOF the sensor reads and
  # its raw readings at DOF 0 and DOF 1 (linear in between; the sensors are bend sensors).
  sensors:
    - {name: thumb_rotation, dof: thumb_abduction, raw: [145, 75]}
    - {name: thumb_mcp, dof: thumb_mcp, raw: [120, 170]}
    - {name: thumb_ip, dof: thumb_ip, raw: [100, 195]}
    - {name: thumb_abduction, dof: thumb_abduction, raw: [65, 190]}
    - {name: index_mcp, dof: index_mcp, raw: [55, 175]}
    - {name: index_pip, dof: index_pip, raw: [40, 205]}
    - {name: index_dip, dof: index_dip, raw: [80, 145]}
    - {name: middle_mcp, dof: middle_mcp, raw: [40, 165]}
    - {name: middle_pip, dof: middle_pip, raw: [35, 180]}
    - {name: middle_dip, dof: middle_dip, raw: [90, 155]}
    - {name: index_middle_abduction, dof: abduction_index_middle, raw: [30, 180]}
    - {name: ring_mcp, dof: ring_mcp, raw: [55, 140]}
    - {name: ring_pip, dof: ring_pip, raw: [45, 160]}
    - {name: ring_dip, dof: ring_dip, raw: [75, 105]}
    - {name: middle_ring_abduction, dof: abduction_middle_ring, raw: [40, 165]}
    - {name: little_mcp, dof: little_mcp, raw: [50, 120]}
    - {name: little_pip, dof: little_pip, raw: [75, 200]}
    - {name: little_dip, dof: little_dip, raw: [100, 135]}
    - {name: ring_little_abduction, dof: abduction_ring_little, raw: [70, 160]}
    - {name: palm_arch, dof: arch, raw: [110, 25]}
    - {name: wrist_flexion, dof: wrist_flexion, raw: [100, 170]}
    - {name: wrist_deviation, dof: wrist_deviation, raw: [60, 110]}

subject:                      # drawn once per synthetic subject
  pose_offset_sd: 0.10        # habitual offset of every pose DOF (how this person forms the shapes)
  glove_offset_sd: 12.0       # per-sensor offset (raw units): glove fit
  glove_gain_sd: 0.12         # per-sensor gain around 1: glove fit / hand size
  pitch_offset_sd_deg: 10.0   # habitual pitch and roll offsets
  roll_offset_sd_deg: 10.0
  heading_deg: [-120.0, -40.0]  # range of the subject's facing direction (tracker yaw)

sample:                       # drawn once per sample
  pose_sd: 0.12               # jitter of every pose DOF (clipped to [0, 1])
  pitch_sd_deg: 12.0
  roll_sd_deg: 12.0
  yaw_sd_deg: 15.0            # hand yaw around the subject's heading
  position_cm:                # tracker position, uniform in the range of the real recordings
    x: [60.0, 120.0]
    y: [-70.0, 70.0]
    z: [-55.0, 45.0]

noise:
  glove: 2.0                  # sensor noise (raw units, sd); readings are rounded and clipped to 0-255

classes:
  SG1:
    description: stop, flat hand with fingers together, wrist extended, palm forward
    thumb: [0.2, 0.2, 0.15]
    index: 0.1
    middle: 0.1
    ring: 0.1
    little: 0.1
    spread: 0.0
    wrist: [0.35, 0.5]
    pitch_deg: 60.0
    roll_deg: -5.0
  SG2:
    description: pointing, index straight, other fingers flexed, thumb over them
    thumb: [0.6, 0.7, 0.1]
    index: 0.05
    middle: 0.9
    ring: 0.9
    little: 0.85
    spread: 0.1
    pitch_deg: 20.0
    roll_deg: -60.0
  SG3:
    description: two fingers (V), index and middle straight and spread
    thumb: [0.6, 0.7, 0.1]
    index: 0.05
    middle: 0.05
    ring: 0.9
    little: 0.85
    spread: [0.8, 0.1, 0.1]
    pitch_deg: 20.0
    roll_deg: -60.0
  SG4:
    description: three fingers, index, middle and ring straight, little finger held by the thumb
    thumb: [0.6, 0.6, 0.15]
    index: 0.05
    middle: 0.05
    ring: 0.1
    little: 0.85
    spread: [0.6, 0.5, 0.1]
    pitch_deg: 18.0
    roll_deg: -60.0
  SG5:
    description: four fingers straight and spread, thumb folded into the palm
    thumb: [0.75, 0.7, 0.0]
    index: 0.05
    middle: 0.05
    ring: 0.05
    little: 0.1
    spread: 0.6
    pitch_deg: 22.0
    roll_deg: -60.0
  SG6:
    description: thumbs up, fist with the thumb straight and abducted
    thumb: [0.05, 0.05, 0.95]
    index: 0.9
    middle: 0.9
    ring: 0.9
    little: 0.9
    spread: 0.1
    pitch_deg: 18.0
    roll_deg: -60.0
  SG7:
    description: fist, all fingers and the thumb flexed, palm down
    thumb: [0.8, 0.85, 0.2]
    index: 0.95
    middle: 0.95
    ring: 0.95
    little: 0.95
    spread: 0.15
    wrist: [0.55, 0.6]
    pitch_deg: 50.0
    roll_deg: -10.0
  SG8:
    description: L, thumb and index straight at a right angle, other fingers flexed
    thumb: [0.05, 0.05, 0.9]
    index: 0.05
    middle: 0.9
    ring: 0.9
    little: 0.9
    spread: 0.1
    pitch_deg: 24.0
    roll_deg: -55.0
  SG9:
    description: little finger up, the others in a fist
    thumb: [0.7, 0.8, 0.15]
    index: 0.9
    middle: 0.9
    ring: 0.85
    little: 0.05
    spread: [0.1, 0.1, 0.4]
    pitch_deg: 22.0
    roll_deg: -60.0
  SG10:
    description: horns, index and little fingers straight, middle and ring held by the thumb
    thumb: [0.6, 0.7, 0.1]
    index: 0.05
    middle: 0.9
    ring: 0.9
    little: 0.05
    spread: [0.2, 0.1, 0.3]
    pitch_deg: 22.0
    roll_deg: -62.0
  SG11:
    description: call me (Y), thumb and little finger straight and spread, others flexed
    thumb: [0.05, 0.05, 1.0]
    index: 0.9
    middle: 0.9
    ring: 0.9
    little: 0.05
    spread: [0.1, 0.1, 0.5]
    pitch_deg: 22.0
    roll_deg: -62.0
  SG12:
    description: claw, knuckles straight, middle and end joints bent, thumb abducted
    thumb: [0.3, 0.6, 0.85]
    index: [0.15, 0.85]
    middle: [0.15, 0.85]
    ring: [0.15, 0.85]
    little: [0.15, 0.8]
    spread: 0.5
    pitch_deg: 50.0
    roll_deg: -12.0
  SG13:
    description: hand down, open hand with the fingers slightly spread, pointing at the floor
    thumb: [0.15, 0.1, 0.5]
    index: 0.1
    middle: 0.1
    ring: 0.1
    little: 0.1
    spread: 0.45
    pitch_deg: -60.0
    roll_deg: -45.0
  SG14:
    description: OK, thumb and index tips touching in a ring, other fingers straight
    thumb: [0.45, 0.5, 0.55]
    index: [0.55, 0.6]
    middle: 0.1
    ring: 0.1
    little: 0.1
    spread: [0.3, 0.3, 0.3]
    pitch_deg: 46.0
    roll_deg: -58.0
  SG15:
    description: gun, index and middle straight together, thumb up, ring and little flexed
    thumb: [0.05, 0.1, 0.8]
    index: 0.05
    middle: 0.1
    ring: 0.9
    little: 0.9
    spread: [0.0, 0.1, 0.1]
    pitch_deg: 28.0
    roll_deg: -62.0
  SG16:
    description: pointing raised, the SG2 hand shape with the hand pitched up
    thumb: [0.6, 0.7, 0.1]
    index: 0.05
    middle: 0.9
    ring: 0.9
    little: 0.85
    spread: 0.1
    pitch_deg: 52.0
    roll_deg: -22.0
  SG17:
    description: V raised, the SG3 hand shape with the hand pitched up
    thumb: [0.6, 0.7, 0.1]
    index: 0.05
    middle: 0.05
    ring: 0.9
    little: 0.85
    spread: [0.8, 0.1, 0.1]
    pitch_deg: 52.0
    roll_deg: -14.0
  SG18:
    description: three fingers raised, the SG4 hand shape with the hand pitched up
    thumb: [0.6, 0.6, 0.15]
    index: 0.05
    middle: 0.05
    ring: 0.1
    little: 0.85
    spread: [0.6, 0.5, 0.1]
    pitch_deg: 50.0
    roll_deg: -12.0
  SG19:
    description: open hand, all fingers and the thumb straight and relaxed, palm down
    thumb: [0.05, 0.05, 0.3]
    index: 0.0
    middle: 0.0
    ring: 0.0
    little: 0.0
    spread: 0.15
    wrist: [0.4, 0.5]
    pitch_deg: 50.0
    roll_deg: -12.0
  SG20:
    description: C grip, every finger and the thumb half flexed as around a can
    thumb: [0.35, 0.4, 0.6]
    index: [0.45, 0.55]
    middle: [0.45, 0.55]
    ring: [0.45, 0.55]
    little: [0.45, 0.5]
    spread: 0.15
    pitch_deg: 48.0
    roll_deg: -20.0
  SG21:
    description: flat bent, fingers straight but bent 90 degrees at the knuckles, thumb out
    thumb: [0.15, 0.1, 0.7]
    index: [0.9, 0.1]
    middle: [0.9, 0.1]
    ring: [0.9, 0.1]
    little: [0.85, 0.1]
    spread: 0.05
    pitch_deg: 54.0
    roll_deg: -26.0
  SG22:
    description: pointing down, the SG2 hand shape with the hand pitched down
    thumb: [0.6, 0.7, 0.1]
    index: 0.05
    middle: 0.9
    ring: 0.9
    little: 0.85
    spread: 0.1
    pitch_deg: -25.0
    roll_deg: -20.0
  SG23:
    description: three with the thumb, thumb, index and middle straight and spread, ring and little flexed
    thumb: [0.05, 0.05, 0.85]
    index: 0.05
    middle: 0.05
    ring: 0.9
    little: 0.9
    spread: [0.7, 0.1, 0.1]
    pitch_deg: 44.0
    roll_deg: -10.0
  SG24:
    description: blade, flat hand with the fingers together and the thumb along the index, edge down
    thumb: [0.4, 0.3, 0.0]
    index: 0.05
    middle: 0.05
    ring: 0.05
    little: 0.1
    spread: 0.1
    pitch_deg: 28.0
    roll_deg: -60.0
