"""Masked-LM pre-training of a small DistilBERT (real bert-base-uncased vocabulary) on the world's
captions; the result is frozen and used as MDM's text encoder.

Architecture: test/ref/distilbert_ref.py (HF DistilBertModel keys), plus HF's MLM head
(vocab_transform, GELU, vocab_layer_norm, vocab_projector tied to the word embeddings). Masking as
BERT: 15% of the word pieces, 80% [MASK], 10% random, 10% kept. To keep the 30522-way softmax
cheap, the logits are restricted to the word pieces that occur in the captions (a full softmax
over ids that never occur only pushes their scores down). Resumable: OUT/ckpt.pt every 200 steps.

    /usr/bin/python3 world/train_text.py --data build/world --out build/world/text --steps 1500
writes OUT/distilbert/ (config.json, tokenizer_config.json, vocab.txt, pytorch_model.bin).
"""
import argparse
import json
import math
import os
import shutil
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "test", "ref"))
sys.path.insert(0, os.path.join(ROOT, "weights_converter"))
import captions as C  # noqa: E402
import dataset  # noqa: E402
import twins  # noqa: E402
from distilbert_ref import DistilBertRef  # noqa: E402

HP = dict(dim=128, n_layers=3, n_heads=4, hidden_dim=256, max_positions=128, vocab_size=30522)


class MLM(nn.Module):
    def __init__(self, hp):
        super().__init__()
        self.distilbert = DistilBertRef(hp)
        d = hp["dim"]
        self.vocab_transform = nn.Linear(d, d)
        self.vocab_layer_norm = nn.LayerNorm(d, eps=1e-12)
        self.vocab_projector_bias = nn.Parameter(torch.zeros(hp["vocab_size"]))
        for m in self.modules():
            if isinstance(m, (nn.Linear, nn.Embedding)):
                nn.init.normal_(m.weight, 0.0, 0.02)
                if isinstance(m, nn.Linear):
                    nn.init.zeros_(m.bias)

    def forward(self, ids, mask, cand):
        h = self.distilbert(ids, mask)
        h = self.vocab_layer_norm(F.gelu(self.vocab_transform(h)))
        W = self.distilbert.embeddings.word_embeddings.weight[cand]
        return h @ W.t() + self.vocab_projector_bias[cand]


def pad_batch(seqs, pad):
    n = max(len(s) for s in seqs)
    ids = np.full((len(seqs), n), pad, np.int64)
    mask = np.zeros((len(seqs), n), np.int64)
    for i, s in enumerate(seqs):
        ids[i, :len(s)] = s
        mask[i, :len(s)] = 1
    return torch.from_numpy(ids), torch.from_numpy(mask)


def unique_captions(data_dir):
    caps = dataset.load_split(os.path.join(data_dir, "train.npz"))["captions"]
    return sorted({c for cs in caps for c in cs})


def save_hf(model, out):
    os.makedirs(out, exist_ok=True)
    sd = {}
    for k, v in model.distilbert.state_dict().items():
        if k.endswith("position_ids"):
            continue
        sd["distilbert." + k] = v.detach().clone()
    sd["vocab_transform.weight"] = model.vocab_transform.weight.detach().clone()
    sd["vocab_transform.bias"] = model.vocab_transform.bias.detach().clone()
    sd["vocab_layer_norm.weight"] = model.vocab_layer_norm.weight.detach().clone()
    sd["vocab_layer_norm.bias"] = model.vocab_layer_norm.bias.detach().clone()
    sd["vocab_projector.weight"] = sd["distilbert.embeddings.word_embeddings.weight"]
    sd["vocab_projector.bias"] = model.vocab_projector_bias.detach().clone()
    torch.save(sd, os.path.join(out, "pytorch_model.bin"))
    twins.write_hf_config(out, HP["dim"], HP["hidden_dim"], HP["max_positions"], HP["n_heads"], HP["n_layers"],
                          HP["vocab_size"], dropout=0.0, model_max_length=HP["max_positions"])
    shutil.copyfile(C.VOCAB, os.path.join(out, "vocab.txt"))


