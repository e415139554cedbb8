"""22-joint HumanML3D skeleton of the demo world (metres, Y up, facing +Z, left = +X).

Joint order, parents and raw offset directions are the dataset's (docs/backbone.md §8.5); the bone
lengths are ours (an adult of about 1.7 m). Helpers: yaw rotations and analytic two-bone IK.
"""
import numpy as np

NAMES = ["pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
         "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
         "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist"]
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
KINEMATIC_CHAIN = [[0, 2, 5, 8, 11], [0, 1, 4, 7, 10], [0, 3, 6, 9, 12, 15], [9, 14, 17, 19, 21],
                   [9, 13, 16, 18, 20]]
RAW_OFFSETS = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0],
                        [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 1, 0], [1, 0, 0],
                        [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0],
                        [0, -1, 0]], dtype=np.float64)
FACE_JOINTS = [2, 1, 17, 16]  # r_hip, l_hip, r_shoulder, l_shoulder
FEET_L, FEET_R = [7, 10], [8, 11]

# Rest offsets child - parent in the body frame.
HIP = np.array([0.085, -0.07, 0.0])
SPINE = [np.array([0.0, 0.11, -0.01]), np.array([0.0, 0.13, 0.01]), np.array([0.0, 0.06, 0.0])]
NECK = np.array([0.0, 0.20, -0.01])
HEAD = np.array([0.0, 0.11, 0.04])
COLLAR = np.array([0.07, 0.11, -0.01])
SHOULDER = np.array([0.12, -0.01, 0.0])
THIGH, SHIN = 0.40, 0.40
UPPER_ARM, FOREARM = 0.27, 0.25
TOE = np.array([0.0, -0.065, 0.13])   # ankle -> foot joint, foot facing +Z
ANKLE_Y = 0.08                        # ankle height of a planted foot
LEG_MAX = 0.99 * (THIGH + SHIN)       # hip-ankle distance kept below full extension
STAND_PELVIS_Y = ANKLE_Y + 0.785 - HIP[1]


def ry(theta):
    """[..., 3, 3] rotation about +Y; theta > 0 turns +Z toward +X (to the left)."""
    c, s = np.cos(theta), np.sin(theta)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rx(a):
    """about +X; a > 0 pitches +Z (forward) down toward -Y: leaning forward."""
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rz(a):
    """about +Z; a > 0 tilts +Y toward -X (toward the right side)."""
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def apply(R, v):
    return np.einsum("...ij,...j->...i", R, v)


def _unit(v, eps=1e-9):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), eps)


def two_bone_ik(root, target, l1, l2, pole):
    """Middle and end joint positions [N,3] reaching toward target with the middle joint bent
    toward pole (a direction). The end is exactly at target when |target - root| < l1 + l2."""
    d = target - root
    dist = np.clip(np.linalg.norm(d, axis=-1, keepdims=True), 1e-6, l1 + l2 - 1e-6)
    dist = np.maximum(dist, abs(l1 - l2) + 1e-6)
    dh = _unit(d)
    x = (l1 * l1 - l2 * l2 + dist * dist) / (2 * dist)
    h = np.sqrt(np.maximum(l1 * l1 - x * x, 0.0))
    perp = pole - np.sum(pole * dh, -1, keepdims=True) * dh
    perp = _unit(perp)
    mid = root + x * dh + h * perp
    end = mid + l2 * _unit(target - mid)
    return mid, end
