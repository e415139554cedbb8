#!/usr/bin/env python3
"""Where the demo backbone's cross-attention goes, whether a part the detectors miss goes with
little attention on that part's words (the premise of MultiAct, docs/method.md §1), and how far a
guidance step can move the attention (issue 15, part 1; world/README.md "Diagnosis").

    /usr/bin/python3 world/diagnose_attention.py --out build/world/diagnosis

Runs the PyTorch reference of the backbone (test/ref/mdm_ref.py, distilbert_ref.py; the C++
runtime matches it to 1e-3 on 50-step samples) on the shipped weights (models/demo.mact):
the 16 held-out composites of `make bench-quality` × 8 seeds, 120 frames, CFG 2.5. The noise
comes from torch's generator (seeds 10..17), not the runtime's Philox, so single samples differ
from the benchmark's; the rates are comparable. Every step records the conditional branch's
cross-attention per layer and head, as mass per token (mean over frames). The detectors judge
each final motion as bench_quality.py does.

Writes OUT/diagnosis.json, OUT/report.md (the tables quoted in world/README.md) and
OUT/heatmaps.png (attention of a failed and a successful sample of one prompt).
"""
import argparse
import json
import math
import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path[:0] = [ROOT, os.path.join(ROOT, "test", "ref"), HERE]

import bench_quality as BQ  # noqa: E402
import captions as C  # noqa: E402
import distilbert_ref  # noqa: E402
import features  # noqa: E402
import mdm_ref  # noqa: E402
from weights_converter.mact import read_mact  # noqa: E402

STEPS = 50
SCALE = 2.5
# Words that carry no action: the subject's article, conjunctions, pronouns, prepositions.
FUNCTION = {"a", "an", "the", "while", "his", "her", "their", "to", "on", "in", "with", "from", "of", "at",
            "and", "up", "out", "down", "around"}
SUBJECT = {"person", "man", "woman", "someone", "human"}
CATS = ["[CLS]", "[SEP]", "subject", "function", "locomotion", "upper body"]


def load(path):
    meta, tensors, _ = read_mact(path)
    D, L, H, FF = (int(meta["mdm." + k]) for k in ("latent_dim", "layers", "heads", "ff_size"))
    pe_rows = tensors["mdm.sequence_pos_encoder.pe"].shape[0]
    model = mdm_ref.MDMRef(D, L, H, FF, 263, int(meta["mdm.text_dim"]), pe_rows).load_mact_tensors(tensors)
    hp = {k: int(meta["bert." + k]) for k in distilbert_ref.HP_KEYS}
    bert = distilbert_ref.from_arrays(hp, {k[5:]: v for k, v in tensors.items() if k.startswith("bert.")})
    mean = np.asarray(meta.get("motion.mean", np.zeros(263)), np.float32)
    std = np.asarray(meta.get("motion.std", np.ones(263)), np.float32)
    return model, bert, list(meta["tokenizer.vocab"]), mean, std


def wordpiece(vocab):
    """captions.WordPiece over a given vocabulary (the twin's need not be the world's file)."""
    wp = C.WordPiece.__new__(C.WordPiece)
    wp.vocab = list(vocab)
    wp.ids = {w: i for i, w in enumerate(wp.vocab)}
    wp.unk, wp.cls, wp.sep, wp.pad, wp.mask = (wp.ids[t] for t in ("[UNK]", "[CLS]", "[SEP]", "[PAD]", "[MASK]"))
    return wp


def tokenize(wp, prompt):
    """ids, and per token its category (CATS index) and word."""
    ids, cats, words = [wp.cls], [0], ["[CLS]"]
    part = 4  # locomotion until "while"
    for w in wp.basic(prompt):
        if w == "while":
            part = 5
        pieces = wp.encode(w)[1:-1]
        c = 2 if w in SUBJECT or (w == "a" and len(ids) == 1) else 3 if w in FUNCTION else part
        ids += pieces
        cats += [c] * len(pieces)
        words += [w] + ["##"] * (len(pieces) - 1)
    return ids + [wp.sep], cats + [1], words + ["[SEP]"]


