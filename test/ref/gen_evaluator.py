"""Fixtures for the T2M evaluator (src/eval/evaluator.cpp, src/eval/eval_metrics.cpp).

The full-size layout twin of finest.tar + GloVe + t2m stats
(weights_converter/twins.py --size full) is converted by
weights_converter/convert.py t2m into eval_full.mact; test/ref/t2m_ref.py runs
the same weights in PyTorch exactly as MDM's get_co_embeddings.

  eval_full.mact        the container
  mot_feats.npy         [N][196][263] un-normalized features (rows past mot_frames are junk)
  mot_frames.npy        [N] frame counts given to the evaluator (not all multiples of 4)
  mot_emb.npy           [N][D] motion embeddings (PyTorch)
  txt_idx.npy / txt_slot.npy / txt_len.npy   [M][22] word rows, one-hot slots, sent_len
  txt_emb.npy           [M][D] text embeddings (PyTorch) of those inputs
  cap_emb.npy           [C][D] text embeddings of CAPTIONS via their hand-tagged tokens
  dev_*.npy             dual MM-dist of (DEV_PROMPTS[i], motion i) from the split parts' tokens
  met_text.npy / met_motion.npy   [96][32] synthetic embeddings; met_ref.npy [r1, r2, r3, mm]
  fid_a.npy / fid_b.npy [200][24], fid_ref.npy; div_a/div_b.npy indices, div_ref.npy
  wrong.mact            a container of another architecture
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "weights_converter"))

from weights_converter.mact import read_mact, write_mact  # noqa: E402
import t2m_ref  # noqa: E402

# Captions in the twin's vocabulary and their spaCy-style tokens (as in test/data/pos_captions.txt).
CAPTIONS = [
    ("a man kicks something or someone with his left leg.",
     "a/DET man/NOUN kick/VERB something/PRON or/CCONJ someone/PRON with/ADP his/DET left/ADJ leg/NOUN"),
    ("a person walks forward while waving his right hand.",
     "a/DET person/NOUN walk/VERB forward/ADV while/SCONJ wave/VERB his/DET right/ADJ hand/NOUN"),
    ("she jumps up and down then turns around in a circle",
     "she/PRON jump/VERB up/ADV and/CCONJ down/ADV then/ADV turn/VERB around/ADV in/ADP a/DET circle/NOUN"),
    ("A person walks, and flies to the moon",  # 'fly', 'moon' are not in the twin vocabulary -> unk
     "a/DET person/NOUN walk/VERB and/CCONJ fly/VERB to/ADP the/DET moon/NOUN"),
]
# Deviation prompts: (prompt, [part tokens]) — two parts, or one when no conjunction.
DEV_PROMPTS = [
    ("a person walks forward while waving his right hand",
     ["a/DET person/NOUN walk/VERB forward/ADV", "wave/VERB his/DET right/ADJ hand/NOUN"]),
    ("a man squats as he lifts his arm",
     ["a/DET man/NOUN squat/VERB", "he/PRON lift/VERB his/DET arm/NOUN"]),
    ("a person runs and jumps", ["a/DET person/NOUN run/VERB", "jump/VERB"]),
    ("a person walks in a circle", ["a/DET person/NOUN walk/VERB in/ADP a/DET circle/NOUN"]),
]
DEV_FRAMES = 120


def build(out):
    wc = os.path.join(ROOT, "weights_converter")
    path = os.path.join(out, "eval_full.mact")
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([sys.executable, os.path.join(wc, "twins.py"), "--out", d, "--size", "full", "--seed", "7",
                        "--what", "t2m"], check=True, stdout=subprocess.DEVNULL)
        subprocess.run([sys.executable, os.path.join(wc, "convert.py"), "t2m",
                        "--ckpt", os.path.join(d, "t2m", "text_mot_match", "model", "finest.tar"),
                        "--glove", os.path.join(d, "glove"),
                        "--mean", os.path.join(d, "dataset", "t2m_mean.npy"),
                        "--std", os.path.join(d, "dataset", "t2m_std.npy"),
                        "--type", "f32", "-o", path], check=True, stdout=subprocess.DEVNULL)
    return path


def texts(ev, token_lists):
    rows = [ev.text_input(t) for t in token_lists]
    return (np.stack([r[0] for r in rows]), np.stack([r[1] for r in rows]), np.array([r[2] for r in rows]),
            np.stack([r[3] for r in rows]), np.stack([r[4] for r in rows]))


def embed(ev, token_lists, feats, frames):
    we, po, cl, _, _ = texts(ev, token_lists)
    mi = [ev.motion_input(f[:n]) for f, n in zip(feats, frames)]
    return ev.embeddings(we, po, cl, np.stack([m[0] for m in mi]), np.array([m[1] for m in mi]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    torch.set_num_threads(2)
    meta, tensors, _ = read_mact(build(a.out))
    ev = t2m_ref.Evaluator(meta, tensors)
    rng = np.random.default_rng(11)
    # motions: smooth random features around the evaluator mean, various lengths
    frames = np.array([196, 120, 37, 4, 63, 196, 160, 8], np.int32)
    N = len(frames)
    t = np.arange(196)[None, :, None]
    feats = (ev.mean[None, None, :] + ev.std[None, None, :] *
             (np.sin(t * rng.uniform(0.02, 0.3, (N, 1, 263)) + rng.uniform(0, 6, (N, 1, 263))) +
              0.3 * rng.standard_normal((N, 196, 263)))).astype(np.float32)
    # text inputs: random in-vocabulary tokens of various lengths, with random POS
    words = ev.words
    tok_lists = []
    for n in [1, 5, 12, 19, 20, 25]:
        tok_lists.append(["%s/%s" % (words[rng.integers(3, len(words))], t2m_ref.POS[rng.integers(0, 15)])
                          for _ in range(n)])
    tok_lists += [[c[1].split()][0] for c in CAPTIONS]
    # pair each motion with a text for the batched call (the wrapper's sort/permutation is exercised)
    pair_tok = (tok_lists * 2)[:N]
    txt, mot = embed(ev, pair_tok, feats, frames)
    np.save(os.path.join(a.out, "mot_feats.npy"), feats)
    np.save(os.path.join(a.out, "mot_frames.npy"), frames)
    np.save(os.path.join(a.out, "mot_emb.npy"), mot.astype(np.float32))
    _, _, cl, idx, slot = texts(ev, tok_lists)
    # text embeddings of every token list (second batch, motions reused only as a carrier)
    M = len(tok_lists)
    fe = np.concatenate([feats] * 2)[:M]
    fr = np.concatenate([frames] * 2)[:M]
    txt_all, _ = embed(ev, tok_lists, fe, fr)
    np.save(os.path.join(a.out, "txt_idx.npy"), idx.astype(np.int32))
    np.save(os.path.join(a.out, "txt_slot.npy"), slot.astype(np.int32))
    np.save(os.path.join(a.out, "txt_len.npy"), cl.astype(np.int32))
    np.save(os.path.join(a.out, "txt_emb.npy"), txt_all.astype(np.float32))
    np.save(os.path.join(a.out, "cap_emb.npy"), txt_all[M - len(CAPTIONS):].astype(np.float32))
    with open(os.path.join(a.out, "captions.txt"), "w") as f:
        for c in CAPTIONS:
            f.write(c[0] + "\n")
    # deviation: part embeddings vs motion i (first DEV_FRAMES frames)
    D = len(DEV_PROMPTS)
    dev_feats = feats[:D, :DEV_FRAMES]
    dual, pre, suf, nparts = [], [], [], []
    for i, (p, parts) in enumerate(DEV_PROMPTS):
        te, me = embed(ev, [s.split() for s in parts], np.stack([feats[i]] * len(parts)), [DEV_FRAMES] * len(parts))
        d = [float(np.linalg.norm(te[k] - me[k])) for k in range(len(parts))]
        pre.append(d[0])
        suf.append(d[1] if len(d) > 1 else 0.0)
        dual.append(float(np.sqrt(sum(x * x for x in d))))
        nparts.append(len(parts))
    np.save(os.path.join(a.out, "dev_feats.npy"), np.ascontiguousarray(dev_feats))
    np.save(os.path.join(a.out, "dev_ref.npy"), np.array([dual, pre, suf, nparts], np.float64))
    with open(os.path.join(a.out, "dev_prompts.txt"), "w") as f:
        for p, _ in DEV_PROMPTS:
            f.write(p + "\n")
    # metrics on synthetic embeddings (numpy, utils/metrics.py)
    mt = rng.standard_normal((96, 32)).astype(np.float32)
    mm = (mt + 1.6 * rng.standard_normal((96, 32))).astype(np.float32)
    top, mmd = t2m_ref.matching(mt, mm)
    np.save(os.path.join(a.out, "met_text.npy"), mt)
    np.save(os.path.join(a.out, "met_motion.npy"), mm)
    np.save(os.path.join(a.out, "met_ref.npy"), np.array([top[0], top[1], top[2], mmd], np.float64))
    fa = rng.standard_normal((200, 24)).astype(np.float32)
    fb = (rng.standard_normal((180, 24)) @ rng.standard_normal((24, 24)) * 0.5 + 0.3).astype(np.float32)
    np.save(os.path.join(a.out, "fid_a.npy"), fa)
    np.save(os.path.join(a.out, "fid_b.npy"), fb)
    np.save(os.path.join(a.out, "fid_ref.npy"), np.array([t2m_ref.fid(fa, fb), t2m_ref.fid(fa, fa[:150])]))
    first = rng.choice(96, 60, replace=False)
    second = rng.choice(96, 60, replace=False)
    np.save(os.path.join(a.out, "div_a.npy"), first.astype(np.int32))
    np.save(os.path.join(a.out, "div_b.npy"), second.astype(np.int32))
    np.save(os.path.join(a.out, "div_ref.npy"), np.array([t2m_ref.diversity(mm, first, second)]))
    write_mact(os.path.join(a.out, "wrong.mact"), {"general.architecture": "mdm_trans_dec"},
               [("x", np.zeros((4,), np.float32), "f32")])


if __name__ == "__main__":
    main()
