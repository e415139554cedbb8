"""Shared by the BVH consumer tests: generating motions with the CLI, reading
joints.json, a small BVH reader, and the error bound a rigid skeleton allows."""
import json
import os
import subprocess

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("MULTIACT_BUILD", os.path.join(ROOT, "build"))
CLI = os.path.join(BUILD, "multiact")
MODEL = os.path.join(ROOT, "models", "demo.mact")
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
PROMPT = "a person walks backward while waving his right hand"


def generate(out, frames=120, samples=2, seed=10, prompt=PROMPT, extra=()):
    """Runs `multiact generate` (no pictures) into out; returns joints [n,T,22,3] from joints.json."""
    cmd = [CLI, "generate", "--model", MODEL, "--frames", str(frames), "--samples", str(samples), "--seed", str(seed),
           "--threads", "2", "--no-render", "--out", out] + list(extra) + [prompt]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise AssertionError("generate failed: " + p.stderr)
    return read_joints(os.path.join(out, "joints.json"))


def read_joints(path):
    with open(path, encoding="utf-8") as f:
        doc = json.load(f)
    return np.array([s["joints"] for s in doc["samples"]], dtype=np.float64), doc["joint_names"]


def reorder(names_got, frames_got, names_want):
    """frames [T,J,3] in names_got order -> [T,22,3] in names_want order."""
    idx = [names_got.index(n) for n in names_want]
    return np.asarray(frames_got, dtype=np.float64)[:, idx]


def rigid_bound(J):
    """Per frame and joint, the most a rigid skeleton with the motion's average bone
    lengths (directions exact) can be off: the sum of |length - mean length| along
    the chain from the pelvis, plus the pelvis' children's offset changes."""
    T = J.shape[0]
    dev = np.zeros((T, 22))
    for j in range(1, 22):
        p = PARENTS[j]
        v = J[:, j] - J[:, p]
        if p in (0, 9):  # frame joints: the whole offset vector varies, not just its length
            d = np.linalg.norm(v - v.mean(0), axis=-1) + np.linalg.norm(v, axis=-1).std() * 3
        else:
            n = np.linalg.norm(v, axis=-1)
            d = np.abs(n - n.mean())
        dev[:, j] = dev[:, p] + d
    return dev


def bone_angles(A, B):
    """Angle (degrees) between each bone of A and of B, [T,21]."""
    out = []
    for j in range(1, 22):
        a = A[:, j] - A[:, PARENTS[j]]
        b = B[:, j] - B[:, PARENTS[j]]
        c = (a * b).sum(-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
        out.append(np.degrees(np.arccos(np.clip(c, -1, 1))))
    return np.stack(out, 1)


def bvh_channels(path):
    """(joint names in channel order, channel counts, offsets {name: [3]}, motion [T, channels])."""
    names, counts, offsets = [], [], {}
    with open(path) as f:
        lines = f.read().split("\n")
    i, last, end_site = 0, None, False
    while not lines[i].startswith("MOTION"):
        tok = lines[i].split()
        if tok and tok[0] in ("ROOT", "JOINT"):
            names.append(tok[1])
            last, end_site = tok[1], False
        elif tok and tok[0] == "End":
            end_site = True
        elif tok and tok[0] == "OFFSET" and not end_site:
            offsets[last] = np.array([float(x) for x in tok[1:4]])
        elif tok and tok[0] == "}":
            end_site = False
        elif tok and tok[0] == "CHANNELS":
            counts.append(int(tok[1]))
        i += 1
    n = int(lines[i + 1].split()[1])
    data = np.array([[float(x) for x in l.split()] for l in lines[i + 3:i + 3 + n]])
    return names, counts, offsets, data


FRAME_JOINTS = ((0, 1, 2, 3), (9, 13, 14, 12))  # joint, left, right, up (as src/model/rotations.cpp)


def _frame(lr, up):
    x = lr / np.linalg.norm(lr, axis=-1, keepdims=True)
    y = up - (up * x).sum(-1, keepdims=True) * x
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    return np.stack([x, y, np.cross(x, y)], -1)  # columns x, y, z


def predicted_direction_error(J, offsets, names):
    """[T,21] angle (degrees) a rigid file with these rest offsets must show on each bone:
    0 for bones of single-child joints (their swing is exact); for the children of the
    pelvis and spine3, the residual of the best rotation of the rest child directions
    onto the frame's (least squares on unit vectors, here by SVD: Kabsch's method)."""
    off = np.array([offsets[n] for n in names])
    out = np.zeros((J.shape[0], 21))
    for j, l, r, u in FRAME_JOINTS:
        cs = (l, r, u)
        A = np.stack([off[c] / np.linalg.norm(off[c]) for c in cs])
        for t in range(J.shape[0]):
            Bm = np.stack([J[t, c] - J[t, j] for c in cs])
            Bm /= np.linalg.norm(Bm, axis=-1, keepdims=True)
            U, _, Vt = np.linalg.svd(A.T @ Bm)
            D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
            R = Vt.T @ D @ U.T
            got = A @ R.T
            out[t, [c - 1 for c in cs]] = np.degrees(np.arccos(np.clip((got * Bm).sum(-1), -1, 1)))
    return out

def direction_report(J, got, bvh_paths, names):
    """(limb max, frame-offset max, predicted max, max |got - predicted|) in degrees over samples."""
    ang = np.stack([bone_angles(j, g) for j, g in zip(J, got)])
    limb = [c - 1 for c in range(1, 22) if PARENTS[c] not in (0, 9)]
    frame = [c - 1 for c in range(1, 22) if PARENTS[c] in (0, 9)]
    pred = np.stack([predicted_direction_error(J[s], bvh_channels(p)[2], names) for s, p in enumerate(bvh_paths)])
    return (ang[..., limb].max(), ang[..., frame].max(), pred[..., frame].max(),
            np.abs(ang[..., frame] - pred[..., frame]).max())
