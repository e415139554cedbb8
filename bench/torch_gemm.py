"""torch_gemm.py — the PyTorch side of bench_gemm: y = x @ W.T + b (torch.addmm,
what nn.Linear runs) on the same shapes, f32, 1 and 2 threads, under
torch.inference_mode; median of repeated runs. JSON lines for bench/run.py:
  {"bench":"gemm","impl":"torch","type":"f32","M":..,"K":..,"N":..,"threads":..,"ms":..,"ms_min":..,"gflops":..,"blas":..}
Usage: torch_gemm.py [--threads 1,2] [--reps N] [--quick]"""
import argparse
import json
import os
import sys
import time

import torch

SHAPES = [(512, 512), (512, 1024), (512, 1536), (1024, 512)]  # (K, N), as bench_gemm.cpp
ROWS = [120, 240, 392]


def blas_name():
    """BLAS_INFO from torch's build config plus the BLAS library actually mapped (Debian: libblas.so.3 alternative)."""
    info = "unknown"
    for item in torch.__config__.show().replace("\n", ",").split(","):
        if item.strip().startswith("BLAS_INFO="):
            info = item.strip().split("=", 1)[1]
    torch.mm(torch.ones(64, 64), torch.ones(64, 64))  # make sure the BLAS is loaded
    libs = set()
    try:
        with open("/proc/self/maps") as f:
            for line in f:
                path = line.split()[-1]
                if "blas" in os.path.basename(path).lower():
                    libs.add(os.path.realpath(path))
    except OSError:
        pass
    return info + (" " + ";".join(sorted(libs)) if libs else "")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--reps", type=int, default=15)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    shapes, rows = SHAPES, ROWS
    if args.quick:
        shapes, rows = SHAPES[:2], [120, 392]
    blas = blas_name()
    env_note = ",".join(v for v in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE") if v in os.environ)
    if env_note:
        print("torch_gemm: warning: %s set (slows OpenBLAS)" % env_note, file=sys.stderr)
    g = torch.Generator().manual_seed(42)
    for threads in [int(t) for t in args.threads.split(",") if t]:
        torch.set_num_threads(threads)
        for K, N in shapes:
            w = (torch.rand(N, K, generator=g) - 0.5) * 0.1
            b = torch.rand(N, generator=g) - 0.5
            for M in rows:
                x = torch.rand(M, K, generator=g) - 0.5
                out = torch.empty(M, N)
                ms = []
                with torch.inference_mode():
                    for r in range(3 + args.reps):
                        t0 = time.perf_counter()
                        torch.addmm(b, x, w.t(), out=out)
                        t1 = time.perf_counter()
                        if r >= 3:
                            ms.append((t1 - t0) * 1e3)
                ms.sort()
                med = ms[len(ms) // 2]
                print(json.dumps({"bench": "gemm", "impl": "torch", "type": "f32", "M": M, "K": K, "N": N,
                                  "threads": threads, "ms": round(med, 4), "ms_min": round(ms[0], 4),
                                  "gflops": round(2.0 * M * K * N / (med * 1e6), 2), "blas": blas}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
