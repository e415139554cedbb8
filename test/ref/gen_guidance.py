"""Fixtures for MultiAct attention guidance (docs/method.md §2), from PyTorch autograd.

Reads the MDM layout twins that gen_mdm.py wrote (build/fixtures/mdm/*.mact),
runs the reference decoder with torch.nn.TransformerDecoderLayer modules up to
layer l's cross-attention, takes the head-averaged weights from PyTorch's own
MultiheadAttention (need_weights=True), and differentiates
    L = (1/N) sum_i (1 - A_l[i, m])^2
with respect to x_t by autograd.

Per model M (small_f32, full_f32, full_q8_0):
  M_attn.npy       A_l [B, T, N] at g_x (t = 49) for every layer l: [L, B, T, N]
  M_loss.npy       L at g_x for sample b = 1 (padded text), layer 5, token 3
  M_grad.npy       dL/dx_t [T, F]
  M_x18.npy        x_t after 18 iterations of x <- x - 0.02 grad
  M_guided_x0.npy  (full_f32, small_f32) 50-step CFG generation of both samples,
                   guided at t > 46 on layer 5, token 3
"""
import argparse
import os
import sys

import numpy as np
import torch
import torch.nn.functional as Fn

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

import mdm_ref  # noqa: E402
from gen_mdm import load_ref  # noqa: E402

F = 263
STEPS = 50
# The twins' random weights give a far smaller attention gradient than a trained
# model, so the tests use a large step (the library default is the paper's 0.02)
# for the guided path to move x_t visibly.
LAYER, TOKEN, ETA, ITERS, TSTOP = 5, 3, 50.0, 18, 46


def memory(model, t, H, uncond=False):
    B = H.shape[0]
    te = model.time_embed(model.pe[torch.full((B,), t, dtype=torch.long)]).permute(1, 0, 2)
    enc = H.permute(1, 0, 2)
    if uncond:
        enc = torch.zeros_like(enc)
    return model.embed_text(enc) + te


def attention_maps(model, x, t, H, pad, upto):
    """Head-averaged cross-attention weights of layers 0..upto, [upto+1][B, T, N]."""
    B, T, _ = x.shape
    mem = memory(model, t, H)
    h = model.poseEmbedding(x.permute(1, 0, 2)) + model.pe[:T]
    maps = []
    for l, layer in enumerate(model.seqTransDecoder.layers):
        sa = layer.self_attn(h, h, h, need_weights=False)[0]
        h1 = layer.norm1(h + sa)
        ca, w = layer.multihead_attn(h1, mem, mem, key_padding_mask=pad, need_weights=True,
                                     average_attn_weights=True)
        maps.append(w)  # [B, T, N]
        if l == upto:
            break
        h2 = layer.norm2(h1 + ca)
        h = layer.norm3(h2 + layer.linear2(Fn.gelu(layer.linear1(h2))))
    return maps


def loss_fn(model, x, t, H, pad, b, layer, token):
    A = attention_maps(model, x, t, H, pad, layer)[layer][b]  # [T, N]
    return ((1.0 - A[:, token]) ** 2).mean()


def guide(model, x, t, H, pad, layer, token, eta, iters):
    """MultiAct on every sample of the batch (each sample's loss is its own)."""
    x = x.clone()
    for _ in range(iters):
        xg = x.detach().requires_grad_(True)
        A = attention_maps(model, xg, t, H, pad, layer)[layer]  # [B, T, N]
        L = ((1.0 - A[:, :, token]) ** 2).mean(dim=1).sum()
        (g,) = torch.autograd.grad(L, xg)
        x = x - eta * g
    return x.detach()


def guided_sample(model, H, pad, noise, scale=2.5):
    sch = mdm_ref.cosine_schedule(STEPS)

    def ext(arr, t):
        return torch.from_numpy(arr)[torch.tensor([t])].float()

    x = noise[:, 0].clone()
    for k in range(STEPS):
        t = STEPS - 1 - k
        if t > TSTOP:
            x = guide(model, x, t, H, pad, LAYER, TOKEN, ETA, ITERS)
        with torch.no_grad():
            x0 = mdm_ref.cfg_model(model, x, t, H, pad, scale)
            mean = ext(sch["coef1"], t) * x0 + ext(sch["coef2"], t) * x
            logvar = ext(sch["posterior_log_variance_clipped"], t)
            nz = torch.tensor([1.0 if t != 0 else 0.0])
            x = mean + nz * torch.exp(0.5 * logvar) * noise[:, 1 + k]
    return x


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--mdm", default=None, help="folder of gen_mdm.py fixtures (default: OUT/../mdm)")
    ap.add_argument("--only", default="", help="comma-separated model names")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    src = args.mdm or os.path.join(os.path.dirname(os.path.abspath(args.out.rstrip("/"))), "mdm")
    torch.set_num_threads(max(1, min(2, os.cpu_count() or 1)))
    sv = lambda name, a: np.save(os.path.join(args.out, name), np.ascontiguousarray(a))  # noqa: E731

    rng = np.random.default_rng(777)
    T = 96
    g_x = rng.normal(size=(2, T, F)).astype(np.float32)
    pad = np.zeros((2, 9), dtype=bool)
    pad[1, 7:] = True  # sample 1 has 7 real tokens
    noise = rng.normal(size=(2, 1 + STEPS, T, F)).astype(np.float32)
    sv("g_x.npy", g_x)
    sv("g_pad.npy", pad.astype(np.uint8))
    sv("g_noise.npy", noise)
    with open(os.path.join(args.out, "params.txt"), "w") as f:
        f.write("layer %d token %d eta %g iters %d tstop %d t 49\n" % (LAYER, TOKEN, ETA, ITERS, TSTOP))

    for name in ("small_f32", "full_f32", "full_q8_0"):
        if args.only and name not in args.only.split(","):
            continue
        path = os.path.join(src, name + ".mact")
        if not os.path.exists(path):
            raise SystemExit("gen_guidance: %s missing (run gen_mdm.py first)" % path)
        meta, _, model = load_ref(path)
        TD = int(meta["mdm.text_dim"])
        H = np.random.default_rng(TD + 5).normal(size=(2, 9, TD)).astype(np.float32)
        sv("g_H_%d.npy" % TD, H)
        Ht, padt, x = torch.from_numpy(H), torch.from_numpy(pad), torch.from_numpy(g_x)
        with torch.no_grad():
            maps = attention_maps(model, x, 49, Ht, padt, model.seqTransDecoder.num_layers - 1)
        sv(name + "_attn.npy", torch.stack(maps).numpy())
        xb = x[1:2].clone().requires_grad_(True)
        L = loss_fn(model, xb, 49, Ht[1:2], padt[1:2], 0, LAYER, TOKEN)
        (g,) = torch.autograd.grad(L, xb)
        sv(name + "_loss.npy", np.array([L.item()], dtype=np.float32))
        sv(name + "_grad.npy", g[0].numpy())
        sv(name + "_x18.npy", guide(model, x[1:2], 49, Ht[1:2], padt[1:2], LAYER, TOKEN, ETA, ITERS)[0].numpy())
        if name != "full_q8_0":
            sv(name + "_guided_x0.npy", guided_sample(model, Ht, padt, torch.from_numpy(noise)).numpy())
        print("gen_guidance: %s done" % name, flush=True)


if __name__ == "__main__":
    main()
