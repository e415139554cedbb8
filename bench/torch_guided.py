#!/usr/bin/env python3
"""PyTorch side of bench_guided: the reference MDM (test/ref/mdm_ref.py) on the
full-size f32 twin, backbone and MultiAct-guided (t̂ = 46, ℓ = 5, token 3,
18 iterations of autograd through layers 0..5 per guided step, as
test/ref/gen_guidance.py), 120 frames, 1 and 2 threads. It takes random text
states instead of running DistilBERT (one encode is < 2% of a generation; the
C++ side includes it), so its ratio is, if anything, slightly flattered.

Configurations (bench/torch_generate.py describes them): the CFG pass batched
(both branches as one batch of 2) in f32, backbone and guided, so guided ÷
backbone is taken within one configuration; and backbone-only rows for bf16
autocast and int8 dynamic quantization (autograd does not run through
quantized modules, and a guided run at bf16 is not the reference method).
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

import gen_guidance  # noqa: E402
import mdm_ref  # noqa: E402
from gen_mdm import load_ref  # noqa: E402
import torch_generate  # noqa: E402

# (name, cfg, type, modes)
CONFIGS = [("batched", "batched", "f32", (False, True)),
           ("bf16", "batched", "bf16", (False,)),
           ("int8", "batched", "int8", (False,))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", default=os.environ.get("MULTIACT_BENCH_THREADS") or "1,2")
    threads_list = [int(v) for v in ap.parse_args().threads.split(",")]
    fix = os.environ.get("MULTIACT_FIXTURES", os.path.join(ROOT, "build", "fixtures"))
    reps = max(1, int(os.environ.get("MULTIACT_BENCH_REPS", "2")))
    meta, _, model = load_ref(os.path.join(fix, "mdm", "full_f32.mact"))
    H = torch.from_numpy(np.random.default_rng(3).normal(size=(1, 10, int(meta["mdm.text_dim"]))).astype(np.float32))
    pad = torch.zeros(1, 10, dtype=torch.bool)
    sch = mdm_ref.cosine_schedule(50)
    T = 120

    def generate(guided, typ):
        x = torch.randn(1, T, 263)
        for k in range(50):
            t = 49 - k
            if guided and t > 46:
                x = gen_guidance.guide(model, x, t, H, pad, 5, 3, 0.02, 18)
            with torch.inference_mode():
                if typ == "bf16":
                    with torch.autocast("cpu", dtype=torch.bfloat16):
                        x0 = torch_generate.cfg_batched(model, x, t, H, pad, 2.5).float()
                else:
                    x0 = torch_generate.cfg_batched(model, x, t, H, pad, 2.5)
                mean = torch.tensor(sch["coef1"][t], dtype=torch.float32) * x0 + \
                    torch.tensor(sch["coef2"][t], dtype=torch.float32) * x
                sigma = torch.exp(0.5 * torch.tensor(sch["posterior_log_variance_clipped"][t], dtype=torch.float32))
                x = mean + (sigma * torch.randn_like(x) if t > 0 else 0.0)
        return x

    for name, cfg, typ, modes in CONFIGS:  # int8 last: it quantizes the modules in place
        note = "torch %s, cfg %s, %s" % (torch.__version__, cfg, typ)
        if typ == "int8":
            q, _ = torch_generate.quantize_int8(model)
            note += ", %d Linear int8 (engine %s)" % (len(q), torch.backends.quantized.engine)
        for threads in threads_list:
            torch.set_num_threads(threads)
            for guided in modes:
                ms = []
                for r in range(reps):
                    torch.manual_seed(10 + r)
                    t0 = time.perf_counter()
                    generate(guided, typ)
                    ms.append((time.perf_counter() - t0) * 1000.0)
                ms.sort()
                print(json.dumps({"bench": "guided", "impl": "torch", "mode": "guided" if guided else "backbone",
                                  "frames": T, "threads": threads, "type": typ, "cfg": cfg, "ms": round(ms[0], 1),
                                  "ms_max": round(ms[-1], 1), "note": note}), flush=True)


if __name__ == "__main__":
    main()
