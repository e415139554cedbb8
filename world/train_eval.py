"""Contrastive training of a small T2M-architecture text/motion evaluator on the world
(networks as docs/evaluator.md §2: MovementConvEncoder, MotionEncoderBiGRUCo, TextEncoderBiGRUCo).

Word vectors: GloVe-like vectors of our own for the world's lemmas: a window-5 co-occurrence
matrix over the training captions, PPMI, truncated SVD (k = 48, scaled by sqrt of the singular
values), mapped to 300-d by a fixed random orthonormal projection; sos/eos/unk get small random
vectors. Tokens are 'lemma/POS' from captions.LEXICON, wrapped as the dataset does (sos, <= 20
tokens, eos, unk padding to 22), POS one-hots with the VIP lists (docs/evaluator.md §5.3).
Motion: features normalized with the evaluator statistics (here the training Mean / group Std,
float64), lengths cut to a multiple of 4, zero padding to 196, contacts dropped (259 dims).
Loss: T2M's contrastive loss (margin 10): squared distance for matching pairs, squared hinge
(10 - d) for every pair in the batch whose text names a primitive (or side / style) the clip does
not contain. Part positives (default; --no-part-positives gives the previous model): about a third
of the text slots (--part-frac) hold a part text instead of a full caption. Part texts come from the
caption grammar, seeded per clip: the locomotion as a sentence ("a person walks backward") and as a
gerund fragment ("walking backward"), the upper-body action as a gerund fragment ("waving his right
hand"), a present-tense fragment ("waves his right hand") and a sentence; a styled clip also gets its
styled locomotion sentence. A part text is a positive for every clip in the batch that contains what it
names (the side of a one-handed action included, when the text names one) and a negative for every
other clip. Without part positives, a part caption of a composite clip is neither. The movement
encoder is trained jointly (T2M pre-trains it as an autoencoder; we do not).
Resumable from OUT/ckpt.pt.

    /usr/bin/python3 world/train_eval.py --data build/world --out build/world/eval --steps 2000
writes OUT/t2m/text_mot_match/model/finest.tar, OUT/glove/our_vab_{data.npy,words.pkl,idx.pkl},
OUT/t2m_mean.npy, OUT/t2m_std.npy.

    /usr/bin/python3 world/train_eval.py --data build/world --report build/world/eval_v3
prints the per-part report of a trained folder (part_report: own vs lacking part MM-dist on the
held-out composites, part R-precision, the dual on fresh one-part clips of each held-out pair).
"""
import argparse
import json
import math
import os
import pickle
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "test", "ref"))
import captions as C  # noqa: E402
import dataset  # noqa: E402
from t2m_ref import POS, VIP  # noqa: E402  (T2M's POS slots and VIP word lists, docs/evaluator.md §5.3)

HP = dict(dim_word=300, dim_pos=15, text_hidden=128, motion_hidden=192, coemb=128, movement_hidden=128,
          movement_latent=128, dim_pose=263, max_text_len=20, max_motion_length=196, unit_length=4)


class MovementConvEncoder(nn.Module):
    def __init__(self, inp, hid, out):
        super().__init__()
        self.main = nn.Sequential(nn.Conv1d(inp, hid, 4, 2, 1), nn.Dropout(0.2), nn.LeakyReLU(0.2, inplace=True),
                                  nn.Conv1d(hid, out, 4, 2, 1), nn.Dropout(0.2), nn.LeakyReLU(0.2, inplace=True))
        self.out_net = nn.Linear(out, out)

    def forward(self, x):
        return self.out_net(self.main(x.permute(0, 2, 1)).permute(0, 2, 1))


class BiGRUCo(nn.Module):
    """TextEncoderBiGRUCo (word_size given) or MotionEncoderBiGRUCo (word_size None)."""

    def __init__(self, inp, hid, out, word_size=None, pos_size=15):
        super().__init__()
        self.text = word_size is not None
        if self.text:
            self.pos_emb = nn.Linear(pos_size, word_size)
            self.input_emb = nn.Linear(word_size, hid)
            self.output_net = nn.Sequential(nn.Linear(2 * hid, out), nn.LayerNorm(out), nn.LeakyReLU(0.2, True),
                                            nn.Linear(out, out))
        else:
            self.input_emb = nn.Linear(inp, hid)
            self.output_net = nn.Sequential(nn.Linear(2 * hid, hid), nn.LayerNorm(hid), nn.LeakyReLU(0.2, True),
                                            nn.Linear(hid, out))
        self.gru = nn.GRU(hid, hid, batch_first=True, bidirectional=True)
        self.hidden = nn.Parameter(torch.randn((2, 1, hid), requires_grad=True))

    def forward(self, x, lens, pos=None):
        if self.text:
            x = x + self.pos_emb(pos)
        h = self.input_emb(x)
        h0 = self.hidden.repeat(1, x.shape[0], 1)
        packed = nn.utils.rnn.pack_padded_sequence(h, lens.cpu(), batch_first=True, enforce_sorted=False)
        _, hn = self.gru(packed, h0)
        return self.output_net(torch.cat([hn[0], hn[1]], -1))


