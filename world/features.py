"""263-d HumanML3D features from joint positions, following the dataset's process_file
(HumanML3D motion_representation / MDM motion_process.py; docs/backbone.md §8.4):

  floor to y = 0, root to the xz origin and initial facing to +Z (from the hips and shoulders);
  foot contacts: squared per-frame displacement < 0.002 for joints 7, 10 (left) and 8, 11 (right);
  inverse kinematics as Skeleton.inverse_kinematics_np with smooth_forward=True (Gaussian sigma 20,
  'nearest'): root quaternion = qbetween(forward, +Z), then per chain, R_loc = qinv(R) *
  qbetween(raw_offset, bone direction): the 6-D rotations are the first two columns of R_loc;
  ric = positions minus root xz, rotated by the root quaternion; local velocities rotated by the
  root quaternion of the earlier frame; root angular velocity = arcsin of the y component of
  q[t+1] * qinv(q[t]) (half the yaw increment).

Differences from the dataset script, on purpose: no uniform_skeleton retargeting (the world has one
skeleton); before the arcsin the frame-to-frame quaternion is flipped to w >= 0, so a facing that
crosses +-180 degrees gives the true small increment instead of the script's wrong sign.
T + 1 positions give T feature rows (the dataset drops the last frame too).
"""
import numpy as np

import skeleton as S


def qnormalize(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def qmul(a, b):
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], -1)


def qinv(q):
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qrot(q, v):
    u = q[..., 1:]
    uv = np.cross(u, v)
    uuv = np.cross(u, uv)
    return v + 2 * (q[..., :1] * uv + uuv)


def qbetween(v0, v1):
    """Rotation taking v0 to v1 (the dataset's qbetween_np); opposite vectors give 180 deg about Y."""
    v = np.cross(v0, v1)
    w = np.sqrt(np.sum(v0 ** 2, -1, keepdims=True) * np.sum(v1 ** 2, -1, keepdims=True)) + np.sum(
        v0 * v1, -1, keepdims=True)
    q = np.concatenate([w, v], -1)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    bad = n[..., 0] < 1e-9
    q = q / np.maximum(n, 1e-12)
    q[bad] = [0.0, 0.0, 1.0, 0.0]
    return q


def quat_to_matrix(q):
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def gaussian_filter1d(a, sigma, axis=0):
    """scipy.ndimage.gaussian_filter1d with mode 'nearest' and truncate 4."""
    r = int(4.0 * sigma + 0.5)
    x = np.arange(-r, r + 1)
    k = np.exp(-0.5 * x ** 2 / sigma ** 2)
    k /= k.sum()
    a = np.moveaxis(a, axis, 0)
    p = np.concatenate([np.repeat(a[:1], r, 0), a, np.repeat(a[-1:], r, 0)], 0)
    out = np.zeros_like(a)
    for i, kv in enumerate(k):
        out += kv * p[i:i + len(a)]
    return np.moveaxis(out, 0, axis)


def _across(p):
    r_hip, l_hip, sdr_r, sdr_l = S.FACE_JOINTS
    a = (p[:, r_hip] - p[:, l_hip]) + (p[:, sdr_r] - p[:, sdr_l])
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def inverse_kinematics(joints, smooth_forward=True):
    fwd = np.cross(np.array([[0.0, 1.0, 0.0]]), _across(joints))
    if smooth_forward:
        fwd = gaussian_filter1d(fwd, 20, axis=0)
    fwd = fwd / np.linalg.norm(fwd, axis=-1, keepdims=True)
    root = qbetween(fwd, np.tile([0.0, 0.0, 1.0], (len(fwd), 1)))
    quat = np.zeros(joints.shape[:-1] + (4,))
    root[0] = [1.0, 0.0, 0.0, 0.0]
    quat[:, 0] = root
    for chain in S.KINEMATIC_CHAIN:
        R = root
        for j in range(len(chain) - 1):
            u = np.tile(S.RAW_OFFSETS[chain[j + 1]], (len(joints), 1))
            v = joints[:, chain[j + 1]] - joints[:, chain[j]]
            v = v / np.linalg.norm(v, axis=-1, keepdims=True)
            R_loc = qmul(qinv(R), qbetween(u, v))
            quat[:, chain[j + 1]] = R_loc
            R = qmul(R, R_loc)
    return quat


def foot_contacts(p, thres=0.002):
    d = np.sum((p[1:] - p[:-1]) ** 2, -1)
    return (d[:, S.FEET_L] < thres).astype(np.float64), (d[:, S.FEET_R] < thres).astype(np.float64)


def process(joints):
    """joints [T+1,22,3] -> (features [T,263] float64, processed global positions [T+1,22,3])."""
    p = np.array(joints, dtype=np.float64)
    p[..., 1] -= p[..., 1].min()
    p = p - p[0, 0] * np.array([1.0, 0.0, 1.0])
    fwd0 = np.cross(np.array([0.0, 1.0, 0.0]), _across(p[:1])[0])
    fwd0 /= np.linalg.norm(fwd0)
    q0 = qbetween(fwd0[None], np.array([[0.0, 0.0, 1.0]]))[0]
    p = qrot(np.broadcast_to(q0, p.shape[:-1] + (4,)), p)
    glob = p.copy()
    feet_l, feet_r = foot_contacts(p)
    quat = inverse_kinematics(p, smooth_forward=True)
    r_rot = quat[:, 0]
    m = quat_to_matrix(quat)
    cont6d = np.concatenate([m[..., 0], m[..., 1]], -1)  # [T+1,22,6]
    vel = qrot(r_rot[1:], p[1:, 0] - p[:-1, 0])
    r_vel = qmul(r_rot[1:], qinv(r_rot[:-1]))
    r_vel = r_vel * np.where(r_vel[:, :1] < 0, -1.0, 1.0)
    ric = p.copy()
    ric[..., 0] -= ric[:, 0:1, 0]
    ric[..., 2] -= ric[:, 0:1, 2]
    ric = qrot(np.repeat(r_rot[:, None], 22, 1), ric)
    root_data = np.concatenate([np.arcsin(np.clip(r_vel[:, 2:3], -1, 1)), vel[:, [0, 2]], ric[:-1, 0, 1:2]], -1)
    n = len(p) - 1
    local_vel = qrot(np.repeat(r_rot[:-1, None], 22, 1), glob[1:] - glob[:-1]).reshape(n, -1)
    data = np.concatenate([root_data, ric[:-1, 1:].reshape(n, -1), cont6d[:-1, 1:].reshape(n, -1), local_vel,
                           feet_l, feet_r], -1)
    assert data.shape == (n, 263)
    return data, glob


def recover_from_ric(data):
    """numpy port of recover_from_ric (docs/backbone.md §8.2), [T,263] -> [T,22,3]."""
    data = np.asarray(data, dtype=np.float64)
    ang = np.concatenate([[0.0], np.cumsum(data[:-1, 0])])
    q = np.stack([np.cos(ang), np.zeros_like(ang), np.sin(ang), np.zeros_like(ang)], -1)
    rp = np.zeros((len(data), 3))
    rp[1:, [0, 2]] = data[:-1, 1:3]
    rp = np.cumsum(qrot(qinv(q), rp), 0)
    rp[:, 1] = data[:, 3]
    pos = data[:, 4:67].reshape(-1, 21, 3)
    pos = qrot(np.repeat(qinv(q)[:, None], 21, 1), pos)
    pos[..., 0] += rp[:, None, 0]
    pos[..., 2] += rp[:, None, 2]
    return np.concatenate([rp[:, None], pos], 1)
