#!/usr/bin/env python3
"""PyTorch side of bench_generate: the reference MDM + DistilBERT (test/ref/mdm_ref.py,
test/ref/distilbert_ref.py) on the full-size f32 twin, one 50-step CFG generation
(BERT once, two forward passes per step as MDM's ClassifierFreeSampleModel does,
un-normalize, recover_from_ric), torch.inference_mode(), torch.set_num_threads(threads).
Peak RSS is VmHWM, reset (clear_refs) after the weights are loaded and the
container's numpy copy is freed, so it measures what a loaded model uses to run.
"""
import gc
import json
import os
import sys
import time

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "test", "ref"))

from weights_converter.mact import read_mact  # noqa: E402
import distilbert_ref  # noqa: E402
import gen_motion  # noqa: E402
import mdm_ref  # noqa: E402

PROMPT = "a person walks forward and then turns around"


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


def main():
    fix = os.environ.get("MULTIACT_FIXTURES", os.path.join(ROOT, "build", "fixtures"))
    path = os.path.join(fix, "mdm", "full_f32.mact")
    reps = max(1, int(os.environ.get("MULTIACT_BENCH_REPS", "2")))
    meta, tensors, _ = read_mact(path)
    D, L, H, FF = (int(meta["mdm." + k]) for k in ("latent_dim", "layers", "heads", "ff_size"))
    model = mdm_ref.MDMRef(D, L, H, FF, 263, int(meta["mdm.text_dim"]), 256).load_mact_tensors(tensors)
    hp = {k: int(meta["bert." + k]) for k in distilbert_ref.HP_KEYS}
    bert = distilbert_ref.from_arrays(hp, {k[5:]: v for k, v in tensors.items() if k.startswith("bert.")})
    vocab = {w: i for i, w in enumerate(meta["tokenizer.vocab"])}
    mean = torch.from_numpy(np.asarray(meta["motion.mean"], dtype=np.float32))
    std = torch.from_numpy(np.asarray(meta["motion.std"], dtype=np.float32))
    sch = mdm_ref.cosine_schedule(50)
    del tensors, meta
    gc.collect()
    reset = reset_hwm()

    def generate(T):
        ids = torch.tensor([[101] + [vocab[w] for w in PROMPT.split()] + [102]])
        mask = torch.ones_like(ids)
        Hs = bert(ids, mask)
        pad = mask == 0
        x = torch.randn(1, T, 263)
        for k in range(50):
            t = 49 - k
            out = model(x, t, Hs, pad, uncond=False)
            out_u = model(x, t, Hs, pad, uncond=True)
            x0 = out_u + 2.5 * (out - out_u)
            mean_t = torch.tensor(sch["coef1"][t], dtype=torch.float32) * x0 + \
                torch.tensor(sch["coef2"][t], dtype=torch.float32) * x
            sigma = torch.exp(0.5 * torch.tensor(sch["posterior_log_variance_clipped"][t], dtype=torch.float32))
            x = mean_t + (sigma * torch.randn_like(x) if t > 0 else 0.0)
        return gen_motion.recover_from_ric(x * std + mean, 22)

    for threads in (1, 2):
        torch.set_num_threads(threads)
        for frames in (120, 196):
            ms = []
            with torch.inference_mode():
                for r in range(reps):
                    torch.manual_seed(10 + r)
                    t0 = time.perf_counter()
                    generate(frames)
                    ms.append((time.perf_counter() - t0) * 1000.0)
            ms.sort()
            print(json.dumps({"bench": "generate", "impl": "torch", "frames": frames, "threads": threads, "type": "f32",
                              "ms": round(ms[0], 1), "ms_max": round(ms[-1], 1), "peak_rss_mb": round(vm_hwm_mb(), 1),
                              "note": "torch %s, VmHWM %s after load" % (torch.__version__,
                                                                         "reset" if reset else "not reset")}),
                  flush=True)


if __name__ == "__main__":
    main()