def decoder(model, x, t, mem_h, pad, uncond, keep_maps=False):
    """MDMRef.forward written out layer by layer, returning the cross-attention probabilities
    per layer [B, heads, T, N] (torch.nn.TransformerDecoderLayer, post-norm, as in MDM)."""
    B, T, _ = x.shape
    te = model.time_embed(model.pe[torch.full((B,), t, dtype=torch.long)]).permute(1, 0, 2)
    enc = mem_h.permute(1, 0, 2)
    if uncond:
        enc = torch.zeros_like(enc)
    mem = model.embed_text(enc) + te
    h = model.poseEmbedding(x.permute(1, 0, 2)) + model.pe[:T]
    maps = []
    for lyr in model.seqTransDecoder.layers:
        sa = lyr.self_attn(h, h, h, need_weights=False)[0]
        h = lyr.norm1(h + sa)
        ca, w = lyr.multihead_attn(h, mem, mem, key_padding_mask=pad, need_weights=keep_maps,
                                   average_attn_weights=False)
        h = lyr.norm2(h + ca)
        h = lyr.norm3(h + lyr.linear2(F.gelu(lyr.linear1(h))))
        maps.append(w)
    return model.poseFinal(h).permute(1, 0, 2), maps


def sample(model, H, pad, noise, record=None):
    """The 50-step CFG sampler of mdm_ref.sample; record(k, t, maps) sees the conditional maps."""
    sch = mdm_ref.cosine_schedule(STEPS)
    x = noise[:, 0].clone()
    for k in range(STEPS):
        t = STEPS - 1 - k
        out, maps = decoder(model, x, t, H, pad, False, keep_maps=record is not None)
        out_u, _ = decoder(model, x, t, H, pad, True)
        if record:
            record(k, t, maps)
        x0 = out_u + SCALE * (out - out_u)
        mean = float(sch["coef1"][t]) * x0 + float(sch["coef2"][t]) * x
        sigma = math.exp(0.5 * sch["posterior_log_variance_clipped"][t]) if t > 0 else 0.0
        x = mean + sigma * noise[:, 1 + k]
    return x


def noise_for(seeds, T):
    out = []
    for s in seeds:
        g = torch.Generator().manual_seed(int(s))
        out.append(torch.randn(1 + STEPS, T, 263, generator=g))
    return torch.stack(out)


