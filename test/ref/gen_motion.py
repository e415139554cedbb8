"""Reference for recover_from_ric: MDM's motion_process.py / quaternion.py
operations (qinv, qrot, cumsum) in torch, float32 on CPU, on random 263-d
HumanML3D-like features. Writes features_T<T>.npy [T,263] and
joints_T<T>.npy [T,22,3] for T in 1, 2, 120, 196."""
import argparse
import os

import numpy as np
import torch


def qinv(q):
    mask = torch.ones_like(q)
    mask[..., 1:] = -mask[..., 1:]
    return q * mask


def qrot(q, v):
    original_shape = list(v.shape)
    q = q.contiguous().view(-1, 4)
    v = v.contiguous().view(-1, 3)
    qvec = q[:, 1:]
    uv = torch.cross(qvec, v, dim=1)
    uuv = torch.cross(qvec, uv, dim=1)
    return (v + 2 * (q[:, :1] * uv + uuv)).view(original_shape)


def recover_root_rot_pos(data):
    rot_vel = data[..., 0]
    r_rot_ang = torch.zeros_like(rot_vel)
    r_rot_ang[..., 1:] = rot_vel[..., :-1]
    r_rot_ang = torch.cumsum(r_rot_ang, dim=-1)
    r_rot_quat = torch.zeros(data.shape[:-1] + (4,))
    r_rot_quat[..., 0] = torch.cos(r_rot_ang)
    r_rot_quat[..., 2] = torch.sin(r_rot_ang)
    r_pos = torch.zeros(data.shape[:-1] + (3,))
    r_pos[..., 1:, [0, 2]] = data[..., :-1, 1:3]
    r_pos = qrot(qinv(r_rot_quat), r_pos)
    r_pos = torch.cumsum(r_pos, dim=-2)
    r_pos[..., 1] = data[..., 3]
    return r_rot_quat, r_pos


def recover_from_ric(data, joints_num):
    r_rot_quat, r_pos = recover_root_rot_pos(data)
    positions = data[..., 4:(joints_num - 1) * 3 + 4]
    positions = positions.view(positions.shape[:-1] + (-1, 3))
    positions = qrot(qinv(r_rot_quat[..., None, :]).expand(positions.shape[:-1] + (4,)), positions)
    positions[..., 0] += r_pos[..., 0:1]
    positions[..., 2] += r_pos[..., 2:3]
    positions = torch.cat([r_pos.unsqueeze(-2), positions], dim=-2)
    return positions


def features(rng, T, turn):
    """HumanML3D-scale features: yaw half-increments, per-frame velocities,
    pelvis height, root-relative joint positions around a standing pose."""
    f = rng.normal(0.0, 0.2, size=(T, 263))
    f[:, 0] = turn + rng.normal(0.0, 0.02, size=T)
    f[:, 1:3] = rng.normal(0.0, 0.04, size=(T, 2)) + np.array([0.0, 0.03])
    f[:, 3] = 0.95 + rng.normal(0.0, 0.03, size=T)
    ric = rng.normal(0.0, 0.25, size=(T, 21, 3))
    ric[:, :, 1] += rng.uniform(0.05, 1.7, size=21)
    f[:, 4:67] = ric.reshape(T, 63)
    return f.astype(np.float32)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    torch.manual_seed(0)
    rng = np.random.default_rng(20240601)
    # The long case turns several full circles so the yaw accumulates.
    for T, turn in ((1, 0.01), (2, 0.3), (120, 0.02), (196, 0.06)):
        feat = features(rng, T, turn)
        with torch.no_grad():
            joints = recover_from_ric(torch.from_numpy(feat.copy()), 22).numpy().astype(np.float32)
        assert joints.shape == (T, 22, 3)
        np.save(os.path.join(args.out, "features_T%d.npy" % T), feat)
        np.save(os.path.join(args.out, "joints_T%d.npy" % T), joints)


if __name__ == "__main__":
    main()
