#!/usr/bin/env python3
"""PyTorch side of bench_generate: the reference MDM + DistilBERT (test/ref/mdm_ref.py,
test/ref/distilbert_ref.py) on the full-size f32 twin, one 50-step CFG generation
(BERT once, 50 denoiser steps, un-normalize, recover_from_ric), torch.inference_mode(),
torch.set_num_threads(threads), in every configuration a PyTorch user could pick
(docs/benchmark.md):

  cfg sequential, f32     the two CFG branches one after the other, as MDM's
                          ClassifierFreeSampleModel does (the old like-for-like row)
  cfg batched,    f32     both branches as one batch of 2 (text states and zeros)
  cfg batched,    bf16    the same under torch.autocast("cpu", dtype=torch.bfloat16)
                          (model calls only; the sampler's state stays f32)
  cfg batched,    int8    torch.ao.quantization.quantize_dynamic on the nn.Linear layers
                          of MDM and DistilBERT (qint8 weights, activations quantized per call)

Every configuration is checked against the f32 sequential run on the same seed,
thread count and frames: the max |x - x_ref| of the 50-step sample (normalized
features) is in the row's note, and a row over its tolerance is flagged
"wrong": bench/run.py never takes a wrong row as PyTorch's fastest.
Peak RSS is VmHWM, reset (clear_refs) before each row, after the weights are
loaded and the container's numpy copy is freed: what a loaded model uses to run.

Usage: torch_generate.py [--threads 1,2] [--frames 120,196] [--configs sequential,batched,bf16,int8]
(the defaults of --threads / --frames come from MULTIACT_BENCH_THREADS / MULTIACT_BENCH_FRAMES, as bench_generate's)
"""
import argparse
import gc
import json
import os
import sys
import time

import numpy as np
import torch
import torch.nn as nn

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "test", "ref"))

from weights_converter.mact import read_mact  # noqa: E402
import distilbert_ref  # noqa: E402
import gen_motion  # noqa: E402
import mdm_ref  # noqa: E402

PROMPT = "a person walks forward and then turns around"
# (cfg, type) of each configuration; type is the arithmetic of the weight products.
CONFIGS = {
    "sequential": ("sequential", "f32"),
    "batched": ("batched", "f32"),
    "bf16": ("batched", "bf16"),
    "int8": ("batched", "int8"),
}
# Max |x - x_ref| of the 50-step sample allowed per type. f32: the library's own
# 50-step parity bound; bf16 / int8 round activations, like the library's q8_0
# path, whose bound against the f32 model is 0.25 (test/test_sampler.cpp).
TOLERANCE = {"f32": 1e-3, "bf16": 0.25, "int8": 0.25}


def vm_hwm_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return 0.0


def reset_hwm():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def cfg_sequential(model, x, t, H, pad, scale):
    return mdm_ref.cfg_model(model, x, t, H, pad, scale)


def cfg_batched(model, x, t, H, pad, scale):
    """Both CFG branches as one batch: the unconditional half gets zeroed text
    states, which is all MDMRef.forward(uncond=True) does differently."""
    B = x.shape[0]
    out = model(torch.cat([x, x]), t, torch.cat([H, torch.zeros_like(H)]), torch.cat([pad, pad]), uncond=False)
    out = out.float()
    return out[B:] + scale * (out[:B] - out[B:])


def quantize_int8(module):
    """quantize_dynamic on nn.Linear, in place. Returns (quantized, kept) module names:
    MultiheadAttention's out_proj is a NonDynamicallyQuantizableLinear and its
    in_proj is a bare Parameter, so both stay f32 (checked here, not assumed)."""
    linears = [n for n, m in module.named_modules() if isinstance(m, nn.Linear)]
    torch.ao.quantization.quantize_dynamic(module, {nn.Linear}, dtype=torch.qint8, inplace=True)
    after = dict(module.named_modules())
    quant = [n for n in linears if "quantized" in type(after[n]).__module__]
    kept = [n for n in linears if "quantized" not in type(after[n]).__module__]
    return quant, kept


def load(fix):
    path = os.path.join(fix, "mdm", "full_f32.mact")
    meta, tensors, _ = read_mact(path)
    D, L, H, FF = (int(meta["mdm." + k]) for k in ("latent_dim", "layers", "heads", "ff_size"))
    model = mdm_ref.MDMRef(D, L, H, FF, 263, int(meta["mdm.text_dim"]),
                           tensors["mdm.sequence_pos_encoder.pe"].shape[0]).load_mact_tensors(tensors)
    hp = {k: int(meta["bert." + k]) for k in distilbert_ref.HP_KEYS}
    bert = distilbert_ref.from_arrays(hp, {k[5:]: v for k, v in tensors.items() if k.startswith("bert.")})
    vocab = {w: i for i, w in enumerate(meta["tokenizer.vocab"])}
    mean = torch.from_numpy(np.asarray(meta["motion.mean"], dtype=np.float32))
    std = torch.from_numpy(np.asarray(meta["motion.std"], dtype=np.float32))
    del tensors, meta
    gc.collect()
    return model, bert, vocab, mean, std


