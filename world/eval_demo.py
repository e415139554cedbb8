"""A quick, honest check of the shipped demo model in PyTorch (not the benchmark of issue 8):
samples the exported container with test/ref/mdm_ref.py's sampler (50 steps, CFG 2.5), recovers
joints and runs rough primitive detectors on them, next to the same detectors on real world clips.

    /usr/bin/python3 world/eval_demo.py --model models/demo.mact --work build/world --seeds 4
    /usr/bin/python3 world/eval_demo.py --cli build/multiact --seeds 8     # the C++ sampler
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "test", "ref"))
import captions as C  # noqa: E402
import dataset  # noqa: E402
import features  # noqa: E402
import primitives as P  # noqa: E402
from distilbert_ref import from_mact  # noqa: E402
from mdm_ref import MDMRef, sample  # noqa: E402
from weights_converter.mact import read_mact  # noqa: E402


def body_frame(J):
    """joints relative to the pelvis, rotated so each frame's facing is +Z; and the facing yaw."""
    a = features._across(J)
    f = np.cross(np.array([0.0, 1.0, 0.0]), a)
    yaw = np.unwrap(np.arctan2(f[:, 0], f[:, 2]))
    c, s = np.cos(-yaw)[:, None], np.sin(-yaw)[:, None]
    rel = J - J[:, :1] * np.array([1.0, 0.0, 1.0])
    x, z = rel[..., 0], rel[..., 2]
    out = rel.copy()
    out[..., 0], out[..., 2] = c * x + s * z, -s * x + c * z
    return out, yaw


def detect(J):
    """{primitive: bool} on joints [T,22,3] (Y up, facing +Z at frame 0). One-handed actions are
    reported per side as name:0 (left) / name:1 (right)."""
    B, yaw = body_frame(J)
    T = len(J)
    dur = T / 20.0
    d = J[-1, 0] - J[0, 0]
    path = np.linalg.norm(np.diff(J[:, 0, [0, 2]], axis=0), axis=1).sum()
    dyaw = yaw[-1] - yaw[0]
    tot_yaw = np.abs(np.diff(yaw)).sum()
    ank = J[:, [7, 8], 1] - J[:, [7, 8], 1].min()
    r = {}
    r["walk_fwd"] = d[2] > 0.8 and abs(d[0]) < d[2] and tot_yaw < 2.0
    r["walk_bwd"] = d[2] < -0.5 and abs(d[0]) < -d[2]
    r["side_left"] = d[0] > 0.35 and abs(d[2]) < d[0]
    r["side_right"] = d[0] < -0.35 and abs(d[2]) < -d[0]
    r["jog"] = (path / dur > 1.5) or (np.percentile(ank.min(1), 90) > 0.05 and np.percentile(ank.max(1), 90) > 0.18)
    r["jump"] = bool((ank.min(1) > 0.08).sum() >= 3) and path < 1.0
    r["hop"] = bool(np.mean(np.abs(ank[:, 0] - ank[:, 1]) > 0.2) > 0.4)
    r["turn_left"] = 0.8 < dyaw < 2.4 and path < 1.5
    r["turn_right"] = -2.4 < dyaw < -0.8 and path < 1.5
    r["turn_around"] = abs(dyaw) > 2.4 and path < 1.5
    r["circle"] = tot_yaw > 3.0 and path > 2.0
    r["crouch"] = J[:, 0, 1].min() < 0.72
    r["stand"] = path < 0.4 and abs(dyaw) < 0.5 and J[:, 0, 1].min() > 0.8
    head = B[:, 15]
    for s, (sh, wr) in enumerate(((16, 20), (17, 21))):
        w, shp = B[:, wr], B[:, sh]
        up = w[:, 1] > shp[:, 1] + 0.05
        r["wave_one:%d" % s] = up.mean() > 0.3 and w[up, 0].std() > 0.03 if up.any() else False
        r["raise_one:%d" % s] = (w[:, 1] > head[:, 1]).mean() > 0.3
        fwd = w[:, 2] - shp[:, 2]
        r["punch:%d" % s] = fwd.max() > 0.38 and fwd.std() > 0.06
        r["point:%d" % s] = ((fwd > 0.4) & (np.abs(w[:, 1] - shp[:, 1]) < 0.15)).mean() > 0.3
        lat = np.abs(w[:, 0] - shp[:, 0])
        r["_out:%d" % s] = (lat > 0.38).mean() > 0.3
        r["dribble:%d" % s] = (w[:, 1] < shp[:, 1] - 0.2).mean() > 0.5 and (fwd > 0.15).mean() > 0.5 and \
            w[:, 1].std() > 0.025
        dh = np.linalg.norm(w - head, axis=1)
        r["drink:%d" % s] = ((dh < 0.2) & (w[:, 1] < head[:, 1])).mean() > 0.15
        r["scratch_head:%d" % s] = ((dh < 0.22) & (w[:, 1] > head[:, 1] - 0.05)).mean() > 0.3
    r["wave_both"] = r["wave_one:0"] and r["wave_one:1"]
    r["raise_both"] = r["raise_one:0"] and r["raise_one:1"]
    r["arms_out"] = r["_out:0"] and r["_out:1"]
    dw = np.linalg.norm(B[:, 20] - B[:, 21], axis=1)
    r["clap"] = dw.min() < 0.12 and dw.max() > 0.22 and (B[:, [20, 21], 2] > 0.15).mean() > 0.5
    return r


