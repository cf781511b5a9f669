"""Channel layout of a 28-channel UC2017 hand frame (the `_euler` file's order).

| index | channel |
|---|---|
| 0-2 | tracker position x, y, z (the UC2017 files store centimetres) |
| 3 | yaw (degrees, intrinsic Z-Y-X) |
| 4 | pitch (degrees) |
| 5 | roll (degrees) |
| 6-27 | the 22 glove sensors (raw 0-255, proportional to bend angle) |
"""

N_CHANNELS = 28
N_GLOVE = 22
N_TRACKER = 6

POSITION = slice(0, 3)
YAW = 3
PITCH = 4
ROLL = 5
ORIENTATION = slice(3, 6)
TRACKER = slice(0, 6)
GLOVE = slice(6, 28)

GLOVE_RANGE = (0.0, 255.0)  # raw glove readings
GLOVE_RATE_HZ = 100.0
TRACKER_RATE_HZ = 120.0

CHANNEL_NAMES = (
    ["x", "y", "z", "yaw", "pitch", "roll"] + [f"g{i + 1}" for i in range(N_GLOVE)]
)
