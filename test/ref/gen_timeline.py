"""Fixtures for STMC timelines (docs/timeline.md): a PyTorch reference of the
spatio-temporal stitching on the small MDM twin, with injected noise.

The reference follows nv-tlabs/stmc (src/stmc.py process_timeline,
combine_features_intervals; integration/stmc_mdm/stmc_wrapper.py: every crop a
window of `window` frames from its start; bptools.py: the 263-d split by body
part), written here from the algorithm, without the C++ code. Differences kept
on purpose, as in the library: SINC ties go to the first interval (STMC
shuffles), the window is the longest crop (STMC's MDM integration: 196), a
transition crop contributes the unconditional branch (with CFG its
conditional pass has zero text, so both branches agree in exact arithmetic).

Per run NAME (RUNS: a timeline and the window, -1 = every crop on its own frames):
  NAME.txt            the timeline in STMC's format
  NAME_plan.npy       int64 [crops, 3]: start, length, text index (-1 = unconditional)
  NAME_shape.npy      int64 [3]: n_frames, window, buffer_frames
  NAME_noise.npy      float32 [1 + 50, buffer_frames, 263]
  NAME_features.npy   float32 [n_frames, 263] un-normalized features of the sample
and small_f32.mact (gen_mdm.py's small twin, seed 99).
"""
import argparse
import os
import sys

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import distilbert_ref  # noqa: E402
import gen_mdm  # noqa: E402
import mdm_ref  # noqa: E402

F = 263
STEPS = 50
FPS = 20
PARTS = ["left arm", "right arm", "legs", "head", "spine"]

TIMELINES = {
    # two tracks, two intervals, one transition (at 1 s, on the right arm)
    "two": [("a person walks forward", 0.0, 2.0, ["legs"]),
            ("a person waves his right hand", 1.0, 2.0, ["right arm"])],
    # longer than MDM's 196 frames: two legs intervals in sequence and an arm interval across the cut
    "long": [("a person walks forward", 0.0, 5.0, ["legs"]),
             ("a person jumps", 5.0, 10.5, ["legs"]),
             ("a person waves his right hand", 3.0, 7.0, ["right arm"])],
}

RUNS = {"two": ("two", 0), "long": ("long", 0), "long_exact": ("long", -1)}  # name: (timeline, window)

# HumanML3D joints -> body part (STMC bptools.py MAPPING, 22-joint version)
JOINT_PART = {
    "left arm": [13, 16, 18, 20], "right arm": [14, 17, 19, 21],
    "legs": [0, 1, 2, 4, 5, 7, 8, 10, 11], "head": [12, 15], "spine": [3, 6, 9],
}


def part_features():
    """Feature indices per part, as bptools._split_by_body_parts_guoh3dfeats concatenates them."""
    feats = np.arange(F)
    root, ric, rot, vel, foot = feats[:4], feats[4:67], feats[67:193], feats[193:259], feats[259:]
    ric, rot, vel = ric.reshape(21, 3), rot.reshape(21, 6), vel.reshape(22, 3)
    out = {}
    for bp in PARTS:
        j = np.array(sorted(JOINT_PART[bp]))
        jm1 = j[j >= 1] - 1  # ric/rot have no pelvis row
        idx = np.concatenate([ric[jm1].ravel(), rot[jm1].ravel(), vel[j].ravel()])
        if bp == "legs":
            idx = np.concatenate([idx, root, foot])
        out[bp] = torch.from_numpy(np.sort(idx))
    assert sorted(np.concatenate([out[b].numpy() for b in PARTS]).tolist()) == list(range(F))
    return out


def plan(timeline, overlap, window=0):
    """process_timeline: returns crops [(start, len, text)], pieces {bp: [(crop, out0, out1, crop0, sign)]}."""
    iv = [(t, int(FPS * s), int(FPS * e), frozenset(p)) for t, s, e, p in timeline]
    m = min(x[1] for x in iv)
    iv = [(t, s - m, e - m, p) for t, s, e, p in iv]
    max_t = max(x[2] for x in iv)
    pts = sorted(set(x[1] for x in iv) | set(x[2] for x in iv))
    bp_tl = {bp: [] for bp in PARTS}  # bp -> [[index, start, end]]
    for left, right in zip(pts[:-1], pts[1:]):
        idx = [i for i, x in enumerate(iv) if x[1] <= left and right <= x[2]]
        legs = [i for i in idx if "legs" in iv[i][3]]
        cand = sorted(legs or idx, key=lambda i: -len(iv[i][3]))  # stable: ties -> first given
        base = cand[0]
        owner = {bp: base for bp in PARTS}
        for i in sorted([i for i in idx if i != base], key=lambda i: -len(iv[i][3])):
            for bp in iv[i][3]:
                owner[bp] = i
        for bp in PARTS:
            if bp_tl[bp] and bp_tl[bp][-1][0] == owner[bp]:
                bp_tl[bp][-1][2] = right
            else:
                bp_tl[bp].append([owner[bp], left, right])
    ol, orr = overlap // 2, overlap - overlap // 2
    lo = lambda f: max(f - ol, 0)  # noqa: E731
    hi = lambda f: min(f + orr, max_t)  # noqa: E731
    crops = [(lo(s), hi(e) - lo(s), i) for i, (_, s, e, _) in enumerate(iv)]
    pieces = {bp: [] for bp in PARTS}
    for bp in PARTS:
        for i, s, e in bp_tl[bp]:
            pieces[bp].append((i, lo(s), hi(e), lo(s) - crops[i][0], 1))
    for x in pts[1:-1]:
        bps = [bp for bp in PARTS if any(s == x for _, s, _ in bp_tl[bp])]
        assert bps
        c = len(crops)
        crops.append((lo(x), hi(x) - lo(x), -1))
        for bp in bps:
            pieces[bp].append((c, lo(x), hi(x), 0, -1))
    W = max(window, max(c[1] for c in crops))
    wins = [c[1] if window < 0 else W for c in crops]  # window -1: every crop on its own frames
    L = max([max_t] + [c[0] + w for c, w in zip(crops, wins)])
    return [x[0] for x in iv], crops, pieces, max_t, W, L, wins


