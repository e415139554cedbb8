#!/usr/bin/env python3
"""make bench: runs every build/bench/bench_* binary and its bench/torch_*.py
twin on this machine, in the same run, and prints speed ratios and peak memory.

Each program prints JSON lines such as
  {"bench": "gemm", "impl": "multiact", "type": "q8_0", "M": 120, "K": 512, "N": 512, "threads": 2, "ms": 0.21}
Rows of the two implementations are paired on every key except impl/type/ms
and the measured fields; the ratio is torch_ms / multiact_ms (> 1: faster).
The PyTorch side runs with OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE removed from
its environment (this machine sets them and they slow OpenBLAS).
"""
import argparse
import json
import os
import subprocess
import sys

MEASURED = {"impl", "type", "ms", "gflops", "peak_rss_mb", "note", "blas", "ms_min", "ms_max"}


def run(cmd, env):
    """Runs cmd and returns its JSON rows (each program reports its own peak RSS)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, env=env, text=True)
    out, _ = proc.communicate()
    status = proc.returncode
    rows = []
    for line in out.splitlines():
        line = line.strip()
        if line.startswith("{"):
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                print("bench: unparsable line from %s: %s" % (cmd[0], line), file=sys.stderr)
    if status != 0:
        print("bench: %s exited with %d" % (" ".join(cmd), status), file=sys.stderr)
    return rows


def key(row):
    return tuple(sorted((k, v) for k, v in row.items() if k not in MEASURED))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--only", default="", help="comma-separated bench names (gemm, bert, generate, ...)")
    ap.add_argument("--json", default=None, help="write all rows here (default BUILD/bench/results.json)")
    args = ap.parse_args()

    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(here)
    names = sorted(f[len("bench_"):-len(".cpp")] for f in os.listdir(here)
                   if f.startswith("bench_") and f.endswith(".cpp"))
    if args.only:
        names = [n for n in names if n in args.only.split(",")]
    torch_env = dict(os.environ)
    torch_env.pop("OPENBLAS_CORETYPE", None)
    torch_env.pop("OPENBLAS_L2_SIZE", None)
    env = dict(os.environ)
    env.setdefault("MULTIACT_FIXTURES", os.path.join(args.build, "fixtures"))
    torch_env.setdefault("MULTIACT_FIXTURES", env["MULTIACT_FIXTURES"])

    all_rows = []
    for name in names:
        exe = os.path.join(args.build, "bench", "bench_" + name)
        ours = run([exe], env) if os.path.exists(exe) else []
        script = os.path.join(here, "torch_" + name + ".py")
        theirs = run(["/usr/bin/python3", script], torch_env) if os.path.exists(script) else []
        all_rows += ours + theirs
        ref = {}
        for r in theirs:
            ref[key(r)] = r
        print("\n## %s" % name)
        cols = [k for k in (ours[0].keys() if ours else []) if k not in MEASURED and k != "bench"]
        print("| " + " | ".join(cols + ["type", "multiact ms", "torch ms", "speed-up", "multiact MiB", "torch MiB"]) + " |")
        print("|" + "---|" * (len(cols) + 6))
        for r in ours:
            t = ref.get(key(r))
            tm = t["ms"] if t else None
            ratio = "%.2fx" % (tm / r["ms"]) if tm and r["ms"] > 0 else "-"
            print("| " + " | ".join(str(r.get(c, "")) for c in cols) + " | %s | %.3f | %s | %s | %s | %s |" % (
                r.get("type", "f32"), r["ms"], "%.3f" % tm if tm else "-", ratio,
                r.get("peak_rss_mb", "-"), t.get("peak_rss_mb", "-") if t else "-"))
        # Benches with a "mode" key (e.g. guided vs backbone): each mode's time
        # over the backbone's, per implementation, in the same run.
        modes = [r for r in ours + theirs if "mode" in r and r.get("mode") != "backbone"]
        if modes:
            print("\n| impl | type | threads | mode | ms | backbone ms | ratio |\n|---|---|---|---|---|---|---|")
            base = {}
            for r in ours + theirs:
                if r.get("mode") == "backbone":
                    k = tuple(sorted((a, b) for a, b in r.items() if a not in MEASURED | {"mode"})) + (r.get("impl"), r.get("type"))
                    base[k] = r["ms"]
            for r in modes:
                k = tuple(sorted((a, b) for a, b in r.items() if a not in MEASURED | {"mode"})) + (r.get("impl"), r.get("type"))
                b = base.get(k)
                print("| %s | %s | %s | %s | %.1f | %s | %s |" % (r.get("impl"), r.get("type", "f32"), r.get("threads", ""),
                      r["mode"], r["ms"], "%.1f" % b if b else "-", "x%.2f" % (r["ms"] / b) if b else "-"))
    out = args.json or os.path.join(args.build, "bench", "results.json")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as f:
        json.dump(all_rows, f, indent=1)
    print("\nrows written to %s" % out)


if __name__ == "__main__":
    main()
