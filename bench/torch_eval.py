"""torch_eval.py — the PyTorch side of bench_eval: one 196-frame motion and one
caption through test/ref/t2m_ref.py (nn.GRU, nn.Conv1d, ...) on the full-size
twin, torch.inference_mode. The caption's word/POS tokens are given (no spaCy),
the C++ side tags the raw caption inside its timing. JSON lines for bench/run.py."""
import json
import os
import resource
import sys
import time

import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "test", "ref"))
sys.path.insert(0, ROOT)
import t2m_ref  # noqa: E402
from weights_converter.mact import read_mact  # noqa: E402

TOKENS = "a/DET person/NOUN walk/VERB forward/ADV while/SCONJ wave/VERB his/DET right/ADJ hand/NOUN".split()


def main():
    fixtures = os.environ.get("MULTIACT_FIXTURES", os.path.join(ROOT, "build", "fixtures"))
    path = os.path.join(fixtures, "evaluator", "eval_full.mact")
    if not os.path.exists(path):
        print("torch_eval: missing %s (run make fixtures)" % path, file=sys.stderr)
        return 1
    meta, tensors, _ = read_mact(path)
    ev = t2m_ref.Evaluator(meta, tensors)
    t = np.arange(196)[:, None]
    d = np.arange(263)[None, :]
    feats = (0.1 * np.sin(0.05 * t * (1 + d % 7) + d)).astype(np.float32)
    for threads in (1, 2):
        torch.set_num_threads(threads)
        ms = []
        with torch.inference_mode():
            for r in range(3 + 20):
                t0 = time.perf_counter()
                we, po, n, _, _ = ev.text_input(TOKENS)
                m, ml = ev.motion_input(feats)
                te, me = ev.embeddings(we[None], po[None], [n], m[None], [ml])
                dist = float(np.linalg.norm(te[0] - me[0]))
                t1 = time.perf_counter()
                if r >= 3:
                    ms.append((t1 - t0) * 1e3)
        ms.sort()
        print(json.dumps({"bench": "eval", "impl": "torch", "type": "f32", "frames": 196, "threads": threads,
                          "ms": round(ms[len(ms) // 2], 3), "ms_min": round(ms[0], 3), "ms_max": round(ms[-1], 3),
                          "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
                          "note": "mm_dist %.4f" % dist}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