def glove_like(token_lists, dim=300, k=48, seed=0):
    words = ["sos", "eos", "unk"]
    for toks in token_lists:
        for t in toks:
            w = t.split("/")[0]
            if w not in words:
                words.append(w)
    idx = {w: i for i, w in enumerate(words)}
    V = len(words)
    M = np.zeros((V, V))
    for toks in token_lists:
        ids = [idx[t.split("/")[0]] for t in toks]
        for i, a in enumerate(ids):
            for j in range(max(0, i - 5), min(len(ids), i + 6)):
                if j != i:
                    M[a, ids[j]] += 1.0 / abs(i - j)
    tot = M.sum()
    pr = M.sum(1, keepdims=True) / tot
    pc = M.sum(0, keepdims=True) / tot
    with np.errstate(divide="ignore"):
        pmi = np.log(np.maximum(M / tot, 1e-30) / np.maximum(pr * pc, 1e-30))
    ppmi = np.where(M > 0, np.maximum(pmi, 0), 0)
    U, S, _ = np.linalg.svd(ppmi)
    k = min(k, V - 1)
    E = U[:, :k] * np.sqrt(S[:k])
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((dim, k)))
    E = E @ Q.T
    E[:3] = rng.standard_normal((3, dim)) * 0.05
    E /= np.maximum(np.linalg.norm(E, axis=1, keepdims=True), 1e-6)
    return words, idx, E.astype(np.float32)


def text_arrays(tokens, idx, E):
    """(word vectors [22,300], pos one-hots [22,15], sent_len) as the T2M dataset builds them."""
    toks = list(tokens)[:20]
    toks = ["sos/OTHER"] + toks + ["eos/OTHER"]
    n = len(toks)
    toks += ["unk/OTHER"] * (22 - n)
    vip = {w: k for k, ws in VIP.items() for w in ws.split()}
    wv = np.zeros((22, E.shape[1]), np.float32)
    oh = np.zeros((22, 15), np.float32)
    for i, t in enumerate(toks):
        w, p = t.split("/")
        if w in idx:
            wv[i] = E[idx[w]]
            oh[i, POS.index(vip[w] if w in vip else (p if p in POS else "OTHER"))] = 1
        else:
            wv[i] = E[idx["unk"]]
            oh[i, 14] = 1
    return wv, oh, n


def spec_parts(s):
    """the primitives a caption of this clip names: a standing upper-body clip names only the action."""
    one = s["upper"] in ("wave_one", "raise_one", "punch", "point", "dribble", "drink", "scratch_head")
    p = set()
    if s["upper"]:
        p.add((s["upper"], s["side"] if one else -1))
    if s["loco"] != "stand" or not s["upper"]:
        p.add((s["loco"],))
    if s["style"]:
        p.add(("style", s["style"]))
    return frozenset(p)


ONE_HANDED = ("wave_one", "raise_one", "punch", "point", "dribble", "drink", "scratch_head")
ANY_SIDE = -2


def clip_parts(s):
    """spec_parts plus a side-agnostic entry (upper, ANY_SIDE) for a one-handed action, so that a part
    text which names no side ("throws punches") is covered by a clip of either side."""
    p = set(spec_parts(s))
    if s["upper"] in ONE_HANDED:
        p.add((s["upper"], ANY_SIDE))
    return frozenset(p)