def parts(spec):
    """detector keys a clip of this spec must show."""
    out = [spec["loco"]]
    if spec["loco"] == "jog" and spec.get("params", {}).get("loco", {}).get("in_place"):
        out = ["jog"]
    up = spec.get("upper")
    if up:
        out.append("%s:%d" % (up, spec["side"]) if up in P.ONE_HANDED else up)
    return out


def rates(joint_list, spec_list):
    per = {}
    allok = []
    for J, s in zip(joint_list, spec_list):
        r = detect(J)
        oks = [bool(r[k]) for k in parts(s)]
        for k, ok in zip(parts(s), oks):
            per.setdefault(k.split(":")[0], []).append(ok)
        allok.append(all(oks))
    return float(np.mean(allok)), {k: float(np.mean(v)) for k, v in sorted(per.items())}


def false_positives(joint_list, spec_list):
    """per detector: the rate it fires on clips that do not contain that primitive."""
    fp = {}
    for J, s in zip(joint_list, spec_list):
        r = detect(J)
        want = set(parts(s))
        for k, v in r.items():
            if k.startswith("_") or k in want or k.split(":")[0] in {w.split(":")[0] for w in want}:
                continue
            fp.setdefault(k.split(":")[0], []).append(bool(v))
    return {k: round(float(np.mean(v)), 3) for k, v in sorted(fp.items())}


