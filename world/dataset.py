"""Seeded dataset of the demo world.

Distribution: 40% single locomotion, 32% single upper-body action (standing), 28% composites
(locomotion + upper-body action); a style is added to 25% of the clips whose locomotion allows it.
A fixed set of composite pairs (HELD_OUT, chosen with the seed, always including walk backward +
wave one hand) never occurs in training; the test split holds clips of exactly those pairs.
Every clip has 3 captions. Clips are 60..120 feature frames (3..6 s at 20 fps) for training and
40..200 (2..10 s) in the test split.

    /usr/bin/python3 world/dataset.py --out build/world --seed 8 --n-train 6000 --n-test 400

writes OUT/train.npz, OUT/test.npz (features float32 concatenated, offsets, lengths, captions,
specs as JSON, joints for the test split), OUT/Mean.npy, OUT/Std.npy (float32, HumanML3D-style
group-averaged Std) and the small manifest world/manifest.json (counts, held-out pairs).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import captions as C  # noqa: E402
import compose  # noqa: E402
import features  # noqa: E402
import primitives as P  # noqa: E402

MOVING = [x for x in P.LOCOMOTION if x != "stand"]
GROUPS = [(0, 1), (1, 3), (3, 4), (4, 67), (67, 193), (193, 259), (259, 263)]


def held_out_pairs(seed, n=16):
    rng = np.random.default_rng(seed + 777)
    pairs = [(lo, up) for lo in MOVING for up in P.UPPER]
    pairs.remove(("walk_bwd", "wave_one"))
    idx = rng.permutation(len(pairs))[:n - 1]
    return [("walk_bwd", "wave_one")] + [pairs[i] for i in sorted(idx)]


def sample_spec(rng, held, split):
    r = rng.uniform()
    side = int(rng.integers(2))
    # split "composites": training pairs only (the evaluator's extra composites, issue 15)
    if split == "test":
        lo, up = held[int(rng.integers(len(held)))]
    elif split == "train" and r < 0.40:
        lo, up = (MOVING[int(rng.integers(len(MOVING)))] if rng.uniform() > 0.04 else "stand"), None
    elif split == "train" and r < 0.72:
        lo, up = "stand", P.UPPER[int(rng.integers(len(P.UPPER)))]
    else:
        while True:
            lo, up = MOVING[int(rng.integers(len(MOVING)))], P.UPPER[int(rng.integers(len(P.UPPER)))]
            if (lo, up) not in held:
                break
    st = None
    ok = [s for s in P.STYLES if lo in P.STYLE_OK[s]]
    if ok and rng.uniform() < 0.25 and split != "test":
        st = ok[int(rng.integers(len(ok)))]
    return dict(loco=lo, upper=up, side=side, style=st)


def make_split(rng, n, held, split, lo_len, hi_len, keep_joints):
    feats, lens, caps, specs, joints = [], [], [], [], []
    for _ in range(n):
        spec = sample_spec(rng, held, split)
        T = int(rng.integers(lo_len, hi_len + 1))
        J, stance, params = compose.synthesize(spec, rng, T)
        f, glob = features.process(J)
        feats.append(f.astype(np.float32))
        lens.append(T)
        caps.append([C.caption(spec, params, rng) for _ in range(3)])
        spec = dict(spec, params=params)
        specs.append(spec)
        if keep_joints:
            joints.append(glob[:-1].astype(np.float32))
    return feats, lens, caps, specs, joints


def save_split(path, feats, lens, caps, specs, joints):
    off = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
    d = dict(features=np.concatenate(feats, 0), offsets=off, lengths=np.array(lens, np.int32),
             captions=np.array(json.dumps(caps)), specs=np.array(json.dumps(specs)))
    if joints:
        d["joints"] = np.concatenate(joints, 0)
    np.savez(path, **d)


def load_split(path):
    z = np.load(path)
    out = {k: z[k] for k in z.files}
    out["captions"] = json.loads(str(out["captions"]))
    out["specs"] = json.loads(str(out["specs"]))
    return out


def mean_std(feats):
    x = np.concatenate(feats, 0).astype(np.float64)
    mean, std = x.mean(0), x.std(0)
    for a, b in GROUPS:
        std[a:b] = std[a:b].mean()
    return mean.astype(np.float32), np.maximum(std, 1e-4).astype(np.float32)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="build/world")
    ap.add_argument("--seed", type=int, default=8)
    ap.add_argument("--n-train", type=int, default=6000)
    ap.add_argument("--n-test", type=int, default=400)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    t0 = time.time()
    held = held_out_pairs(a.seed)
    rng = np.random.default_rng(a.seed)
    tr = make_split(rng, a.n_train, held, "train", 60, 120, False)
    te = make_split(rng, a.n_test, held, "test", 40, 196, True)
    save_split(os.path.join(a.out, "train.npz"), *tr)
    save_split(os.path.join(a.out, "test.npz"), *te)
    mean, std = mean_std(tr[0])
    np.save(os.path.join(a.out, "Mean.npy"), mean)
    np.save(os.path.join(a.out, "Std.npy"), std)
    counts = {}
    for s in tr[3]:
        key = "+".join(x for x in (s["loco"], s["upper"], s["style"]) if x)
        kind = "composite" if s["upper"] and s["loco"] != "stand" else "single"
        counts[kind] = counts.get(kind, 0) + 1
        counts[key] = counts.get(key, 0) + 1
    man = {"seed": a.seed, "n_train": a.n_train, "n_test": a.n_test, "fps": 20,
           "train_frames": [60, 120], "test_frames": [40, 196], "held_out_pairs": held,
           "train_frames_total": int(sum(tr[1])), "counts": dict(sorted(counts.items())),
           "lexicon": {w: list(v) for w, v in sorted(C.LEXICON.items())},
           "example_captions": [c[0] for c in tr[2][:12]] + [c[0] for c in te[2][:8]]}
    with open(os.path.join(HERE, "manifest.json"), "w") as f:
        json.dump(man, f, indent=1)
    print("dataset: %d train clips (%d frames), %d test clips, in %.1f s -> %s" % (
        a.n_train, sum(tr[1]), a.n_test, time.time() - t0, a.out))


if __name__ == "__main__":
    main()
