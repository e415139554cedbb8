#!/usr/bin/env python3
"""make bench: runs every build/bench/bench_* binary and its bench/torch_*.py
twin on this machine, in the same run, and prints speed ratios, peak memory and,
for the 50-step generation, the percentage of the machine's floor
(docs/benchmark.md describes every table and how the floor is counted).

Each program prints JSON lines such as
  {"bench": "gemm", "impl": "multiact", "type": "q8_0", "M": 120, "K": 512, "N": 512, "threads": 2, "ms": 0.21}
Rows of the two implementations are paired on every key except the ones in
MEASURED (impl, type, cfg, times, ...). PyTorch may report several
configurations (cfg / type) for one key; a multiact row is compared with the
fastest of them that is not flagged "wrong" (its output off the f32 reference),
and the configuration is named. The PyTorch side runs with OPENBLAS_CORETYPE /
OPENBLAS_L2_SIZE removed from its environment (this machine sets them and they
slow OpenBLAS).

  bench/run.py [--build build] [--only peak,generate] [--skip gemm] [--json out.json] [--table out.md]
  make bench BENCH_ONLY=generate,peak      (BENCH_ONLY / BENCH_SKIP are read from the environment)
"""
import argparse
import json
import os
import subprocess
import sys
import time

MEASURED = {"impl", "type", "cfg", "ms", "gflops", "peak_rss_mb", "note", "blas", "ms_min", "ms_max",
            "text_tokens", "max_err", "wrong", "gmacs", "cpu_share", "compute", "fnv"}
# The compute type whose peak bounds a weight storage type (bench_peak's "compute").
COMPUTE_OF = {"f32": "f32", "f16": "bf16", "bf16": "bf16", "q8_0": "int8", "int8": "int8"}
# The PyTorch arithmetic closest to a multiact storage type ("same precision").
TORCH_TYPE_OF = {"f32": "f32", "f16": "bf16", "bf16": "bf16", "q8_0": "int8"}
TORCH_TYPE_LABEL = {"f32": "f32", "bf16": "bf16 autocast", "int8": "int8 dynamic"}
DEFAULT_TEXT_TOKENS = 10  # "[CLS] a person walks forward and then turns around [SEP]"
STEPS = 50


# ---------------------------------------------------------------- MAC counts
# One multiply-accumulate = one MAC; a linear layer of K inputs and N outputs on M
# rows is M*K*N; attention over Tq queries and Tk keys of width D (all heads) is
# Tq*Tk*D for the scores plus Tq*Tk*D for P V. Layer norms, softmax, GELU, biases
# and the sampler's element-wise work are not counted (O(rows * D), < 0.5 %).

def bert_macs(dim, layers, hidden, n):
    """DistilBERT on n tokens: per layer q, k, v, out (4 n dim^2), scores + P V
    (2 n^2 dim), FFN (2 n dim hidden)."""
    return layers * (4 * n * dim * dim + 2 * n * n * dim + 2 * n * dim * hidden)


def mdm_sample_macs(D, L, FF, F, TD, T, N, steps=STEPS, naive=False):
    """MACs of the MDM part of one CFG sample (batch 1, T frames, N text tokens).

    naive=True: what the reference (PyTorch, either CFG layout) computes: every
    step runs the whole model on both branches, text memory (embed_text, the
    cross-attention K/V) and timestep MLP included.

    naive=False: what multiact computes (src/model/mdm.h): per generation
    embed_text and each layer's text K/V once; per step the timestep MLP once,
    the input projection and layer 0's self-attention once (both branches have
    the same input up to layer 0's first norm), each layer's W_v te once, the
    conditional cross-attention (q, scores, P V, out), the unconditional one as
    one row through out_proj (its memory rows are all equal), and both branches
    of everything else."""
    if naive:
        per_branch = (2 * D * D + N * TD * D + T * F * D + T * D * F +
                      L * (T * 3 * D * D + 2 * T * T * D + T * D * D +      # self-attention
                           T * D * D + N * 2 * D * D + 2 * T * N * D + T * D * D +  # cross-attention
                           2 * T * D * FF))                                 # FFN
        return steps * 2 * per_branch
    once = N * TD * D + L * N * D * 2 * D
    self_attn_1 = T * 3 * D * D + 2 * T * T * D + T * D * D  # one branch
    per_step = (2 * D * D + T * F * D + 2 * T * D * F +
                self_attn_1 + (L - 1) * 2 * self_attn_1 +
                L * (D * D + T * D * D + 2 * T * N * D + T * D * D + D * D + 2 * 2 * T * D * FF))
    return once + steps * per_step


