"""The hand model of DESIGN.md section 2, written out again here (not read from the Rust code):
the forward kinematics the published wrist poses and joint angles must satisfy."""

import math

import numpy as np

LINKS = (0.045, 0.028, 0.020)
BASES = {"thumb": (-0.030, 0.0, 0.0), "finger_1": (0.030, 0.012, 0.0), "finger_2": (0.030, -0.012, 0.0)}
TIP_RADIUS = 0.008
JOINTS = [
    "thumb_proximal", "thumb_middle", "thumb_distal",
    "finger_1_abduction", "finger_1_proximal", "finger_1_middle", "finger_1_distal",
    "finger_2_abduction", "finger_2_proximal", "finger_2_middle", "finger_2_distal",
]


def quat_matrix(x, y, z, w):
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def fingertip(digit, theta, phi, psi, alpha):
    """Fingertip centre in the palm frame."""
    if digit == "thumb":
        o = np.array([-1.0, 0.0, 0.0])
    elif digit == "finger_1":
        o = np.array([math.cos(alpha), math.sin(alpha), 0.0])
    else:
        o = np.array([math.cos(alpha), -math.sin(alpha), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    p = np.array(BASES[digit])
    beta = 0.0
    for length, angle in zip(LINKS, (theta, phi, psi)):
        beta += angle
        p = p + length * (math.cos(beta) * o + math.sin(beta) * z)
    return p


def fingertips(position, orientation_xyzw, q):
    """Each digit's fingertip centre in the planning frame, from the wrist pose and the eleven
    joint angles in JOINTS order."""
    rot = quat_matrix(*orientation_xyzw)
    pos = np.array(position)
    angles = {"thumb": (q[0], q[1], q[2], 0.0), "finger_1": (q[4], q[5], q[6], q[3]),
              "finger_2": (q[8], q[9], q[10], q[7])}
    return {d: rot @ fingertip(d, *a) + pos for d, a in angles.items()}
