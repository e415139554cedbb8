#!/usr/bin/env python3
"""Reference outputs of the non-GEMM operators (src/cpu/ops.h) from PyTorch.

Run as: /usr/bin/python3 test/ref/gen_ops.py --out build/fixtures/ops/
Every array is written as .npy (float32, or int32 for ids/masks).
"""
import argparse
import os

import numpy as np
import torch
import torch.nn.functional as F


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    out = ap.parse_args().out
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(1234)

    def save(name, t):
        a = t.detach().numpy() if isinstance(t, torch.Tensor) else t
        if a.dtype == np.float64:
            a = a.astype(np.float32)
        np.save(os.path.join(out, name + ".npy"), np.ascontiguousarray(a))

    with torch.no_grad():
        # LayerNorm: MDM eps 1e-5 (512 wide), DistilBERT eps 1e-12 (768 wide), an odd width.
        for name, rows, n, eps in (("ln_mdm", 7, 512, 1e-5), ("ln_bert", 5, 768, 1e-12), ("ln_odd", 3, 263, 1e-5)):
            x = torch.randn(rows, n) * 2.5 + 1.5
            g = torch.randn(n) * 0.5 + 1.0
            b = torch.randn(n) * 0.1
            save(name + "_x", x)
            save(name + "_g", g)
            save(name + "_b", b)
            save(name + "_y", F.layer_norm(x, (n,), g, b, eps))

        # Masked softmax: scores * scale, masked keys filled with -inf.
        for name, rows, n, scale in (("sm_a", 6, 37, 0.125), ("sm_b", 4, 197, 1.0 / 8.0), ("sm_c", 3, 16, 1.0)):
            x = torch.randn(rows, n) * 4.0
            mask = (torch.rand(n) < 0.3).to(torch.int32)
            mask[0] = 0
            save(name + "_x", x)
            save(name + "_mask", mask)
            save(name + "_scale", torch.tensor([scale], dtype=torch.float32))
            save(name + "_y", F.softmax((x * scale).masked_fill(mask.bool(), float("-inf")), dim=-1))

        # Elementwise activations over a wide range, including the erf/exp tails.
        x = torch.cat([torch.randn(2000) * 3.0, torch.linspace(-12, 12, 997), torch.tensor([0.0, -0.0, 1e-6, -1e-6])])
        save("act_x", x)
        save("gelu_y", F.gelu(x))
        save("silu_y", F.silu(x))
        save("lrelu_y", F.leaky_relu(x, 0.2))

        # Conv1d: the T2M MovementConvEncoder layers, and an odd small shape.
        for name, L, cin, cout, k, s, p in (("conv_ev1", 196, 259, 512, 4, 2, 1), ("conv_ev2", 98, 512, 512, 4, 2, 1),
                                            ("conv_odd", 11, 5, 19, 3, 1, 2), ("conv_s3", 23, 33, 17, 5, 3, 0)):
            conv = torch.nn.Conv1d(cin, cout, k, stride=s, padding=p)
            x = torch.randn(L, cin)
            y = conv(x.t().unsqueeze(0))[0].t()  # channels-last in and out
            save(name + "_x", x)
            save(name + "_w", conv.weight)
            save(name + "_b", conv.bias)
            save(name + "_cfg", np.array([L, cin, cout, k, s, p], dtype=np.int32))
            save(name + "_y", y)

        # Bidirectional GRU over a sequence, learned-style initial state.
        I, H, T = 20, 24, 9
        gru = torch.nn.GRU(I, H, batch_first=True, bidirectional=True)
        x = torch.randn(1, T, I)
        h0 = torch.randn(2, 1, H) * 0.5
        y, hn = gru(x, h0)
        save("gru_x", x[0])
        save("gru_h0", h0[:, 0])
        for nm in ("weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0"):
            save("gru_" + nm, getattr(gru, nm))
            save("gru_" + nm + "_reverse", getattr(gru, nm + "_reverse"))
        save("gru_y", y[0])
        save("gru_hn", hn[:, 0])

        # Embedding gather.
        table = torch.randn(50, 16)
        ids = torch.tensor([0, 49, 7, 7, 13, 1, 48, 25, 3, 30, 11, 2], dtype=torch.int64)
        save("emb_table", table)
        save("emb_ids", ids.to(torch.int32))
        save("emb_y", F.embedding(ids, table))


if __name__ == "__main__":
    main()
