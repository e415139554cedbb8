"""Fixtures for the normalised guidance step (docs/method.md, "Normalised step"), from PyTorch autograd.

The rule, per sample b of the batch, with both norms at the current iterate:
    x_b <- x_b - eta * ||x_b|| * g_b / ||g_b||,   g_b = dL_b/dx_b
(Frobenius norms over the sample's [T, 263]; ||g_b|| = 0 would make no update).
L_b is MultiAct's loss (1/N) sum_i (1 - A_l[i, m_b])^2 on sample b's own token m_b,
through gen_guidance.py's reference decoder (torch.nn.TransformerDecoderLayer
modules up to layer l's cross-attention) on gen_mdm.py's small twin.

Writes into OUT:
  s_x.npy      x_t [2, T, F] before guidance (t = 49)
  s_H.npy      text states [2, 9, text_dim];  s_pad.npy [2, 9] uint8 (1 = padding; sample 1 has 7 tokens)
  params.txt   layer, tokens per sample, eta, iters, t
  small_f32_x3.npy  x_t [2, T, F] after ITERS normalised iterations
"""
import argparse
import os
import sys

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from gen_guidance import attention_maps  # noqa: E402
from gen_mdm import load_ref  # noqa: E402

F = 263
T = 64
LAYER, TOKENS, ETA, ITERS, STEP_T = 5, (4, 3), 0.02, 3, 49


def guide_normalized(model, x, t, H, pad, layer, tokens, eta, iters):
    """Normalised MultiAct on every sample, each with its own token and its own norms."""
    x = x.clone().double()
    B = x.shape[0]
    for _ in range(iters):
        xg = x.float().detach().requires_grad_(True)
        A = attention_maps(model, xg, t, H, pad, layer)[layer]  # [B, T, N]
        L = sum(((1.0 - A[b, :, tokens[b]]) ** 2).mean() for b in range(B))  # samples are independent
        (g,) = torch.autograd.grad(L, xg)
        g = g.double()
        for b in range(B):
            gn = torch.linalg.norm(g[b])
            if gn > 0 and torch.isfinite(gn):
                x[b] = x[b] - eta * torch.linalg.norm(x[b]) * g[b] / gn
    return x.float()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--mdm", default=None, help="folder of gen_mdm.py fixtures (default: OUT/../mdm)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    src = args.mdm or os.path.join(os.path.dirname(os.path.abspath(args.out.rstrip("/"))), "mdm")
    torch.set_num_threads(max(1, min(2, os.cpu_count() or 1)))
    sv = lambda name, a: np.save(os.path.join(args.out, name), np.ascontiguousarray(a))  # noqa: E731

    path = os.path.join(src, "small_f32.mact")
    if not os.path.exists(path):
        raise SystemExit("gen_steprule: %s missing (run gen_mdm.py first)" % path)
    meta, _, model = load_ref(path)
    TD = int(meta["mdm.text_dim"])
    rng = np.random.default_rng(4242)
    x = rng.normal(size=(2, T, F)).astype(np.float32)
    H = rng.normal(size=(2, 9, TD)).astype(np.float32)
    pad = np.zeros((2, 9), dtype=bool)
    pad[1, 7:] = True
    sv("s_x.npy", x)
    sv("s_H.npy", H)
    sv("s_pad.npy", pad.astype(np.uint8))
    with open(os.path.join(args.out, "params.txt"), "w") as f:
        f.write("layer %d tokens %d %d eta %g iters %d t %d\n" % (LAYER, TOKENS[0], TOKENS[1], ETA, ITERS, STEP_T))
    x3 = guide_normalized(model, torch.from_numpy(x), STEP_T, torch.from_numpy(H), torch.from_numpy(pad), LAYER, TOKENS,
                          ETA, ITERS)
    sv("small_f32_x3.npy", x3.numpy())
    print("gen_steprule: small_f32 done", flush=True)


if __name__ == "__main__":
    main()