def guidance_response(model, bert, wp, prompt, word, layer, t, seed=10, T=120, rel_steps=(0.01, 0.1)):
    """At step t on noise of `seed`: the head-averaged attention A of `word`'s first token at
    `layer`, |∂L/∂x_t| of L = mean_i (1 - A_i)², and A after one step along -∇L whose size is a
    fraction of |x_t|. Also the scales that enter the queries and keys."""
    ids, cats, words = tokenize(wp, prompt)
    m = words.index(word)
    H = bert(torch.tensor([ids]), torch.ones(1, len(ids), dtype=torch.long)).detach()
    pad = torch.zeros(1, len(ids), dtype=torch.bool)
    x = noise_for([seed], T)[:, 0].clone().requires_grad_(True)

    def attn(xv):
        _, maps = decoder(model, xv, t, H, pad, False, keep_maps=True)
        return maps[layer].mean(1)[0, :, m]  # [T]

    A = attn(x)
    loss = ((1 - A) ** 2).mean()
    (g,) = torch.autograd.grad(loss, x)
    res = {"A": float(A.mean()), "grad_norm": float(g.norm()), "x_norm": float(x.norm())}
    with torch.no_grad():
        for r in rel_steps:
            xs = x - r * x.norm() * g / g.norm()
            res["A_after_%g" % r] = float(attn(xs).mean())
        B = 1
        te = model.time_embed(model.pe[torch.full((B,), t, dtype=torch.long)])[0, 0]
        E = model.embed_text(H[0])
        xin = model.poseEmbedding(x[0])
        res["|W_in x_t| / |pe| (per frame)"] = float(xin.norm(dim=1).mean() / model.pe[:T, 0].norm(dim=1).mean())
        res["|embed_text(H)| / |te| (per token)"] = float(E.norm(dim=1).mean() / te.norm())
        # Spread of the cross-attention logits over the keys at `layer` (per head, mean over frames):
        # a small spread means a flat softmax whose derivative A(1 - A) is small for every token.
        lyr = model.seqTransDecoder.layers[layer]
        h = xin[:, None] + model.pe[:T]
        for lj in model.seqTransDecoder.layers[:layer]:
            h = lj.norm1(h + lj.self_attn(h, h, h, need_weights=False)[0])
            memj = (E + te)[:, None]
            h = lj.norm2(h + lj.multihead_attn(h, memj, memj, need_weights=False)[0])
            h = lj.norm3(h + lj.linear2(F.gelu(lj.linear1(h))))
        h = lyr.norm1(h + lyr.self_attn(h, h, h, need_weights=False)[0])[:, 0]
        D = h.shape[1]
        nh = lyr.multihead_attn.num_heads
        Wq, Wk = lyr.multihead_attn.in_proj_weight[:D], lyr.multihead_attn.in_proj_weight[D:2 * D]
        bq, bk = lyr.multihead_attn.in_proj_bias[:D], lyr.multihead_attn.in_proj_bias[D:2 * D]
        q = (h @ Wq.T + bq).view(T, nh, D // nh)
        k = ((E + te) @ Wk.T + bk).view(-1, nh, D // nh)
        logits = torch.einsum("thd,nhd->htn", q, k) / math.sqrt(D // nh)
        res["logit std over keys"] = float(logits.std(dim=2).mean())
        k_txt = (E @ Wk.T).view(-1, nh, D // nh)
        k_te = (te @ Wk.T + bk).view(nh, D // nh)
        res["|K from text| / |K from te + bias|"] = float(k_txt.norm(dim=2).mean() / k_te.norm(dim=1).mean())
    return res


def heatmap_png(path, panels, titles, token_labels):
    """panels: list of [layers][N][T] arrays; one column a sample, one block of rows a layer.
    Colour saturates at 0.6 of the attention."""
    from PIL import Image, ImageDraw

    L = len(panels[0])
    N, T = panels[0][0].shape
    cw, ch, lab, top, gap = 3, 9, 64, 16, 16
    pw, ph = T * cw, N * ch
    img = Image.new("RGB", (lab + len(panels) * (pw + 12), top + L * (ph + gap)), "white")
    d = ImageDraw.Draw(img)
    for li in range(L):
        y0 = top + li * (ph + gap) + gap - 4
        d.text((2, y0 - 12), "layer %d" % li, fill="black")
        for n, tok in enumerate(token_labels):
            d.text((2, y0 + n * ch - 1), tok[:9], fill=(90, 90, 90))
        for c, panel in enumerate(panels):
            x0 = lab + c * (pw + 12)
            for n in range(N):
                for f in range(T):
                    v = float(np.clip(panel[li][n, f] / 0.6, 0, 1))
                    d.rectangle([x0 + f * cw, y0 + n * ch, x0 + (f + 1) * cw - 1, y0 + (n + 1) * ch - 1],
                                fill=(int(255 * (1 - v)), int(255 * (1 - 0.6 * v)), 255))
    for c, title in enumerate(titles):
        d.text((lab + c * (pw + 12), 2), title, fill="black")
    img.save(path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default=os.path.join(ROOT, "models", "demo.mact"))
    ap.add_argument("--twin", default=os.path.join(ROOT, "build", "fixtures", "mdm", "full_f32.mact"),
                    help="the full-size random twin, a reference point for the gradient scales")
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "world", "diagnosis"))
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--prompts", type=int, default=16, help="the first N held-out composites")
    ap.add_argument("--reuse", action="store_true", help="the samples of an earlier run (OUT/rows.npz)")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    os.makedirs(a.out, exist_ok=True)
    model, bert, vocab, mean, std = load(a.model)
    wp = C.WordPiece()
    assert wp.vocab == vocab, "the model's vocabulary is not the world's"
    comps = [p for p in BQ.prompts() if p[2] == "composite"][:a.prompts]
    seeds = list(range(10, 10 + a.seeds))
    T = a.frames
    L = len(model.seqTransDecoder.layers)
    nh = model.seqTransDecoder.layers[0].multihead_attn.num_heads
    rows = []
    cache = os.path.join(a.out, "rows.npz")
    if a.reuse and os.path.exists(cache):
        z = np.load(cache, allow_pickle=True)
        rows = [dict(r) for r in z["rows"]]
        for r, m in zip(rows, z["mass"]):
            r["mass"] = m
    with torch.no_grad():
        for pi, (prompt, spec, _) in enumerate(comps if not rows else []):
            ids, cats, words = tokenize(wp, prompt)
            N = len(ids)
            idt = torch.tensor([ids] * len(seeds))
            H = bert(idt, torch.ones_like(idt))
            pad = torch.zeros(len(seeds), N, dtype=torch.bool)
            mass = np.zeros((STEPS, L, len(seeds), nh, N), np.float32)

            def rec(k, t, maps):
                for li, w in enumerate(maps):
                    mass[k, li] = w.mean(2).numpy()  # mean over frames -> [B, heads, N]

            x = sample(model, H, pad, noise_for(seeds, T), record=rec)
            feats = x.numpy() * std + mean
            keys = BQ.required(spec)
            for si, s in enumerate(seeds):
                J = features.recover_from_ric(feats[si])
                ok, per = BQ.judge(J, keys)
                rows.append(dict(prompt=prompt, seed=s, every=bool(ok), loco=bool(per[keys[0]]),
                                 upper=bool(per[keys[-1]]), cats=cats, words=words, mass=mass[:, :, si].copy()))
            print("%-62s every part %d/%d" % (prompt, sum(r["every"] for r in rows[-len(seeds):]), len(seeds)),
                  flush=True)
    if not (a.reuse and os.path.exists(cache)):
        meta, mass = np.empty(len(rows), object), np.empty(len(rows), object)
        for i, r in enumerate(rows):
            meta[i] = {k: v for k, v in r.items() if k != "mass"}
            mass[i] = r["mass"]
        np.savez_compressed(cache, rows=meta, mass=mass)
    report, summary = [], {}

    def M(r):
        return np.asarray(r["mass"], np.float32)  # [steps, layers, heads, N]

    # 1. Where the mass goes: per layer (head-averaged) and per head, at t = 49 and over all steps.
    def by_cat(m, cats):
        out = np.zeros(m.shape[:-1] + (len(CATS),), np.float32)
        for n, c in enumerate(cats):
            out[..., c] += m[..., n]
        return out

    cat_mass = np.stack([by_cat(M(r), r["cats"]) for r in rows])  # [S, steps, L, heads, cats]
    report.append("## Cross-attention mass by token class (conditional branch, mean over frames and samples)\n")
    for label, sl in (("t = 49", slice(0, 1)), ("t = 49 … 40 (the guided window)", slice(0, 10)),
                      ("all 50 steps", slice(0, STEPS))):
        report.append("\n%s, head-averaged:\n\n| layer | %s |\n|---|%s" % (label, " | ".join(CATS), "---|" * len(CATS)))
        cm = cat_mass[:, sl].mean((0, 1, 3))
        for li in range(L):
            report.append("| %d | %s |" % (li, " | ".join("%.2f" % v for v in cm[li])))
        summary["mass_" + label.split(" (")[0]] = cm.tolist()
    report.append("\nPer head at t = 49 (content = locomotion + upper-body words):\n\n| layer | " +
                  " | ".join("head %d: [CLS] / [SEP] / content" % h for h in range(nh)) + " |\n|---|" + "---|" * nh)
    ch = cat_mass[:, 0].mean(0)  # [L, heads, cats]
    for li in range(L):
        report.append("| %d | %s |" % (li, " | ".join("%.2f / %.2f / %.2f" % (ch[li, h, 0], ch[li, h, 1], ch[li, h, 4] + ch[li, h, 5])
                                                   for h in range(nh))))
    # 2. The premise: does a missing part go with less attention on that part's words?
    report.append("\n## Missing part against attention on its words (head-averaged, t = 49 … 40)\n")
    report.append("| layer | upper body: present / missing (n) | locomotion: present / missing (n) |\n|---|---|---|")
    win = cat_mass[:, 0:10].mean((1, 3))  # [S, L, cats]
    up = np.array([r["upper"] for r in rows])
    lo = np.array([r["loco"] for r in rows])
    prem = []
    for li in range(L):
        u1, u0 = win[up, li, 5], win[~up, li, 5]
        l1, l0 = win[lo, li, 4], win[~lo, li, 4]
        report.append("| %d | %.3f / %.3f (%d / %d) | %.3f / %.3f (%d / %d) |" % (
            li, u1.mean(), u0.mean(), len(u1), len(u0), l1.mean() if len(l1) else float("nan"),
            l0.mean() if len(l0) else float("nan"), len(l1), len(l0)))
        prem.append([float(u1.mean()), float(u0.mean()), float(l1.mean()) if len(l1) else None,
                     float(l0.mean()) if len(l0) else None])
    # Within a prompt (same words, different seeds): the premise predicts that the seeds that
    # miss a part attended less to its words than the seeds of the same prompt that show it.
    # Statistic: over prompts with both outcomes, the mean of (found − missed) of the part's mass,
    # per layer; p from 10000 permutations of the outcomes within each prompt (one-sided).
    rng = np.random.default_rng(0)
    report.append("\nWithin prompts with both outcomes: the part's mass on seeds that show it minus seeds that miss "
                  "it (mean over those prompts), and the one-sided permutation p of the premise (found > missed):\n")
    report.append("| layer | upper body: found − missed (p) | locomotion: found − missed (p) |\n|---|---|---|")
    within = {}
    for part, cat, ok in (("upper body", 5, up), ("locomotion", 4, lo)):
        groups = []
        for prompt, _, _ in comps:
            idx = np.array([i for i, r in enumerate(rows) if r["prompt"] == prompt])
            if ok[idx].any() and (~ok[idx]).any():
                groups.append((idx, ok[idx]))
        stats = []
        for li in range(L):
            def stat(labels):
                return np.mean([win[ix, li, cat][lb].mean() - win[ix, li, cat][~lb].mean() for (ix, _), lb in
                                zip(groups, labels)]) if groups else float("nan")
            obs = stat([g[1] for g in groups])
            perm = np.array([stat([rng.permutation(g[1]) for g in groups]) for _ in range(10000)]) if groups else []
            p = float((np.sum(perm >= obs) + 1) / (len(perm) + 1)) if groups else float("nan")
            stats.append((float(obs), p))
        within[part] = dict(prompts=len(groups), by_layer=stats)
    for li in range(L):
        report.append("| %d | %+.4f (%.2f) | %+.4f (%.2f) |" % (li, *within["upper body"]["by_layer"][li],
                                                              *within["locomotion"]["by_layer"][li]))
    report.append("\n(%d prompts have both outcomes for the upper-body part, %d for the locomotion.)" % (
        within["upper body"]["prompts"], within["locomotion"]["prompts"]))
    # How much of the attention is set by the words and how much by the noise sample.
    report.append("\nSpread of the upper-body words' mass (t = 49 … 40): between prompts (std of the prompt means) "
                  "and within a prompt (std over its seeds, averaged):\n\n| layer | between | within |\n|---|---|---|")
    spread = []
    for li in range(L):
        per_prompt = [win[[i for i, r in enumerate(rows) if r["prompt"] == pr], li, 5] for pr, _, _ in comps]
        b, w = float(np.std([v.mean() for v in per_prompt])), float(np.mean([v.std() for v in per_prompt]))
        spread.append((b, w))
        report.append("| %d | %.3f | %.4f |" % (li, b, w))
    summary["within_prompt"] = within
    summary["spread_between_within"] = spread
    summary["premise_by_layer"] = prem
    rate = np.mean([r["every"] for r in rows])
    report.append("\nEvery part in these samples: %.2f (%d samples); upper-body part %.2f, locomotion %.2f." % (
        rate, len(rows), up.mean(), lo.mean()))
    summary["every_part"] = float(rate)
    # 3. How far can guidance move A? Demo model against the full-size random twin.
    report.append("\n## Guidance response (prompt 0, layer 5, noise of seed 10)\n")
    resp = {}
    for name, path in (("demo", a.model), ("full-size twin", a.twin)):
        if not os.path.exists(path):
            continue
        m_, b_, v_, _, _ = load(path) if path != a.model else (model, bert, vocab, mean, std)
        w_ = wordpiece(v_)
        for t in (49, 46):
            for word in ("backward", "waving"):
                resp["%s t=%d %s" % (name, t, word)] = guidance_response(m_, b_, w_, comps[0][0], word, 5, t, T=T)
    keys = list(next(iter(resp.values())).keys())
    report.append("| | " + " | ".join(keys) + " |\n|---|" + "---|" * len(keys))
    for k, v in resp.items():
        report.append("| %s | %s |" % (k, " | ".join("%.4g" % v[c] for c in keys)))
    summary["guidance_response"] = resp
    # 4. Heatmaps: one prompt with both outcomes, a failed and a successful seed, every layer, t = 49 … 40.
    both = [(pr, min(int(up[ix].sum()), int((~up[ix]).sum()))) for pr, _, _ in comps
            for ix in [np.array([i for i, r in enumerate(rows) if r["prompt"] == pr])]]
    pick = max(both, key=lambda b: b[1])[0]
    spec = [c for c in comps if c[0] == pick][0][1]
    rs = [r for r in rows if r["prompt"] == pick]
    fail = next(r for r in rs if not r["upper"]) if any(not r["upper"] for r in rs) else rs[0]
    good = next(r for r in rs if r["upper"]) if any(r["upper"] for r in rs) else rs[-1]
    panels, titles = [], []
    ids, cats, words = tokenize(wp, pick)
    with torch.no_grad():
        for r in (fail, good):
            idt = torch.tensor([ids])
            H = bert(idt, torch.ones_like(idt))
            pad = torch.zeros(1, len(ids), dtype=torch.bool)
            acc = np.zeros((L, len(ids), T), np.float32)

            def rec2(k, t, maps):
                if k < 10:
                    for li, w in enumerate(maps):
                        acc[li] += w[0].mean(0).numpy().T / 10.0

            sample(model, H, pad, noise_for([r["seed"]], T), record=rec2)
            panels.append(acc)
            titles.append("seed %d: %s" % (r["seed"], "upper part found" if r["upper"] else "upper part missed"))
    heatmap_png(os.path.join(a.out, "heatmaps.png"), panels, titles, words)
    report.append("\nHeatmaps (`heatmaps.png`): \"%s\", seeds %d (missed) and %d (found), layers 0–7, t = 49 … 40; "
                  "rows are the tokens %s, columns the 120 frames." % (pick, fail["seed"], good["seed"], " ".join(words)))
    summary["heatmap_prompt"] = pick
    summary["spec"] = spec
    with open(os.path.join(a.out, "report.md"), "w") as f:
        f.write("\n".join(report) + "\n")
    with open(os.path.join(a.out, "diagnosis.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print("\n".join(report))


if __name__ == "__main__":
    main()