def stitch(pred, pieces, fidx, L):
    x0 = torch.zeros(L, F)
    for bp in PARTS:
        cols = fidx[bp]
        for c, o0, o1, c0, sign in pieces[bp]:
            val = pred[c, c0:c0 + (o1 - o0)][:, cols]
            x0[o0:o1, cols] = x0[o0:o1, cols] + sign * val
    return x0


def sample(model, bert, voc, timeline, noise_rng, overlap=10, window=0):
    texts, crops, pieces, T, W, L, wins = plan(timeline, overlap, window)
    ids = [[101] + [voc[w] for w in t.split()] + [102] for t in texts]
    N = max(len(r) for r in ids)
    B = len(crops)
    id_arr = np.zeros((len(ids), N), dtype=np.int32)
    mask = np.zeros((len(ids), N), dtype=np.int32)
    for b, r in enumerate(ids):
        id_arr[b, :len(r)] = r
        mask[b, :len(r)] = 1
    Ht = torch.from_numpy(distilbert_ref.encode(bert, id_arr, mask))
    H = torch.zeros(B, N, Ht.shape[-1])
    H[:len(texts)] = Ht
    pad = torch.ones(B, N, dtype=torch.bool)
    pad[:len(texts)] = torch.from_numpy(mask == 0)
    pad[len(texts):, :2] = False
    noise = torch.from_numpy(noise_rng.normal(size=(1 + STEPS, L, F)).astype(np.float32))
    fidx = part_features()
    sch = mdm_ref.cosine_schedule(STEPS)
    ext = lambda a, t: torch.from_numpy(a)[torch.tensor([t])].float()  # noqa: E731
    x = noise[0].clone()
    is_text = torch.tensor([c[2] >= 0 for c in crops])[:, None, None]
    for k in range(STEPS):
        t = STEPS - 1 - k
        if window < 0:  # one pass per crop on its own frames, padded to W only for stacking
            pred = torch.zeros(B, W, F)
            for c, (s, n, _) in enumerate(crops):
                xc = x[s:s + n][None]
                oc = model(xc, t, H[c:c + 1], pad[c:c + 1], uncond=False)
                ou = model(xc, t, H[c:c + 1], pad[c:c + 1], uncond=True)
                pred[c, :n] = (ou + 2.5 * (oc - ou) if crops[c][2] >= 0 else ou)[0]
        else:
            xb = torch.stack([x[s:s + W] for s, _, _ in crops])
            oc = model(xb, t, H, pad, uncond=False)
            ou = model(xb, t, H, pad, uncond=True)
            pred = torch.where(is_text, ou + 2.5 * (oc - ou), ou)
        x0 = stitch(pred, pieces, fidx, L)
        mean = ext(sch["coef1"], t) * x0 + ext(sch["coef2"], t) * x
        sigma = torch.exp(0.5 * ext(sch["posterior_log_variance_clipped"], t)) if t > 0 else torch.zeros(1)
        x = mean + sigma * noise[1 + k]
    plan_arr = np.array([[s, n, i] for s, n, i in crops], dtype=np.int64)
    return x[:T], noise, plan_arr, np.array([T, W, L], dtype=np.int64)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    torch.set_num_threads(max(1, min(2, os.cpu_count() or 1)))
    sv = lambda name, a: np.save(os.path.join(args.out, name), np.ascontiguousarray(a))  # noqa: E731
    path = os.path.join(args.out, "small_f32.mact")
    D, L, H, FF, bhp, storage, with_bert = gen_mdm.MODELS["small_f32"]
    gen_mdm.write_twin(path, D, L, H, FF, bhp, storage, seed=99, with_bert=with_bert)
    meta, _, model = gen_mdm.load_ref(path)
    bert = distilbert_ref.from_mact(path)
    voc = {w: i for i, w in enumerate(gen_mdm.vocab())}
    mean = torch.from_numpy(np.asarray(meta["motion.mean"], dtype=np.float32))
    std = torch.from_numpy(np.asarray(meta["motion.std"], dtype=np.float32))
    rng = np.random.default_rng(20261221)
    for name, (tl_name, window) in RUNS.items():
        tl = TIMELINES[tl_name]
        with torch.inference_mode():
            x, noise, plan_arr, shape = sample(model, bert, voc, tl, rng, window=window)
        with open(os.path.join(args.out, name + ".txt"), "w") as f:
            for text, s, e, parts in tl:
                f.write(" # ".join([text, str(s), str(e)] + parts) + "\n")
        sv(name + "_plan.npy", plan_arr)
        sv(name + "_shape.npy", shape)
        sv(name + "_noise.npy", noise.numpy())
        sv(name + "_features.npy", (x * std + mean).numpy())
        print("gen_timeline: %s done (%d frames, window %d, %d crops)" % (name, shape[0], shape[1], len(plan_arr)),
              flush=True)


if __name__ == "__main__":
    main()