def sample_macs(hp, T, N, naive=False):
    """One 50-step CFG sample of the full pipeline: DistilBERT once + MDM."""
    return (bert_macs(hp["bert_dim"], hp["bert_layers"], hp["bert_hidden"], N) +
            mdm_sample_macs(hp["D"], hp["L"], hp["FF"], hp["F"], hp["TD"], T, N, hp.get("steps", STEPS), naive))


def read_hparams(fixtures):
    """Model dims from the full-size twin's metadata (no tensor is decoded)."""
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    import mmap
    from weights_converter.mact import parse_mact
    path = os.path.join(fixtures, "mdm", "full_f32.mact")
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
        info = parse_mact(m, verify_checksum=False)
        meta = {k: v for k, _, _, v in info["kv"]}
    return {"D": int(meta["mdm.latent_dim"]), "L": int(meta["mdm.layers"]), "FF": int(meta["mdm.ff_size"]),
            "F": int(meta.get("mdm.n_features", 263)), "TD": int(meta["mdm.text_dim"]),
            "steps": int(meta.get("mdm.diffusion_steps", STEPS)), "bert_dim": int(meta["bert.dim"]),
            "bert_layers": int(meta["bert.n_layers"]), "bert_hidden": int(meta["bert.hidden_dim"])}


def text_twins(fixtures, outdir, types=("bf16", "f16")):
    """The bf16/f16 MDM twins of the fixtures carry no text encoder; bench_generate
    needs one. Writes OUTDIR/full_<type>.mact: the MDM tensors of mdm/full_<type>.mact
    and the DistilBERT ones of bert/full_<type>.mact, each with its own storage,
    under the metadata (dims, tokenizer, motion statistics) of mdm/full_f32.mact.
    Kept while newer than its inputs."""
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    import mmap
    from weights_converter.mact import parse_mact, read_mact, write_mact
    base = os.path.join(fixtures, "mdm", "full_f32.mact")
    with open(base, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
        info = parse_mact(m, verify_checksum=False)
        meta = {k: v for k, _, _, v in info["kv"]}
        want = sorted(t["name"] for t in info["tensors"])
    os.makedirs(outdir, exist_ok=True)
    for typ in types:
        srcs = [os.path.join(fixtures, "mdm", "full_%s.mact" % typ), os.path.join(fixtures, "bert", "full_%s.mact" % typ)]
        out = os.path.join(outdir, "full_%s.mact" % typ)
        if os.path.exists(out) and all(os.path.getmtime(out) > os.path.getmtime(p) for p in srcs + [base]):
            continue
        tensors = []
        for src, prefix in zip(srcs, ("mdm.", "bert.")):
            _, arrays, storages = read_mact(src, verify_checksum=False)
            tensors += [(n, a, storages[n]) for n, a in arrays.items() if n.startswith(prefix)]
        if sorted(n for n, _, _ in tensors) != want:
            raise ValueError("%s + %s do not hold the tensors of %s" % (srcs[0], srcs[1], base))
        write_mact(out + ".tmp", meta, tensors)
        os.replace(out + ".tmp", out)


# ---------------------------------------------------------------- pairing

def key(row, drop=()):
    return tuple(sorted((k, v) for k, v in row.items() if k not in MEASURED and k not in drop))


def torch_label(row):
    """'f32 batched', 'bf16 autocast batched', 'int8 dynamic sequential', ..."""
    t = TORCH_TYPE_LABEL.get(row.get("type", "f32"), row.get("type", "f32"))
    return t + (" " + row["cfg"] if row.get("cfg") else "")


def fastest(rows):
    ok = [r for r in rows if not r.get("wrong") and r.get("ms", 0) > 0]
    return min(ok, key=lambda r: r["ms"]) if ok else None


def peaks_from_rows(rows):
    """{(compute, threads): best GMAC/s of that compute type's probes}."""
    out = {}
    for r in rows:
        if r.get("bench") == "peak" and r.get("gmacs", 0) > 0:
            k = (r["compute"], r["threads"])
            out[k] = max(out.get(k, 0.0), r["gmacs"])
    return out


def floor_ms(macs, typ, threads, peaks):
    """Time of `macs` at the peak of the type's compute (f32 FMA where the CPU
    has no faster unit for it); None without a probe."""
    comp = COMPUTE_OF.get(typ, "f32")
    g = max(peaks.get((comp, threads), 0.0), peaks.get(("f32", threads), 0.0))
    return macs / (g * 1e9) * 1e3 if g > 0 else None


def generation_table(ours, theirs, peaks, hp):
    """One dict per multiact generation row: its floor, the fastest PyTorch row of
    the same frames/threads, and the PyTorch row of the closest arithmetic."""
    out = []
    for r in ours:
        n = r.get("text_tokens", DEFAULT_TEXT_TOKENS)
        same = [t for t in theirs if key(t) == key(r)]
        best = fastest(same)
        want = "bf16" if r.get("compute") == "bf16" else TORCH_TYPE_OF.get(r.get("type", "f32"))
        prec = fastest([t for t in same if t.get("type", "f32") == want])
        macs = sample_macs(hp, r["frames"], n) if hp else None
        # compute mode bf16 (any storage type): bf16 dots, so the bf16 peak bounds it
        bf16 = r.get("compute") == "bf16"
        fl = floor_ms(macs, "bf16" if bf16 else r.get("type", "f32"), r["threads"], peaks) if macs else None
        out.append({
            "frames": r["frames"], "threads": r["threads"],
            "type": r.get("type", "f32") + (", compute bf16" if bf16 else ""), "ms": r["ms"],
            "peak_rss_mb": r.get("peak_rss_mb"), "macs": macs, "floor_ms": fl,
            "pct_floor": 100.0 * fl / r["ms"] if fl and r["ms"] > 0 else None,
            "torch_best": torch_label(best) if best else None, "torch_best_ms": best["ms"] if best else None,
            "x_best": best["ms"] / r["ms"] if best and r["ms"] > 0 else None,
            "torch_best_rss_mb": best.get("peak_rss_mb") if best else None,
            "torch_same": torch_label(prec) if prec else None, "torch_same_ms": prec["ms"] if prec else None,
            "x_same": prec["ms"] / r["ms"] if prec and r["ms"] > 0 else None,
        })
    return out


def torch_generation_table(theirs, peaks, hp):
    out = []
    for t in theirs:
        n = t.get("text_tokens", DEFAULT_TEXT_TOKENS)
        macs = sample_macs(hp, t["frames"], n) if hp else None
        fl = floor_ms(macs, t.get("type", "f32"), t["threads"], peaks) if macs else None
        out.append({"frames": t["frames"], "threads": t["threads"], "config": torch_label(t), "ms": t["ms"],
                    "pct_floor": 100.0 * fl / t["ms"] if fl and t["ms"] > 0 else None,
                    "own_macs": sample_macs(hp, t["frames"], n, naive=True) if hp else None,
                    "max_err": t.get("max_err"), "wrong": bool(t.get("wrong")),
                    "peak_rss_mb": t.get("peak_rss_mb")})
    return out


def mode_ratios(rows):
    """(row, backbone ms or None) for every non-backbone row of a bench with a
    "mode" key, the backbone taken from the same impl, type, cfg, threads, ..."""
    def k(r):
        return tuple(sorted((a, b) for a, b in r.items() if a not in (MEASURED - {"type", "cfg", "impl"}) | {"mode"}))
    base = {k(r): r["ms"] for r in rows if r.get("mode") == "backbone"}
    return [(r, base.get(k(r))) for r in rows if "mode" in r and r.get("mode") != "backbone"]


# ---------------------------------------------------------------- output

def fmt(v, spec, none="-"):
    return none if v is None else spec % v


def md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def peak_md(rows):
    by, share = {}, {}
    for r in rows:
        if r.get("bench") == "peak":
            by.setdefault((r["compute"], r["op"]), {})[r["threads"]] = r["gmacs"]
            share[(r["compute"], r["op"])] = min(share.get((r["compute"], r["op"]), 1.0), r.get("cpu_share", 1.0))
    # cpu share: the least share of a core a probe thread had (below ~0.95: the machine was busy).
    return md_table(["compute", "instruction", "1 thread GMAC/s", "2 threads GMAC/s", "cpu share"],
                    [[c, op, fmt(v.get(1), "%.0f"), fmt(v.get(2), "%.0f"), "%.2f" % share[(c, op)]]
                     for (c, op), v in by.items()])


def generation_md(gen):
    return md_table(
        ["frames", "threads", "multiact type", "multiact s", "% of floor", "multiact MiB", "PyTorch fastest (config)",
         "PyTorch s", "speed-up", "PyTorch same precision (config)", "speed-up", "PyTorch MiB"],
        [[g["frames"], g["threads"], g["type"], fmt(g["ms"] / 1e3, "%.2f"), fmt(g["pct_floor"], "%.0f %%"),
          fmt(g["peak_rss_mb"], "%.0f"), g["torch_best"] or "-", fmt(g["torch_best_ms"] and g["torch_best_ms"] / 1e3,
                                                                      "%.2f"),
          fmt(g["x_best"], "%.2fx"), g["torch_same"] or "-", fmt(g["x_same"], "%.2fx"),
          fmt(g["torch_best_rss_mb"], "%.0f")] for g in gen])


def torch_generation_md(tg):
    return md_table(["frames", "threads", "PyTorch config", "s", "% of floor", "max abs err vs f32", "MiB"],
                    [[t["frames"], t["threads"], t["config"], fmt(t["ms"] / 1e3, "%.2f"), fmt(t["pct_floor"], "%.0f %%"),
                      fmt(t["max_err"], "%.2g") + (" (wrong)" if t["wrong"] else ""), fmt(t["peak_rss_mb"], "%.0f")]
                     for t in tg])


def modes_md(pairs):
    return md_table(["impl", "config", "threads", "mode", "s", "backbone s", "ratio", "peak MiB"],
                    [[r.get("impl"), torch_label(r) if r.get("impl") == "torch" else r.get("type", "f32"),
                      r.get("threads", ""), r["mode"], fmt(r["ms"] / 1e3, "%.2f"), fmt(b and b / 1e3, "%.2f"),
                      fmt(b and r["ms"] / b, "x%.2f"), fmt(r.get("peak_rss_mb"), "%.0f")] for r, b in pairs])


def generic_md(ours, theirs):
    cols = [k for k in (ours[0].keys() if ours else []) if k not in MEASURED and k != "bench"]
    out = []
    for r in ours:
        t = fastest([x for x in theirs if key(x) == key(r)])
        tm = t["ms"] if t else None
        out.append([r.get(c, "") for c in cols] + [
            r.get("type", "f32"), "%.3f" % r["ms"], fmt(tm, "%.3f"), torch_label(t) if t else "-",
            fmt(tm and r["ms"] > 0 and tm / r["ms"], "%.2fx"), r.get("peak_rss_mb", "-"),
            t.get("peak_rss_mb", "-") if t else "-"])
    return md_table(cols + ["type", "multiact ms", "torch ms", "torch config", "speed-up", "multiact MiB", "torch MiB"],
                    out)


def gemm_md(ours, theirs, peaks, only_m=None):
    """bench_gemm's rows with their GMAC/s and share of the probe's peak for the
    type's compute at the row's thread count (q8_0: int8 VNNI, f16/bf16: the
    bf16 dot only in compute mode bf16, else f32 FMA); only_m keeps one M."""
    rows = []
    for r in ours:
        if only_m is not None and r.get("M") != only_m:
            continue
        t = fastest([x for x in theirs if key(x) == key(r)])
        tm = t["ms"] if t else None
        gmacs = r.get("gflops", 0.0) / 2.0
        comp = "bf16" if r.get("compute") == "bf16" else COMPUTE_OF.get(r.get("type", "f32"), "f32")
        if comp == "bf16" and r.get("compute") != "bf16":
            comp = "f32"  # the f16/bf16 files' default linear widens to f32 (kernels.md)
        pk = peaks.get((comp, r.get("threads")))
        rows.append([r.get("M"), r.get("K"), r.get("N"), r.get("threads"), r.get("type", "f32"), r.get("note", ""),
                     "%.3f" % r["ms"], "%.0f" % gmacs, fmt(pk and 100.0 * gmacs / pk, "%.0f %%"),
                     fmt(tm, "%.3f"), torch_label(t) if t else "-", fmt(tm and r["ms"] > 0 and tm / r["ms"], "%.2fx")])
    return md_table(["M", "K", "N", "threads", "type", "note", "multiact ms", "GMAC/s", "% of peak", "torch ms",
                     "torch config", "speed-up"], rows)


# ---------------------------------------------------------------- running

def run(cmd, env):
    """Runs cmd and returns its JSON rows (each program reports its own peak RSS)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, env=env, text=True)
    out, _ = proc.communicate()
    rows = []
    for line in out.splitlines():
        line = line.strip()
        if line.startswith("{"):
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                print("bench: unparsable line from %s: %s" % (cmd[0], line), file=sys.stderr)
    if proc.returncode != 0:
        print("bench: %s exited with %d" % (" ".join(cmd), proc.returncode), file=sys.stderr)
    return rows


def bench_names(here, only, skip):
    names = sorted(f[len("bench_"):-len(".cpp")] for f in os.listdir(here)
                   if f.startswith("bench_") and f.endswith(".cpp"))
    names.sort(key=lambda n: n != "peak")  # the probe first: the floors need it
    if only:
        want = [n for n in only.split(",") if n]
        unknown = [n for n in want if n not in names]
        if unknown:
            raise SystemExit("bench: unknown bench %s (have %s)" % (",".join(unknown), ",".join(names)))
        names = [n for n in names if n in want]
    return [n for n in names if n not in skip.split(",")]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--only", default=os.environ.get("BENCH_ONLY", ""),
                    help="comma-separated bench names (peak, gemm, bert, eval, generate, guided)")
    ap.add_argument("--skip", default=os.environ.get("BENCH_SKIP", ""), help="comma-separated bench names to leave out")
    ap.add_argument("--json", default=None, help="write all rows here (default BUILD/bench/results.json)")
    ap.add_argument("--table", default=None, help="markdown for the README (default BUILD/bench/README_table.md)")
    args = ap.parse_args()

    here = os.path.dirname(os.path.abspath(__file__))
    names = bench_names(here, args.only, args.skip)
    torch_env = dict(os.environ)
    torch_env.pop("OPENBLAS_CORETYPE", None)
    torch_env.pop("OPENBLAS_L2_SIZE", None)
    env = dict(os.environ)
    env.setdefault("MULTIACT_FIXTURES", os.path.join(args.build, "fixtures"))
    torch_env.setdefault("MULTIACT_FIXTURES", env["MULTIACT_FIXTURES"])
    try:
        hp = read_hparams(env["MULTIACT_FIXTURES"])
    except (OSError, KeyError, ValueError) as e:
        print("bench: no model dims (%s): floors left out" % e, file=sys.stderr)
        hp = None

    if "generate" in names or "guided" in names:
        models = os.path.join(args.build, "bench", "models")
        try:
            text_twins(env["MULTIACT_FIXTURES"], models)
            env["MULTIACT_BENCH_MODELS"] = models
        except (OSError, KeyError, ValueError) as e:
            print("bench: no bf16/f16 twins with a text encoder (%s)" % e, file=sys.stderr)

    t_start = time.time()
    all_rows, md = [], []
    peaks = {}
    for name in names:
        t0 = time.time()
        exe = os.path.join(args.build, "bench", "bench_" + name)
        ours = run([exe], env) if os.path.exists(exe) else []
        if name == "generate" and ours:
            # compute mode bf16 (multiact_model_params.compute) of the f32/bf16/f16 files, 120 frames
            ours += run([exe], dict(env, MULTIACT_BENCH_COMPUTE="bf16", MULTIACT_BENCH_FRAMES="120"))
        script = os.path.join(here, "torch_" + name + ".py")
        theirs = run(["/usr/bin/python3", script], torch_env) if os.path.exists(script) else []
        all_rows += ours + theirs
        ours = [r for r in ours if r.get("impl") == "multiact"]
        print("\n## %s  (%.0f s)" % (name, time.time() - t0), flush=True)
        if name == "peak":
            peaks = peaks_from_rows(ours)
            text = "Peak probe (bench_peak: a register-only loop per instruction, all threads at once)\n\n" + peak_md(ours)
        elif name == "generate":
            gen = generation_table(ours, theirs, peaks, hp)
            head = "50-step CFG sample, full-size MDM + DistilBERT"
            if hp:
                toks = ours[0].get("text_tokens", DEFAULT_TEXT_TOKENS) if ours else DEFAULT_TEXT_TOKENS
                head += "; work per sample (GMAC, multiact / as PyTorch computes it): " + ", ".join(
                    "%d frames %.1f / %.1f" % (T, sample_macs(hp, T, toks) / 1e9, sample_macs(hp, T, toks, True) / 1e9)
                    for T in sorted({g["frames"] for g in gen}))
            text = head + "\n\n" + generation_md(gen)
            text += "\n\nPyTorch configurations (max abs error of the 50-step sample vs the f32 sequential run, same seed)\n\n"
            text += torch_generation_md(torch_generation_table(theirs, peaks, hp))
        elif name == "gemm":
            text = gemm_md(ours, theirs, peaks)
        else:
            text = generic_md(ours, theirs)
        pairs = mode_ratios(ours + theirs)
        if pairs:
            text += "\n\nGuided ÷ backbone, same implementation, configuration and run\n\n" + modes_md(pairs)
        print(text, flush=True)
        if name in ("peak", "generate", "guided"):
            md.append("### %s\n\n%s\n" % (name, text))
        if name == "gemm" and ours:
            md.append("### gemm, M = 240 (both CFG branches of 120 frames)\n\n%s\n" % gemm_md(ours, theirs, peaks, 240))
        write_outputs(args, all_rows, md)  # after every bench: an interrupted run keeps what it measured
    print("\nbench: %d programs in %.0f s" % (len(names), time.time() - t_start))
    print("rows written to %s, README tables to %s" % write_outputs(args, all_rows, md))


def write_outputs(args, rows, md):
    out = args.json or os.path.join(args.build, "bench", "results.json")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as f:
        json.dump(rows, f, indent=1)
    table = args.table or os.path.join(args.build, "bench", "README_table.md")
    with open(table, "w") as f:
        f.write("\n".join(md))
    return out, table


if __name__ == "__main__":
    main()