def foot_speed(joint_list):
    """mean horizontal speed of the foot joints while they are within 5 cm of the lowest foot height."""
    fs = []
    for J in joint_list:
        fy = J[:, [10, 11], 1] - J[:, [10, 11], 1].min()
        v = np.linalg.norm(np.diff(J[:, [10, 11]][:, :, [0, 2]], axis=0), axis=-1) * 20
        low = fy[1:] < 0.05
        fs.append(float(v[low].mean()) if low.any() else 0.0)
    return float(np.mean(fs))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default=os.path.join(ROOT, "models", "demo.mact"))
    ap.add_argument("--work", default="build/world")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--out", default=None, help="write the numbers as JSON here")
    ap.add_argument("--cli", default=None, help="sample with this multiact binary instead of the torch reference")
    a = ap.parse_args()
    torch.set_num_threads(1)
    meta, tensors, _ = read_mact(a.model)
    hp = {k: int(meta["mdm." + k]) for k in ("latent_dim", "layers", "heads", "ff_size", "text_dim")}
    mdm = MDMRef(**hp, pe_rows=tensors["mdm.sequence_pos_encoder.pe"].shape[0]).load_mact_tensors(tensors)
    bert = from_mact(a.model)
    mean, std = np.asarray(meta["motion.mean"]), np.asarray(meta["motion.std"])
    wp = C.WordPiece()
    te = dataset.load_split(os.path.join(a.work, "test.npz"))
    tr = dataset.load_split(os.path.join(a.work, "train.npz"))
    # prompts: one real caption per held-out pair, and one per single primitive from training
    prompts, specs, real_J, real_S = [], [], [], []
    seen = set()
    for i, s in enumerate(te["specs"]):
        key = (s["loco"], s["upper"])
        if key not in seen:
            seen.add(key)
            prompts.append(te["captions"][i][0])
            specs.append(s)
    n_comp = len(prompts)
    seen = set()
    for i, s in enumerate(tr["specs"]):
        single = (s["upper"] is None or s["loco"] == "stand") and s["style"] is None and s["loco"] != "jog"
        key = (s["loco"], s["upper"])
        if single and key not in seen and not (s["loco"] == "stand" and s["upper"] is None):
            seen.add(key)
            prompts.append(tr["captions"][i][0])
            specs.append(s)
    # real clips for the detectors: the held-out test clips and 400 training clips
    o = te["offsets"]
    for i, s in enumerate(te["specs"]):
        real_J.append(features.recover_from_ric(te["features"][o[i]:o[i + 1]]))
        real_S.append(s)
    o = tr["offsets"]
    tr_J = [features.recover_from_ric(tr["features"][o[i]:o[i + 1]]) for i in range(min(400, len(tr["lengths"])))]
    t0 = time.time()
    gen_J, gen_S, gen_P = [], [], []
    for p, s in zip(prompts, specs):
        if a.cli:
            import subprocess
            import tempfile
            with tempfile.TemporaryDirectory() as tmp:
                subprocess.run([a.cli, "generate", "--model", a.model, "--threads", "1", "--samples", str(a.seeds),
                                "--frames", str(a.frames), "--no-render", "--out", tmp, p], check=True,
                               stdout=subprocess.DEVNULL)
                x = np.load(os.path.join(tmp, "features.npy"))
            for b in range(a.seeds):
                gen_J.append(features.recover_from_ric(x[b]))
                gen_S.append(s)
                gen_P.append(p)
            continue
        ids = wp.encode(p)
        idt = torch.tensor([ids] * a.seeds)
        H = torch.from_numpy(bert(idt, torch.ones_like(idt)).detach().numpy())
        pad = torch.zeros(a.seeds, len(ids), dtype=torch.bool)
        g = torch.Generator().manual_seed(1234)
        noise = torch.randn(a.seeds, 51, a.frames, 263, generator=g)
        with torch.no_grad():
            x = sample(mdm, H, pad, noise, scale=float(meta["mdm.guidance_scale"]), steps=50)
        x = x.numpy() * std + mean
        for b in range(a.seeds):
            gen_J.append(features.recover_from_ric(x[b]))
            gen_S.append(s)
            gen_P.append(p)
    k = n_comp * a.seeds
    res = {
        "sampling_s": time.time() - t0,
        "sampler": a.cli or "test/ref/mdm_ref.py",
        "real_heldout_composites": rates(real_J, real_S),
        "real_train_clips": rates(tr_J, tr["specs"][:len(tr_J)]),
        "real_train_false_positive_rates": false_positives(tr_J, tr["specs"][:len(tr_J)]),
        "generated_heldout_composites": rates(gen_J[:k], gen_S[:k]),
        "generated_single_actions": rates(gen_J[k:], gen_S[k:]),
        "prompts": prompts,
    }
    res["generated_foot_speed_on_ground_m_s"] = foot_speed(gen_J)
    res["real_train_foot_speed_on_ground_m_s"] = foot_speed(tr_J)
    print(json.dumps({k: v for k, v in res.items() if k != "prompts"}, indent=1))
    if a.out:
        with open(a.out, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