def part_texts(s, rng):
    """Part texts of a clip from the caption grammar, as groups [(text, named primitives), ...] (one group
    for the locomotion, one for the upper-body action). A standing upper-body clip has no locomotion
    group (its captions name only the action, as spec_parts)."""
    params = s["params"]
    lo, up, st = s["loco"], s["upper"], s["style"]
    lp = params["loco"]
    groups = []

    def subj():
        return C.SUBJECTS[int(rng.integers(len(C.SUBJECTS)))]

    if lo != "stand" or not up:
        key = C._loco_key(s, params)
        g = []
        for pres, ger in C.LOCO[key]:
            sj, poss = subj()
            g.append(("%s %s" % (sj, C._fill(pres, rng, poss, lp.get("side", 0), lp.get("clockwise", False))),
                      frozenset([(lo,)])))
            sj, poss = subj()
            g.append((C._fill(ger, rng, poss, lp.get("side", 0), lp.get("clockwise", False)), frozenset([(lo,)])))
        if st:
            for _ in range(2):
                g.append((C.caption(dict(s, upper=None), params, rng), frozenset([(lo,), ("style", st)])))
        groups.append(g)
    if up:
        g = []
        side = s["side"]
        for pres, ger in C.UPPER[up]:
            named = frozenset([(up, (side if "{side}" in pres else ANY_SIDE) if up in ONE_HANDED else -1)])
            for form in range(3):
                sj, poss = subj()
                t = C._fill(ger if form == 0 else pres, rng, poss, side, False)
                g.append((t if form < 2 else "%s %s" % (sj, t), named))
        groups.append(g)
    return groups


def spec_key(s):
    one = s["upper"] in ("wave_one", "raise_one", "punch", "point", "dribble", "drink", "scratch_head")
    return (s["loco"], s["upper"], s["style"], s["side"] if one else -1)