def generate(model, bert, vocab, mean, std, T, cfg, typ, scale=2.5):
    """One 50-step CFG sample; returns (joints, normalized sample x)."""
    sch = mdm_ref.cosine_schedule(50)
    step = cfg_batched if cfg == "batched" else cfg_sequential
    ac = torch.autocast("cpu", dtype=torch.bfloat16) if typ == "bf16" else None
    ids = torch.tensor([[101] + [vocab[w] for w in PROMPT.split()] + [102]])
    mask = torch.ones_like(ids)
    if ac:
        with ac:
            Hs = bert(ids, mask).float()
    else:
        Hs = bert(ids, mask)
    pad = mask == 0
    x = torch.randn(1, T, 263)
    for k in range(50):
        t = 49 - k
        if ac:
            with ac:
                x0 = step(model, x, t, Hs, pad, scale).float()
        else:
            x0 = step(model, x, t, Hs, pad, scale)
        mean_t = torch.tensor(sch["coef1"][t], dtype=torch.float32) * x0 + \
            torch.tensor(sch["coef2"][t], dtype=torch.float32) * x
        sigma = torch.exp(0.5 * torch.tensor(sch["posterior_log_variance_clipped"][t], dtype=torch.float32))
        x = mean_t + (sigma * torch.randn_like(x) if t > 0 else 0.0)
    return gen_motion.recover_from_ric(x * std + mean, 22), x


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", default=os.environ.get("MULTIACT_BENCH_THREADS") or "1,2")
    ap.add_argument("--frames", default=os.environ.get("MULTIACT_BENCH_FRAMES") or "120,196")
    ap.add_argument("--configs", default=",".join(CONFIGS))
    args = ap.parse_args()
    threads_list = [int(v) for v in args.threads.split(",")]
    frames_list = [int(v) for v in args.frames.split(",")]
    configs = [c for c in CONFIGS if c in args.configs.split(",")]
    fix = os.environ.get("MULTIACT_FIXTURES", os.path.join(ROOT, "build", "fixtures"))
    reps = max(1, int(os.environ.get("MULTIACT_BENCH_REPS", "2")))
    model, bert, vocab, mean, std = load(fix)
    refs = {}  # (threads, frames) -> x of the f32 sequential run, seed 10
    if "sequential" not in configs:
        configs = ["sequential"] + configs  # the reference every row is checked against
        untimed = {"sequential"}
    else:
        untimed = set()

    for name in configs:  # int8 last: it quantizes the modules in place
        cfg, typ = CONFIGS[name]
        extra = ""
        if typ == "int8":
            q1, k1 = quantize_int8(model)
            q2, k2 = quantize_int8(bert)
            kept = [n for n in k1 if n.endswith("out_proj")]
            extra = ", %d Linear int8 (engine %s); f32: MHA in_proj (a Parameter) and %d out_proj" % (
                len(q1) + len(q2), torch.backends.quantized.engine, len(kept))
            gc.collect()
        for threads in threads_list:
            torch.set_num_threads(threads)
            for frames in frames_list:
                reset = reset_hwm()
                ms = []
                x_first = None
                with torch.inference_mode():
                    for r in range(reps if name not in untimed else 1):
                        torch.manual_seed(10 + r)
                        t0 = time.perf_counter()
                        _, x = generate(model, bert, vocab, mean, std, frames, cfg, typ)
                        ms.append((time.perf_counter() - t0) * 1000.0)
                        if r == 0:
                            x_first = x
                if name == "sequential":
                    refs[(threads, frames)] = x_first
                if name in untimed:
                    continue
                err = float((x_first - refs[(threads, frames)]).abs().max())
                ok = err <= TOLERANCE[typ]
                ms.sort()
                print(json.dumps({"bench": "generate", "impl": "torch", "frames": frames, "threads": threads,
                                  "type": typ, "cfg": cfg, "ms": round(ms[0], 1), "ms_max": round(ms[-1], 1),
                                  "peak_rss_mb": round(vm_hwm_mb(), 1), "text_tokens": len(PROMPT.split()) + 2,
                                  "max_err": float("%.3g" % err), "wrong": not ok,
                                  "note": "torch %s, cfg %s, %s; max|x-x_f32| %.2g%s%s" % (
                                      torch.__version__, cfg, typ, err, "" if ok else " OVER TOLERANCE %g" %
                                      TOLERANCE[typ], extra) + ("" if reset else ", VmHWM not reset")}),
                      flush=True)


if __name__ == "__main__":
    main()