def load_encoder(folder):
    """Frozen DistilBertRef from an HF folder written by save_hf."""
    with open(os.path.join(folder, "config.json")) as f:
        cfg = json.load(f)
    hp = dict(dim=cfg["dim"], n_layers=cfg["n_layers"], n_heads=cfg["n_heads"], hidden_dim=cfg["hidden_dim"],
              max_positions=cfg["max_position_embeddings"], vocab_size=cfg["vocab_size"])
    sd = torch.load(os.path.join(folder, "pytorch_model.bin"), map_location="cpu")
    m = DistilBertRef(hp)
    m.load_state_dict({k[len("distilbert."):]: v for k, v in sd.items() if k.startswith("distilbert.")},
                      strict=False)
    for p in m.parameters():
        p.requires_grad_(False)
    return m.eval()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="build/world")
    ap.add_argument("--out", default="build/world/text")
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--seed", type=int, default=8)
    a = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    os.makedirs(a.out, exist_ok=True)
    wp = C.WordPiece()
    caps = unique_captions(a.data)
    enc = [wp.encode(c) for c in caps]
    cand = sorted({i for e in enc for i in e} | {wp.mask})
    cand_t = torch.tensor(cand)
    remap = {v: i for i, v in enumerate(cand)}
    words = [i for i in cand if i not in (wp.cls, wp.sep, wp.mask)]
    model = MLM(HP)
    opt = torch.optim.AdamW(model.parameters(), lr=a.lr, weight_decay=0.01)
    ck = os.path.join(a.out, "ckpt.pt")
    step, log = 0, []
    if os.path.exists(ck):
        s = torch.load(ck)
        model.load_state_dict(s["model"])
        opt.load_state_dict(s["opt"])
        step, log = s["step"], s["log"]
        rng = np.random.default_rng(a.seed + step)
        print("resuming at step %d" % step)
    t0 = time.time()
    model.train()
    while step < a.steps:
        lr = a.lr * min(1.0, (step + 1) / 100) * 0.5 * (1 + math.cos(math.pi * step / a.steps))
        for g in opt.param_groups:
            g["lr"] = lr
        idx = rng.integers(len(enc), size=a.batch)
        ids, mask = pad_batch([enc[i] for i in idx], wp.pad)
        labels = torch.full_like(ids, -100)
        sel = (torch.from_numpy(rng.uniform(size=ids.shape) < 0.15)) & (mask == 1) & (ids != wp.cls) & (
            ids != wp.sep)
        r = torch.from_numpy(rng.uniform(size=ids.shape))
        tgt = ids.clone()
        labels[sel] = torch.tensor([remap[int(v)] for v in ids[sel]], dtype=torch.long)
        inp = ids.clone()
        inp[sel & (r < 0.8)] = wp.mask
        rnd = sel & (r >= 0.8) & (r < 0.9)
        inp[rnd] = torch.tensor(np.array(words)[rng.integers(len(words), size=int(rnd.sum()))], dtype=torch.long)
        del tgt
        logits = model(inp, mask, cand_t)
        loss = F.cross_entropy(logits.view(-1, len(cand)), labels.view(-1), ignore_index=-100)
        opt.zero_grad()
        loss.backward()
        opt.step()
        step += 1
        log.append(float(loss))
        if step % 100 == 0:
            print("step %d loss %.4f (last-100 mean %.4f) %.1f s" % (step, float(loss), np.mean(log[-100:]),
                                                                     time.time() - t0), flush=True)
        if step % 200 == 0 or step == a.steps:
            torch.save({"model": model.state_dict(), "opt": opt.state_dict(), "step": step, "log": log}, ck)
    save_hf(model, os.path.join(a.out, "distilbert"))
    with open(os.path.join(a.out, "log.json"), "w") as f:
        json.dump({"steps": step, "final_loss_mean100": float(np.mean(log[-100:])), "loss": log[::10]}, f)
    print("text encoder: final MLM loss (mean of last 100 steps) %.4f" % np.mean(log[-100:]))


if __name__ == "__main__":
    main()