class Evaluator(nn.Module):
    def __init__(self):
        super().__init__()
        h = HP
        self.movement_encoder = MovementConvEncoder(h["dim_pose"] - 4, h["movement_hidden"], h["movement_latent"])
        self.motion_encoder = BiGRUCo(h["movement_latent"], h["motion_hidden"], h["coemb"])
        self.text_encoder = BiGRUCo(None, h["text_hidden"], h["coemb"], word_size=h["dim_word"])

    def motion(self, x, lens):
        m = self.movement_encoder(x[..., :-4])
        return self.motion_encoder(m, lens // 4)

    def textemb(self, wv, oh, n):
        return self.text_encoder(wv, n, oh)


def motion_batch(X, off, lens, idx, rng, crop=True):
    x = torch.zeros(len(idx), 196, 263)
    L = np.zeros(len(idx), np.int64)
    for b, i in enumerate(idx):
        n = int(lens[i])
        if crop and rng.uniform() < 0.3 and n >= 48:   # T2M's random -1 unit crop variation
            n -= 4
        n = min(n, 196) // 4 * 4
        s0 = off[i] + (int(rng.integers(lens[i] - n + 1)) if crop else 0)
        x[b, :n] = X[s0:s0 + n]
        L[b] = n
    return x, torch.from_numpy(L)


def r_precision(model, X, off, lens, T, specs, rng, pool=32, rounds=4):
    """Top-1/2/3 retrieval rate of the matching caption among `pool` (docs/evaluator.md §7.2)."""
    hits = np.zeros(3)
    tot = 0
    keys = [spec_key(s) for s in specs]
    with torch.no_grad():
        for _ in range(rounds):
            perm = rng.permutation(len(lens))
            for s in range(0, len(perm) - pool + 1, pool):
                idx = perm[s:s + pool]
                x, L = motion_batch(X, off, lens, idx, rng, crop=False)
                mo = model.motion(x, L)
                wv, oh, n = (torch.stack([T[i][j] for i in idx]) for j in range(3))
                te = model.textemb(wv, oh, n)
                d = torch.cdist(te, mo)
                order = d.argsort(1)
                for r in range(pool):
                    # a caption counts as matched by any clip of the same primitive combination
                    same = [k for k in range(pool) if keys[idx[k]] == keys[idx[r]]]
                    rank = min(int((order[r] == k).nonzero()[0]) for k in same)
                    hits += np.array([rank < 1, rank < 2, rank < 3])
                    tot += 1
    return hits / max(tot, 1)


UPPER_LEMMAS = set("wave raise lift put throw punch clap point hold stretch dribble bounce take drink scratch".split())


def canonical_parts(s, side=None):
    """("a person <locomotion>", "<upper-body gerund>", named, named) from the grammar's first templates."""
    params = s["params"]
    lp = params["loco"]
    side = s["side"] if side is None else side
    pres = C.LOCO[C._loco_key(s, params)][0][0]
    upres, uger = C.UPPER[s["upper"]][0]
    pre = "a person " + C._fill(pres, None, "his", lp.get("side", 0), lp.get("clockwise", False))
    suf = C._fill(uger, None, "his", side, False)
    one = s["upper"] in ONE_HANDED
    return pre, suf, frozenset([(s["loco"],)]), frozenset([(s["upper"], (side if "{side}" in upres else ANY_SIDE)
                                                            if one else -1)])


def part_report(model, idx, E, data, seed=8, pool=32, rounds=4):
    """Per-part MM-dist on the held-out composites (test split): own parts vs clips lacking the part,
    the dual MM-dist, a part-level R-precision, and the dual on fresh one-part clips of each pair."""
    import compose
    import features
    te = dataset.load_split(os.path.join(data, "test.npz"))
    mean = np.load(os.path.join(data, "Mean.npy")).astype(np.float64)
    std = np.load(os.path.join(data, "Std.npy")).astype(np.float64)
    model.eval()
    rng = np.random.default_rng(seed + 123)

    def temb(texts):
        out = []
        with torch.no_grad():
            for k in range(0, len(texts), 256):
                arr = [text_arrays(C.pos_tokens(t), idx, E) for t in texts[k:k + 256]]
                wv = torch.from_numpy(np.stack([q[0] for q in arr]))
                oh = torch.from_numpy(np.stack([q[1] for q in arr]))
                n = torch.tensor([q[2] for q in arr])
                out.append(model.textemb(wv, oh, n))
        return torch.cat(out)

    def memb(Xn, off, lens):
        out = []
        with torch.no_grad():
            for k in range(0, len(lens), 50):
                x, L = motion_batch(Xn, off, lens, np.arange(k, min(k + 50, len(lens))), rng, crop=False)
                out.append(model.motion(x, L))
        return torch.cat(out)

    Xte = torch.from_numpy((te["features"] - mean) / std).float()
    mo = memb(Xte, te["offsets"], te["lengths"])
    specs = te["specs"]
    cp = [clip_parts(s) for s in specs]
    N = len(specs)
    rep = {}
    # (a) canonical parts and (b) the test captions split as the deviation measure splits them
    for kind in ("canonical", "caption_split"):
        texts, named, owner, role = [], [], [], []
        for i, s in enumerate(specs):
            pre, suf, npre, nsuf = canonical_parts(s)
            if kind == "canonical":
                texts += [pre, suf]
                named += [npre, nsuf]
                owner += [i, i]
                role += ["prefix", "suffix"]
                continue
            for c in te["captions"][i]:
                sp = C.split_prompt(c)
                if sp is None or not sp[0].strip() or not sp[1].strip():
                    continue
                for r, frag in zip(("prefix", "suffix"), sp):
                    up = any(C.LEXICON[w][0] in UPPER_LEMMAS for w in C.words(frag))
                    texts.append(frag)
                    named.append(nsuf if up else npre)
                    owner.append(i)
                    role.append(r)
        D = torch.cdist(temb(texts), mo).numpy()           # [texts, clips]
        owner = np.array(owner)
        role = np.array(role)
        own = D[np.arange(len(texts)), owner]
        lack = np.array([[not (named[t] <= cp[j]) for j in range(N)] for t in range(len(texts))])
        lack_mean = np.array([D[t, lack[t]].mean() for t in range(len(texts))])
        r = {}
        for ro in ("prefix", "suffix"):
            m = role == ro
            r[ro] = {"own": float(own[m].mean()), "lacking": float(lack_mean[m].mean()),
                     "gap": float((lack_mean[m] - own[m]).mean()), "n": int(m.sum())}
        if kind == "canonical":
            # issue 15's bar: per held-out pair, the mean lacking ÷ own distance of each part
            per = {}
            for ro in ("prefix", "suffix"):
                keys = ["%s+%s" % (specs[o]["loco"], specs[o]["upper"]) for o in owner]
                for k in sorted(set(keys)):
                    m = (role == ro) & (np.array(keys) == k)
                    per.setdefault(k, {})[ro] = float(lack_mean[m].mean() / own[m].mean())
            r["separation_per_pair"] = per
            for ro in ("prefix", "suffix"):
                r[ro]["separation_min"] = float(min(v[ro] for v in per.values()))
                r[ro]["separation_mean_ratio"] = float(lack_mean[role == ro].mean() / own[role == ro].mean())
            r["dual_own"] = float(np.sqrt(own[role == "prefix"] ** 2 + own[role == "suffix"] ** 2).mean())
            # part R-precision: the clip's own part text ranks it among pool-1 clips lacking that part
            hits, tot = {"prefix": np.zeros(3), "suffix": np.zeros(3)}, {"prefix": 0, "suffix": 0}
            for _ in range(rounds):
                for t in range(len(texts)):
                    cand = np.nonzero(lack[t])[0]
                    if len(cand) < pool - 1:
                        continue
                    js = rng.choice(cand, pool - 1, replace=False)
                    rank = int((D[t, js] < D[t, owner[t]]).sum())
                    hits[role[t]] += np.array([rank < 1, rank < 2, rank < 3])
                    tot[role[t]] += 1
            for ro in ("prefix", "suffix"):
                r[ro]["part_r_precision"] = (hits[ro] / max(tot[ro], 1)).tolist()
            r["part_r_precision"] = ((hits["prefix"] + hits["suffix"]) / max(1, tot["prefix"] + tot["suffix"])).tolist()
        rep[kind] = r
    # (c) the dual MM-dist of each held-out pair's canonical prompt (right side) on: held-out clips of
    # the pair (both parts), fresh locomotion-only clips, fresh standing upper-body-only clips
    held = sorted(set((s["loco"], s["upper"]) for s in specs))
    frng = np.random.default_rng(seed + 321)
    groups = {"both": [], "loco_only": [], "upper_only": []}
    pairs = {}
    for lo, up in held:
        both = [i for i, s in enumerate(specs) if s["loco"] == lo and s["upper"] == up
                and (s["side"] == 1 or up not in ONE_HANDED)]
        fresh = {}
        for g, spec in (("loco_only", dict(loco=lo, upper=None, side=1, style=None)),
                        ("upper_only", dict(loco="stand", upper=up, side=1, style=None))):
            fs, ps = [], []
            for _ in range(8):
                T = int(frng.integers(60, 121))
                J, _, params = compose.synthesize(spec, frng, T)
                f, _ = features.process(J)
                fs.append(((f - mean) / std).astype(np.float32))
                ps.append(params)
            lens = np.array([len(f) for f in fs])
            off = np.concatenate([[0], np.cumsum(lens)])
            fresh[g] = memb(torch.from_numpy(np.concatenate(fs)), off, lens)
        s0 = dict(specs[both[0]], side=1)
        pre, suf, _, _ = canonical_parts(s0, side=1)
        tp = temb([pre, suf])
        row = {"prompt": pre + " while " + suf}
        res = {}
        for g, m in (("both", mo[both]), ("loco_only", fresh["loco_only"]), ("upper_only", fresh["upper_only"])):
            dd = torch.cdist(tp, m).numpy()
            dual = np.sqrt(dd[0] ** 2 + dd[1] ** 2)
            res[g] = dual
            row[g] = {"prefix": float(dd[0].mean()), "suffix": float(dd[1].mean()), "dual": float(dual.mean())}
        for g in ("loco_only", "upper_only"):
            row["auc_vs_" + g] = float((res["both"][:, None] < res[g][None, :]).mean())
            groups[g].append(row["auc_vs_" + g])
        groups["both"].append(row["both"]["dual"])
        pairs["%s+%s" % (lo, up)] = row
    rep["pairs"] = pairs
    rep["dual_summary"] = {g: float(np.mean([p[g]["dual"] for p in pairs.values()]))
                           for g in ("both", "loco_only", "upper_only")}
    rep["dual_summary"].update({"auc_vs_loco_only": float(np.mean(groups["loco_only"])),
                                "auc_vs_upper_only": float(np.mean(groups["upper_only"]))})
    return rep


def load_trained(folder):
    """Evaluator and word vectors from a train_eval.py output folder, or from a converted .mact."""
    model = Evaluator()
    if folder.endswith(".mact"):
        sys.path.insert(0, os.path.join(ROOT, "weights_converter"))
        from mact import read_mact
        meta, t, _ = read_mact(folder)
        for name in ("text_encoder", "motion_encoder", "movement_encoder"):
            sub = getattr(model, name)
            pre = "t2m.%s." % name
            sub.load_state_dict({k[len(pre):]: torch.from_numpy(np.array(v, np.float32)) for k, v in t.items()
                                 if k.startswith(pre)})
        words = list(meta["t2m.glove.words"])
        return model.eval(), {w: i for i, w in enumerate(words)}, np.asarray(t["t2m.glove.vectors"], np.float32)
    s = torch.load(os.path.join(folder, "t2m", "text_mot_match", "model", "finest.tar"))
    model.text_encoder.load_state_dict(s["text_encoder"])
    model.motion_encoder.load_state_dict(s["motion_encoder"])
    model.movement_encoder.load_state_dict(s["movement_encoder"])
    E = np.load(os.path.join(folder, "glove", "our_vab_data.npy"))
    with open(os.path.join(folder, "glove", "our_vab_idx.pkl"), "rb") as f:
        idx = pickle.load(f)
    return model.eval(), idx, E


def print_report(rep):
    for kind in ("canonical", "caption_split"):
        r = rep[kind]
        print("%s parts: prefix own %.2f lacking %.2f (gap %.2f) | suffix own %.2f lacking %.2f (gap %.2f)" % (
            kind, r["prefix"]["own"], r["prefix"]["lacking"], r["prefix"]["gap"], r["suffix"]["own"],
            r["suffix"]["lacking"], r["suffix"]["gap"]) + (
            " | dual own %.2f | part R-precision %s (prefix %s, suffix %s)" % (
                r["dual_own"], np.round(r["part_r_precision"], 3), np.round(r["prefix"]["part_r_precision"], 3),
                np.round(r["suffix"]["part_r_precision"], 3))
            if kind == "canonical" else ""))
    c = rep["canonical"]
    print("separation (lacking ÷ own), all held-out clips: prefix ×%.2f, suffix ×%.2f; worst pair: prefix ×%.2f, "
          "suffix ×%.2f" % (c["prefix"]["separation_mean_ratio"], c["suffix"]["separation_mean_ratio"],
                            c["prefix"]["separation_min"], c["suffix"]["separation_min"]))
    ds = rep["dual_summary"]
    print("dual MM-dist of the pair's prompt: held-out clips with both parts %.2f, locomotion only %.2f, "
          "upper-body only %.2f; P(both < loco only) %.3f, P(both < upper only) %.3f" % (
              ds["both"], ds["loco_only"], ds["upper_only"], ds["auc_vs_loco_only"], ds["auc_vs_upper_only"]))
    for k, p in rep["pairs"].items():
        print("  %-24s both %.1f/%.1f/%.1f  loco-only %.1f/%.1f/%.1f  upper-only %.1f/%.1f/%.1f  (prefix/suffix/dual)"
              % (k, *(p[g][q] for g in ("both", "loco_only", "upper_only") for q in ("prefix", "suffix", "dual"))))


def add_composites(d, n, seed, n_val=300):
    """The training split with n extra composites of training pairs (fresh clips of the world's
    generator, seeded) inserted before the last n_val clips, which stay the validation clips."""
    held = [tuple(p) for p in dataset.held_out_pairs(seed)]
    feats, lens, caps, specs, _ = dataset.make_split(np.random.default_rng([seed, 2]), n, held, "composites",
                                                     60, 120, False)
    assert not any((s["loco"], s["upper"]) in held for s in specs)
    n_val = min(n_val, len(d["lengths"]) // 5)
    k = len(d["lengths"]) - n_val
    cut = int(d["offsets"][k])
    F0 = d["features"]
    out = dict(d)
    out["features"] = np.concatenate([F0[:cut], np.concatenate(feats, 0), F0[cut:]], 0)
    out["lengths"] = np.concatenate([d["lengths"][:k], np.array(lens, d["lengths"].dtype), d["lengths"][k:]])
    out["offsets"] = np.concatenate([[0], np.cumsum(out["lengths"])]).astype(np.int64)
    out["captions"] = d["captions"][:k] + caps + d["captions"][k:]
    out["specs"] = d["specs"][:k] + specs + d["specs"][k:]
    print("extra composites: %d clips of training pairs (%d frames)" % (n, sum(lens)), flush=True)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="build/world")
    ap.add_argument("--out", default="build/world/eval")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--seed", type=int, default=8)
    ap.add_argument("--no-part-positives", dest="part_pos", action="store_false",
                    help="train on full captions only (the previous evaluator)")
    ap.add_argument("--part-frac", type=float, default=1 / 3, help="share of text slots holding a part text")
    ap.add_argument("--composites", type=int, default=0,
                    help="extra composites of training pairs generated for the evaluator (issue 15)")
    ap.add_argument("--side-pairs", action="store_true",
                    help="half of each batch: the same actions on the other side (hard negatives for the hand)")
    ap.add_argument("--report", metavar="FOLDER", help="only print the per-part report of a trained folder")
    ap.add_argument("--report-json", help="also write the report there")
    a = ap.parse_args()
    torch.set_num_threads(1)
    if a.report:
        rep = part_report(*load_trained(a.report), a.data, seed=a.seed)
        print_report(rep)
        if a.report_json:
            with open(a.report_json, "w") as f:
                json.dump(rep, f, indent=1)
        return
    torch.manual_seed(a.seed)
    os.makedirs(a.out, exist_ok=True)
    d = dataset.load_split(os.path.join(a.data, "train.npz"))
    te_d = dataset.load_split(os.path.join(a.data, "test.npz"))
    mean = np.load(os.path.join(a.data, "Mean.npy")).astype(np.float64)
    std = np.load(os.path.join(a.data, "Std.npy")).astype(np.float64)
    if a.composites:
        d = add_composites(d, a.composites, a.seed)
    X = torch.from_numpy((d["features"] - mean) / std).float()
    Xte = torch.from_numpy((te_d["features"] - mean) / std).float()
    toks = [[C.pos_tokens(c) for c in cs] for cs in d["captions"]]
    words, idx, E = glove_like([t for ts in toks for t in ts], seed=a.seed)
    for cs in te_d["captions"]:      # the test captions only use words seen in training
        for c in cs:
            assert all(t.split("/")[0] in idx for t in C.pos_tokens(c)), c

    def arrays(tl):
        wv, oh, n = text_arrays(tl, idx, E)
        return torch.from_numpy(wv), torch.from_numpy(oh), torch.tensor(n)
    TA = [[arrays(t) for t in ts] for ts in toks]
    TE = [arrays(C.pos_tokens(cs[0])) for cs in te_d["captions"]]
    n_val = min(300, len(d["lengths"]) // 5)
    n_tr = len(d["lengths"]) - n_val
    parts = [clip_parts(s) for s in d["specs"]]
    if a.part_pos:
        # part texts per clip (seeded by the clip index), deduplicated into one table of text arrays
        ptab, pids, pnamed, ptext = {}, [], [], []
        for i, s in enumerate(d["specs"]):
            prng = np.random.default_rng([a.seed, 1, i])
            gs = []
            for g in part_texts(s, prng):
                ids = []
                for t, nm in g:
                    tl = C.pos_tokens(t)
                    assert all(w.split("/")[0] in idx for w in tl), t
                    if (t, nm) not in ptab:
                        ptab[(t, nm)] = len(ptext)
                        ptext.append(arrays(tl))
                        pnamed.append(nm)
                    ids.append(ptab[(t, nm)])
                gs.append(ids)
            pids.append(gs)
        PW, PO, PN = (torch.stack([p[j] for p in ptext]) for j in range(3))
        print("part positives: %d distinct part texts, part-frac %.3f" % (len(ptext), a.part_frac), flush=True)
    by_side = {}
    for i in range(n_tr):
        s = d["specs"][i]
        by_side.setdefault((s["loco"], s["upper"], s["side"]), []).append(i)
    model = Evaluator()
    opt = torch.optim.Adam(model.parameters(), lr=a.lr)
    ck = os.path.join(a.out, "ckpt.pt")
    step, log = 0, []
    if os.path.exists(ck):
        s = torch.load(ck)
        model.load_state_dict(s["model"])
        opt.load_state_dict(s["opt"])
        step, log = s["step"], s["log"]
        print("resuming at step %d" % step)
    rng = np.random.default_rng(a.seed + step)
    t0 = time.time()
    model.train()
    margin = 10.0
    while step < a.steps:
        lr = a.lr * 0.5 * (1 + math.cos(math.pi * step / a.steps))
        for g in opt.param_groups:
            g["lr"] = lr
        bi = rng.integers(n_tr, size=a.batch)
        if a.side_pairs:
            # the second half of the batch: for each one-handed clip of the first half, a clip of the
            # same locomotion and action on the other side, so that "his right hand" has a hard negative
            h = a.batch // 2
            for b in range(h):
                s = d["specs"][bi[b]]
                mates = by_side.get((s["loco"], s["upper"], 1 - s["side"]))
                if s["upper"] in ONE_HANDED and mates:
                    bi[h + b] = mates[int(rng.integers(len(mates)))]
        x, L = motion_batch(X, d["offsets"], d["lengths"], bi, rng)
        cj = rng.integers(3, size=a.batch)
        wv, oh, n = (torch.stack([TA[i][c][j] for i, c in zip(bi, cj)]) for j in range(3))
        pb = [parts[i] for i in bi]           # what clip j contains
        named = list(pb)                      # what text i names (a full caption: all of its clip)
        is_part = np.zeros(a.batch, bool)
        if a.part_pos:
            is_part = rng.uniform(size=a.batch) < a.part_frac
            for b in np.nonzero(is_part)[0]:
                gs = pids[bi[b]]
                g = gs[int(rng.integers(len(gs)))]
                u = g[int(rng.integers(len(g)))]
                wv[b], oh[b], n[b] = PW[u], PO[u], PN[u]
                named[b] = pnamed[u]
        mo = model.motion(x, L)
        tx = model.textemb(wv, oh, n)
        dist = torch.cdist(tx, mo)
        # text i and motion j are a negative pair unless every primitive text i names is in clip j.
        # A full caption is a positive for its own clip only; a part text is a positive for every clip
        # that contains what it names (without part positives, a part caption of a composite clip is
        # neither pulled in nor pushed away).
        cov = torch.tensor([[named[i] <= pb[j] for j in range(a.batch)] for i in range(a.batch)])
        neg = ~cov
        pos = torch.eye(a.batch, dtype=torch.bool) | (cov & torch.from_numpy(is_part)[:, None])
        loss = (dist[pos] ** 2).mean() + (F.relu(margin - dist[neg]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        step += 1
        log.append(float(loss))
        if step % 100 == 0:
            print("step %d loss %.4f (last-100 mean %.4f) %.1f s" % (step, float(loss), np.mean(log[-100:]),
                                                                     time.time() - t0), flush=True)
        if step % 200 == 0 or step == a.steps:
            torch.save({"model": model.state_dict(), "opt": opt.state_dict(), "step": step, "log": log}, ck)
    model.eval()
    erng = np.random.default_rng(a.seed + 99)
    vsel = np.arange(n_tr, n_tr + n_val)
    voff = d["offsets"][vsel]
    vlen = d["lengths"][vsel]
    VT = [TA[i][0] for i in vsel]
    r_val = r_precision(model, X, voff, vlen, VT, [d["specs"][i] for i in vsel], erng)
    r_te = r_precision(model, Xte, te_d["offsets"], te_d["lengths"], TE, te_d["specs"], erng)
    print("evaluator R-precision top1/2/3: validation (train distribution) %s, held-out composites %s" % (
        np.round(r_val, 3), np.round(r_te, 3)))
    mdir = os.path.join(a.out, "t2m", "text_mot_match", "model")
    os.makedirs(mdir, exist_ok=True)
    torch.save({"text_encoder": model.text_encoder.state_dict(), "motion_encoder": model.motion_encoder.state_dict(),
                "movement_encoder": model.movement_encoder.state_dict(), "opt_evaluator": opt.state_dict(),
                "epoch": int(step * a.batch // n_tr), "iter": step}, os.path.join(mdir, "finest.tar"))
    gdir = os.path.join(a.out, "glove")
    os.makedirs(gdir, exist_ok=True)
    np.save(os.path.join(gdir, "our_vab_data.npy"), E)
    with open(os.path.join(gdir, "our_vab_words.pkl"), "wb") as f:
        pickle.dump(words, f, protocol=3)
    with open(os.path.join(gdir, "our_vab_idx.pkl"), "wb") as f:
        pickle.dump(idx, f, protocol=3)
    np.save(os.path.join(a.out, "t2m_mean.npy"), mean)
    np.save(os.path.join(a.out, "t2m_std.npy"), std)
    with open(os.path.join(a.out, "log.json"), "w") as f:
        json.dump({"steps": step, "final_loss_mean100": float(np.mean(log[-100:])), "loss": log[::10],
                   "r_precision_val": r_val.tolist(), "r_precision_heldout": r_te.tolist(),
                   "n_words": len(words)}, f)


if __name__ == "__main__":
    main()
