"""torch_bert.py — the PyTorch side of bench_bert: one-prompt encode with the
reference DistilBERT (test/ref/distilbert_ref.py) on the full-size f32 twin,
1 and 2 threads, torch.inference_mode; JSON lines for bench/run.py."""
import json
import os
import resource
import sys
import time

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "test", "ref"))
sys.path.insert(0, ROOT)
import distilbert_ref  # noqa: E402

IDS = [101, 1037, 2711, 7365, 2830, 1998, 2059, 4332, 2105, 2000, 2187, 102]  # same as bench_bert.cpp


def main():
    fixtures = os.environ.get("MULTIACT_FIXTURES", os.path.join(ROOT, "build", "fixtures"))
    path = os.path.join(fixtures, "bert", "full_f32.mact")
    if not os.path.exists(path):
        print("torch_bert: missing %s (run make fixtures)" % path, file=sys.stderr)
        return 1
    model = distilbert_ref.from_mact(path)
    ids = torch.tensor([IDS], dtype=torch.long)
    mask = torch.ones_like(ids)
    for threads in (1, 2):
        torch.set_num_threads(threads)
        ms = []
        with torch.inference_mode():
            for r in range(3 + 20):
                t0 = time.perf_counter()
                model(ids, mask)
                t1 = time.perf_counter()
                if r >= 3:
                    ms.append((t1 - t0) * 1e3)
        ms.sort()
        print(json.dumps({"bench": "bert_encode", "impl": "torch", "type": "f32", "tokens": len(IDS),
                          "threads": threads, "ms": round(ms[len(ms) // 2], 3), "ms_min": round(ms[0], 3),
                          "ms_max": round(ms[-1], 3),
                          "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)}),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
