"""The demo world's ground-truth benchmark (issue 8), run by `make bench-quality`.

The prompts are the 16 held-out composite pairs (dataset.held_out_pairs: never together in
training) as "a person <locomotion> while <upper-body action>", and one prompt per single
primitive. Each runs with 8 seeds through the C++ CLI in five modes:
  backbone      MDM + CFG 2.5
  fixed         MultiAct with one θ for every prompt: the calibration's "fixed best θ"
                (candidate index, ℓ, t̂), the paper's φ (η 0.02, r 18)
  multiact-ad   ParamGate θ, token by action-detail (one seeded candidate)
  multiact-tts  ParamGate θ, test-time scaling over the candidate tokens (lowest dual MM-dist)
  aande         Attend-and-Excite* on the same token as fixed
  stmc          STMC (docs/timeline.md): a composite as a two-track timeline over the whole clip,
                legs: "a person <locomotion>", the arm(s) of the action: "a person <action>";
                a single prompt is one interval (then the same motion as backbone)
Per (prompt, mode) it reports: the rate at which every part of the prompt is detected and the
parts co-occur in time (world/detect.py, validated separately), the per-part rates, the dual
MM-dist, R-precision (pools of 32 captions), the foot-skating ratio and jitter. The same numbers
for generator clips of the same prompts give the ceiling. `--sweep` adds the diagnostics that show
why guidance helps or not: the attention on the guided token, and sweeps over layer and η.

    /usr/bin/python3 world/bench_quality.py --cli build/multiact --out build/world/bench_quality
"""
import argparse
import hashlib
import json
import math
import os
import re
import subprocess
import sys
import time

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "test", "ref"))
import captions as C  # noqa: E402
import compose  # noqa: E402
import dataset  # noqa: E402
import detect as D  # noqa: E402
import features  # noqa: E402
import primitives as P  # noqa: E402
from t2m_ref import Evaluator  # noqa: E402
from weights_converter.mact import read_mact  # noqa: E402

FPS = 20
SIDE = 1  # one-handed actions of the benchmark prompts use the right hand
MODES = ["backbone", "fixed", "multiact-ad", "multiact-tts", "aande", "stmc"]


# ---- prompts ---------------------------------------------------------------------------------
def _loco_text(lo):
    key = {"jog": "jog", "hop": "hop"}.get(lo, lo)
    pres, ger = C.LOCO[key][0]
    return C._fill(pres, None, "his", SIDE, False), C._fill(ger, None, "his", SIDE, False)


def _upper_text(up):
    pres, ger = C.UPPER[up][0]
    return C._fill(pres, None, "his", SIDE, False), C._fill(ger, None, "his", SIDE, False)


def _second_phrasing(lo, up):
    """Another subject ("a woman"), the grammar's second template of each part (a synonym), and the
    left hand; a one-handed action takes its first later template that names the hand."""
    key = {"jog": "jog", "hop": "hop"}.get(lo, lo)
    lt = C.LOCO[key][1 if len(C.LOCO[key]) > 1 else 0][0]
    ups = C.UPPER[up]
    ut = ups[1 if len(ups) > 1 else 0]
    if up in P.ONE_HANDED:
        ut = next((t for t in ups[1:] if "{side}" in t[0]), ups[0])
    return "a woman %s while %s" % (C._fill(lt, None, "her", 0, False), C._fill(ut[1], None, "her", 0, False))


def prompts(phrasings=2):
    """[(prompt, spec, kind)] kind 'composite' (held out), 'composite2' (the same pairs in a second
    phrasing, issue 15) or 'single'."""
    out = []
    for lo, up in dataset.held_out_pairs(8):
        out.append(("a person %s while %s" % (_loco_text(lo)[0], _upper_text(up)[1]),
                    dict(loco=lo, upper=up, side=SIDE, style=None), "composite"))
    if phrasings > 1:
        for lo, up in dataset.held_out_pairs(8):
            out.append((_second_phrasing(lo, up), dict(loco=lo, upper=up, side=0, style=None), "composite2"))
    for lo in P.LOCOMOTION:
        if lo != "stand":
            out.append(("a person %s" % _loco_text(lo)[0], dict(loco=lo, upper=None, side=SIDE, style=None), "single"))
    for up in P.UPPER:
        out.append(("a person %s" % _upper_text(up)[0], dict(loco="stand", upper=up, side=SIDE, style=None), "single"))
    return out


def required(spec):
    """detector keys the prompt asks for; a standing upper-body prompt does not name 'stand'."""
    keys = []
    if spec["loco"] != "stand" or not spec["upper"]:
        keys.append(spec["loco"])
    up = spec["upper"]
    if up:
        keys.append("%s:%d" % (up, spec["side"]) if up in P.ONE_HANDED else up)
    return keys


# ---- generation through the CLI ------------------------------------------------------------
class Runner:
    def __init__(self, a):
        self.a = a
        self.cache = a.cache or os.path.join(a.out, "runs")
        self._cand = {}

    def _tokens(self, prompt):
        """[(position, word)] of the action-detail candidates, from `multiact tokens`."""
        if prompt in self._cand:
            return self._cand[prompt]
        out = subprocess.run([self.a.cli, "tokens", "--model", self.a.model, prompt], check=True,
                             capture_output=True, text=True).stdout
        line = [x for x in out.splitlines() if x.startswith("action-detail candidates")][0]
        self._cand[prompt] = [(int(p), w) for w, p in re.findall(r"(\S+)\(pos (\d+),", line)]
        return self._cand[prompt]

    def mode_args(self, mode, prompt, fixed):
        a = self.a
        if mode == "backbone":
            return []
        cand = self._tokens(prompt)
        tok = cand[min(fixed["candidate"], len(cand) - 1)][0] if cand else 1
        if mode == "fixed":
            return ["--mode", "fixed", "--token", str(tok), "--layer", str(fixed["layer"]),
                    "--tstop", str(fixed["tstop"]), "--eta", str(fixed.get("eta", a.eta))] + (
                        ["--step-rule", a.step_rule] if a.step_rule != "raw" else [])
        if mode == "aande":
            return ["--mode", "aande", "--token", str(tok)]
        tm = "tts" if mode == "multiact-tts" else "action-detail"
        return ["--mode", "multiact", "--paramgate", a.paramgate, "--evaluator", a.evaluator, "--token-mode", tm]

    def timeline_args(self, spec):
        """STMC: --at intervals of the whole clip for a prompt's spec (legs: the locomotion, the
        action's arm(s): the upper-body action)."""
        sec = "0:%g " % (self.a.frames / float(FPS))
        at = []
        if spec["loco"] != "stand" or not spec["upper"]:
            at += ["--at", sec + "a person %s # legs" % _loco_text(spec["loco"])[0]]
        if spec["upper"]:
            arms = "right arm" if spec["upper"] in P.ONE_HANDED else "left arm # right arm"
            at += ["--at", sec + "a person %s # %s" % (_upper_text(spec["upper"])[0], arms)]
        return ["--mode", "stmc"] + at

    def run(self, mode, prompt, extra):
        """features [seeds, frames, 263] of one (mode, prompt), cached under OUT/runs by its command."""
        a = self.a
        cmd = ["generate", "--model", a.model, "--samples", str(a.seeds), "--seed", str(a.seed), "--frames",
               str(a.frames), "--threads", str(a.threads), "--no-render"] + extra
        timeline = "--at" in extra  # stmc: the length and texts come from the intervals
        if timeline:
            cmd.remove("--frames")
            cmd.remove(str(a.frames))
        stamps = [os.path.getmtime(a.model), os.path.getmtime(a.cli)]
        if "--paramgate" in extra:
            stamps += [os.path.getmtime(a.paramgate), os.path.getmtime(a.evaluator)]
        key = hashlib.sha1(json.dumps([cmd, prompt] + stamps).encode()).hexdigest()[:16]
        d = os.path.join(self.cache, key)
        f = os.path.join(d, "features.npy")
        if not os.path.exists(f):
            tmp = d + ".tmp"
            r = subprocess.run([a.cli] + cmd + ["--out", tmp] + ([] if timeline else [prompt]), capture_output=True,
                               text=True)
            if r.returncode != 0:
                raise RuntimeError("multiact %s failed: %s" % (" ".join(cmd), r.stderr.strip()))
            with open(os.path.join(tmp, "stdout.txt"), "w") as g:
                g.write(r.stdout)
            os.replace(tmp, d)
        with open(os.path.join(d, "stdout.txt")) as g:
            log = g.read()
        return np.load(f), log


# ---- metrics ---------------------------------------------------------------------------------
def _dilate(m, r):
    out = m.copy()
    for s in range(1, r + 1):
        out[s:] |= m[:-s]
        out[:-s] |= m[s:]
    return out


def judge(J, keys, co_frames=10, slack=5):
    """(every part present and co-occurring, {key: present}). Co-occurrence: at least co_frames
    frames where every part's mask (widened by `slack` frames each side) holds at once."""
    r = D.detect(J, fps=FPS)
    per = {k: bool(r[k][0]) for k in keys}
    ok = all(per.values())
    if ok and len(keys) > 1:
        both = np.ones(len(J), bool)
        for k in keys:
            both &= _dilate(np.asarray(r[k][1], bool), slack)
        ok = int(both.sum()) >= co_frames
    return ok, per


def foot_skate(J, h=0.05, v=0.025):
    """share of frames where a foot (ankle or toe) is within h of the clip's floor and moves more
    than v per frame horizontally (the skating ratio of GMD / OmniControl at 20 fps)."""
    feet = J[:, [7, 8, 10, 11]]
    floor = feet[..., 1].min()
    low = feet[1:, :, 1] - floor < h
    step = np.linalg.norm(np.diff(feet[..., [0, 2]], axis=0), axis=-1)
    return float(((step > v) & low).any(1).mean())


def jitter(J):
    """mean norm of the joints' third time derivative, m/s^3."""
    return float(np.linalg.norm(np.diff(J, 3, axis=0), axis=-1).mean() * FPS ** 3)


split_prompt = C.split_prompt


class Scorer:
    """T2M evaluator (test/ref/t2m_ref.py on the container's weights): text and motion embeddings."""

    def __init__(self, path):
        meta, tensors, _ = read_mact(path)
        self.ev = Evaluator(meta, tensors)
        self._cache = {}

    def text(self, texts):
        out = []
        for t in texts:
            if t not in self._cache:
                wv, oh, n, _, _ = self.ev.text_input(C.pos_tokens(t))
                emb, _ = self.ev.embeddings(wv[None], oh[None], [n], np.zeros((1, 196, 263)), [4])
                self._cache[t] = emb[0]
            out.append(self._cache[t])
        return np.stack(out)

    def motion(self, feats):
        ms, ls = zip(*[self.ev.motion_input(f) for f in feats])
        wv, oh, n, _, _ = self.ev.text_input(["unk/OTHER"])
        k = len(ms)
        _, emb = self.ev.embeddings(np.repeat(wv[None], k, 0), np.repeat(oh[None], k, 0), [n] * k,
                                    np.stack(ms), list(ls))
        return emb

    def err(self, prompt, memb):
        """dual MM-dist of each motion (docs/method.md §3), or the whole prompt's MM-dist."""
        sp = split_prompt(prompt)
        parts = list(sp) if sp else [prompt]
        d = np.stack([np.linalg.norm(memb - self.text([t])[0], axis=1) for t in parts])
        return np.sqrt((d ** 2).sum(0))


def r_precision(memb, own, prompt_texts, temb, rng, pool=32):
    """top-1/2/3 rate of each motion's own prompt among `pool` prompts (31 others drawn at random)."""
    hits = np.zeros(3)
    for m, i in zip(memb, own):
        others = rng.choice([j for j in range(len(prompt_texts)) if j != i], pool - 1, replace=False)
        cand = np.concatenate([[i], others])
        d = np.linalg.norm(temb[cand] - m, axis=1)
        rank = int((d < d[0]).sum())
        hits += [rank < 1, rank < 2, rank < 3]
    return hits / len(own)


# ---- the benchmark ---------------------------------------------------------------------------
def fixed_theta(a):
    """the fixed mode's θ: the calibration report's "fixed best θ" row (world/build_demo.sh keeps
    the report next to the rules file); its first line names φ's η when it is not the paper's."""
    text = ""
    if os.path.exists(a.calib_report):
        with open(a.calib_report) as f:
            text = f.read()
    if a.eta is None:
        m = re.search(r"φ: η = ([0-9.eE+-]+)", text)
        a.eta = float(m.group(1)) if m else 0.02
    if a.step_rule is None:
        m = re.search(r"φ: .*step rule (raw|normalized)", text)
        a.step_rule = m.group(1) if m else "raw"
    if a.fixed:
        c, l, t = (int(x) for x in a.fixed.split(","))
        return {"candidate": c, "layer": l, "tstop": t}
    m = re.search(r"fixed best θ.*candidate (\d+), ℓ (\d+), t̂ (\d+)", text)
    if not m:
        raise RuntimeError("no 'fixed best θ' row in %s (give --fixed)" % a.calib_report)
    return {"candidate": int(m.group(1)), "layer": int(m.group(2)), "tstop": int(m.group(3))}


def real_clips(specs, n, frames, seed):
    """generator clips of the prompts' specs (the ceiling), as recovered joints + features."""
    rng = np.random.default_rng(seed)
    J, F = [], []
    for s in specs:
        for _ in range(n):
            j, _, _ = compose.synthesize(s, rng, frames)
            f, _ = features.process(j)
            F.append(f.astype(np.float32))
            J.append(features.recover_from_ric(f))
    return J, F


def summarize(rows, kinds):
    keys = ["all", "part_loco", "part_upper", "err", "r1", "r3", "skate", "jitter"]
    out = {}
    for kind in kinds:
        sel = [r for r in rows if r["kind"] in _kinds(kind)]
        out[kind] = {k: float(np.mean([r[k] for r in sel if r.get(k) is not None]))
                     if any(r.get(k) is not None for r in sel) else None for k in keys}
    return out


KINDS = ["composite", "composite2", "composites", "single"]


def evaluate(name, feats_per_prompt, plist, scorer, rng):
    """rows per prompt for one mode: detection, err, R-precision (pools drawn from every benchmark
    prompt), skate, jitter."""
    texts = [p for p, _, _ in prompts()]
    temb = scorer.text(texts)
    rows = []
    for (p, spec, kind), F in zip(plist, feats_per_prompt):
        keys = required(spec)
        J = [features.recover_from_ric(f) for f in F]
        ok, per = zip(*[judge(j, keys) for j in J])
        memb = scorer.motion(F)
        r = r_precision(memb, [texts.index(p)] * len(F), texts, temb, rng)
        lo_keys = [k for k in keys if k.split(":")[0] in P.LOCOMOTION]
        up_keys = [k for k in keys if k not in lo_keys]
        rows.append({
            "mode": name, "prompt": p, "kind": kind, "keys": keys,
            "all": float(np.mean(ok)), "ok": [bool(x) for x in ok],
            "part_loco": float(np.mean([x[lo_keys[0]] for x in per])) if lo_keys else None,
            "part_upper": float(np.mean([x[up_keys[0]] for x in per])) if up_keys else None,
            "err": float(scorer.err(p, memb).mean()), "r1": float(r[0]), "r3": float(r[2]),
            "skate": float(np.mean([foot_skate(j) for j in J])), "jitter": float(np.mean([jitter(j) for j in J])),
        })
    return rows


# ---- sequential timelines (STMC, docs/timeline.md) ----------------------------------------------
SEQ_LOCO = ["walk_fwd", "walk_bwd", "side_left", "side_right", "jog", "hop", "jump", "turn_around", "crouch"]
SEQ_SECONDS = 5  # three intervals: a 15 s timeline


def sequences(n, seed=7):
    """n timelines of three different training locomotions in a row."""
    rng = np.random.default_rng(seed)
    return [[SEQ_LOCO[i] for i in rng.choice(len(SEQ_LOCO), 3, replace=False)] for _ in range(n)]


def _speed(J):
    """per frame, the fastest joint's speed (m/s) between frame f and f + 1."""
    return np.linalg.norm(np.diff(J, axis=0), axis=-1).max(1) * FPS


def sequential(a, runner, n=8):
    """Each interval's action detected in its window, and no jump at the transitions: the fastest
    joint's speed within 0.25 s of a cut at most twice the 99th percentile of generator clips'."""
    T = SEQ_SECONDS * FPS
    rng = np.random.default_rng(99)
    ref = []
    for lo in SEQ_LOCO:
        for _ in range(4):
            j, _, _ = compose.synthesize(dict(loco=lo, upper=None, side=SIDE, style=None), rng, T)
            ref.append(_speed(j))
    limit = 2.0 * float(np.percentile(np.concatenate(ref), 99))
    rows = []
    for seq in sequences(n):
        at = []
        for k, lo in enumerate(seq):
            at += ["--at", "%d:%d a person %s # legs" % (k * SEQ_SECONDS, (k + 1) * SEQ_SECONDS, _loco_text(lo)[0])]
        F, _ = runner.run("stmc", " / ".join(seq), ["--mode", "stmc"] + at)
        for f in F:
            J = features.recover_from_ric(f)
            present = [bool(D.detect(J[k * T:(k + 1) * T], fps=FPS)[required(dict(loco=lo, upper=None))[0]][0])
                       for k, lo in enumerate(seq)]
            sp = _speed(J)
            peaks = [float(sp[max(0, x - 5):x + 5].max()) for x in (T, 2 * T)]
            rows.append({"seq": seq, "present": present, "peaks": peaks})
    res = {"limit_m_s": limit, "timelines": n, "samples": len(rows),
           "every_interval": float(np.mean([all(r["present"]) for r in rows])),
           "intervals": float(np.mean([p for r in rows for p in r["present"]])),
           "smooth_transitions": float(np.mean([p <= limit for r in rows for p in r["peaks"]])),
           "peak_m_s_median": float(np.median([p for r in rows for p in r["peaks"]])), "rows": rows}
    return res


def check_against_cli(a, scorer, prompt, F):
    """the library's own `multiact eval` must give the same dual MM-dist as this script."""
    path = os.path.join(a.out, "check_features.npy")
    np.save(path, F)
    out = subprocess.run([a.cli, "eval", "--evaluator", a.evaluator, "--features", path, "--prompt", prompt],
                         check=True, capture_output=True, text=True).stdout
    cli = np.array([float(x) for x in re.findall(r"dual MM-dist ([0-9.]+)", out)])
    py = scorer.err(prompt, scorer.motion(list(F)))
    diff = float(np.abs(cli - py).max())
    if not diff < 1e-3 * max(1.0, float(np.abs(py).max())):
        raise RuntimeError("multiact eval and the Python evaluator disagree by %g on %r" % (diff, prompt))
    return diff


def chosen_theta(log):
    m = re.search(r"result\s+θ = \(token (\d+) \"([^\"]*)\", layer (\d+), t̂ (\d+)\)", log)
    return (m.group(2), int(m.group(3)), int(m.group(4))) if m else None


def fmt(x, pct=False):
    if x is None:
        return "–"
    return ("%.2f" % x) if pct else ("%.2f" % x if abs(x) < 100 else "%.0f" % x)


def sign_test(win, loss):
    """Two-sided exact sign test (binomial, p = 1/2) on the discordant pairs."""
    n, k = win + loss, min(win, loss)
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def _kinds(kind):
    return ("composite", "composite2") if kind == "composites" else (kind,)


def paired(rows, name, kind, base="backbone"):
    """samples (same prompt, same seed) where `name` has every part and `base` not, the reverse, and
    the sign test's p; kind "composites" pools both phrasings."""
    a = {r["prompt"]: r["ok"] for r in rows if r["mode"] == name and r["kind"] in _kinds(kind)}
    b = {r["prompt"]: r["ok"] for r in rows if r["mode"] == base and r["kind"] in _kinds(kind)}
    if name == base or not b or not a:
        return None
    win = sum(x and not y for p in a for x, y in zip(a[p], b[p]))
    loss = sum(y and not x for p in a for x, y in zip(a[p], b[p]))
    return win, loss, sign_test(win, loss)


def table(summary, order, kind, rows):
    lines = ["| %s | every part + co-occur | won / lost vs backbone (sign test p) | locomotion part | upper-body part | dual MM-dist |"
             " R-prec top-1 / top-3 | skating ratio | jitter (m/s³) |" % kind,
             "|---|---|---|---|---|---|---|---|---|"]
    for name in order:
        s = summary[name][kind]
        pw = paired(rows, name, kind) if not name.startswith("generator") else None
        lines.append("| %s | %s | %s | %s | %s | %s | %s / %s | %s | %s |" % (
            name, fmt(s["all"], 1), "%d / %d (%.3g)" % pw if pw else "–", fmt(s["part_loco"], 1), fmt(s["part_upper"], 1),
            fmt(s["err"]), fmt(s["r1"], 1), fmt(s["r3"], 1), fmt(s["skate"], 1), fmt(s["jitter"])))
    return "\n".join(lines)


def sweeps(a, runner, plist, scorer, fixed, rng):
    """why guidance helps or not: layer and η sweeps of fixed θ on the composites (4 seeds),
    and the guided token's attention at the first guided step with and without guidance."""
    comp = [x for x in plist if x[2] == "composite"]
    out = {"layer": [], "eta": [], "attention": []}
    saved = a.seeds
    a.seeds = 4
    try:
        for lay in range(a.layers):
            f = dict(fixed, layer=lay, eta=a.eta)
            F = [runner.run("fixed", p, runner.mode_args("fixed", p, f))[0] for p, _, _ in comp]
            s = summarize(evaluate("ℓ=%d" % lay, F, comp, scorer, rng), ["composite"])["composite"]
            out["layer"].append(dict(layer=lay, **s))
        for eta in a.etas:
            f = dict(fixed, eta=eta)
            F = [runner.run("fixed", p, runner.mode_args("fixed", p, f))[0] for p, _, _ in comp]
            s = summarize(evaluate("η=%g" % eta, F, comp, scorer, rng), ["composite"])["composite"]
            out["eta"].append(dict(eta=eta, **s))
    finally:
        a.seeds = saved
    # attention of layer ℓ on the guided token at step 49 (the first guided step), backbone vs fixed θ
    # at each η of the sweep: does the guidance move the attention it optimizes?
    p = comp[0][0]
    steps = [49, 48, 40, 25, 0]
    tok = int(runner.mode_args("fixed", p, fixed)[3])
    runs = [("backbone", [])] + [("fixed η=%g" % e, runner.mode_args("fixed", p, dict(fixed, eta=e))) for e in a.etas]
    for name, extra in runs:
        d = os.path.join(a.out, "attention", name.replace(" ", "_").replace("=", ""))
        os.makedirs(d, exist_ok=True)
        subprocess.run([a.cli, "generate", "--model", a.model, "--samples", "1", "--seed", str(a.seed), "--frames",
                        str(a.frames), "--threads", str(a.threads), "--out", os.path.join(d, "gen"),
                        "--attention-out", d, "--attention-layer", str(fixed["layer"]),
                        "--attention-steps", ",".join(map(str, steps))] + extra + [p],
                       check=True, capture_output=True)
        A = np.load(os.path.join(d, "attention_s00.npy"))
        out["attention"].append({"mode": name, "prompt": p, "token": tok, "layer": fixed["layer"], "steps": steps,
                                 "mean_attention_on_token": [float(x) for x in A[:, :, tok].mean(1)],
                                 "loss_atn": [float(x) for x in ((1 - A[:, :, tok]) ** 2).mean(1)],
                                 "max_token_share": [float(x) for x in A.mean(1).max(1)],
                                 "heatmap": os.path.relpath(os.path.join(d, "attention_s00.png"), ROOT)})
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", default=os.path.join(ROOT, "build", "multiact"))
    ap.add_argument("--model", default=os.path.join(ROOT, "models", "demo.mact"))
    ap.add_argument("--evaluator", default=os.path.join(ROOT, "models", "eval.mact"))
    ap.add_argument("--paramgate", default=os.path.join(ROOT, "models", "paramgate.mact"))
    ap.add_argument("--fixed", default=None, help="candidate,layer,tstop (default: the calibration report's fixed best θ)")
    ap.add_argument("--calib-report", default=os.path.join(ROOT, "models", "calib_report.txt"))
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "world", "bench_quality"))
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--seed", type=int, default=10)
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--eta", type=float, default=None,
                    help="φ's η of the fixed mode (default: the calibration report's, else 0.02; the multiact modes take the rules file's)")
    ap.add_argument("--step-rule", default=None, choices=["raw", "normalized"],
                    help="φ's step rule of the fixed mode (default: the calibration report's, else raw)")
    ap.add_argument("--cache", default=None, help="folder of cached runs (default OUT/runs)")
    ap.add_argument("--sweep", action="store_true", help="add the layer / η sweeps and attention diagnostics")
    ap.add_argument("--sequential", action="store_true",
                    help="add STMC's sequential benchmark: 15 s timelines of three training locomotions")
    ap.add_argument("--phrasings", type=int, default=2, choices=[1, 2],
                    help="2: also each held-out pair in a second phrasing (issue 15)")
    ap.add_argument("--layers", type=int, default=8)
    ap.add_argument("--etas", default="0.02,0.2,2,20,200", help="η values of the sweep, or 'calibrated' for the fixed η only")
    a = ap.parse_args()
    torch.set_num_threads(1)
    os.makedirs(a.out, exist_ok=True)
    t0 = time.time()
    plist = prompts(a.phrasings)
    fixed = fixed_theta(a)
    a.etas = [a.eta] if a.etas == "calibrated" else [float(x) for x in a.etas.split(",")]
    runner = Runner(a)
    scorer = Scorer(a.evaluator)
    modes = a.modes.split(",")
    res = {"config": {"seeds": a.seeds, "first_seed": a.seed, "frames": a.frames, "model": os.path.relpath(a.model, ROOT),
                      "evaluator": os.path.relpath(a.evaluator, ROOT), "fixed_theta": fixed, "fixed_eta": a.eta,
                      "fixed_step_rule": a.step_rule,
                      "paramgate": os.path.relpath(a.paramgate, ROOT),
                      "prompts": [p for p, _, _ in plist]}, "rows": [], "thetas": {}}
    summary = {}
    Jr, Fr = real_clips([s for _, s, _ in plist], a.seeds, a.frames, seed=4242)
    n = a.seeds
    rng = np.random.default_rng(0)
    rows = evaluate("generator clips", [Fr[i * n:(i + 1) * n] for i in range(len(plist))], plist, scorer, rng)
    res["rows"] += rows
    summary["generator clips (ceiling)"] = summarize(rows, KINDS)
    for mode in modes:
        tm = time.time()
        F, th = [], []
        for p, spec, _ in plist:
            extra = runner.timeline_args(spec) if mode == "stmc" else runner.mode_args(mode, p, fixed)
            f, log = runner.run(mode, p, extra)
            F.append(f)
            th.append(chosen_theta(log))
        if mode == "backbone":
            res["cli_vs_python_err_max_abs"] = check_against_cli(a, scorer, plist[0][0], F[0])
        rng = np.random.default_rng(0)
        rows = evaluate(mode, F, plist, scorer, rng)
        res["rows"] += rows
        res["thetas"][mode] = th
        summary[mode] = summarize(rows, KINDS)
        pw = paired(res["rows"], mode, "composites")
        print("%-13s composites: every part %.3f  err %.3f%s   singles: every part %.3f   (%.0f s)" % (
            mode, summary[mode]["composites"]["all"], summary[mode]["composites"]["err"],
            "  won %d lost %d p %.3g" % pw if pw else "", summary[mode]["single"]["all"], time.time() - tm), flush=True)
    res["summary"] = summary
    if a.sequential:
        res["sequential"] = sequential(a, runner)
    if a.sweep:
        res["sweeps"] = sweeps(a, runner, plist, scorer, fixed, np.random.default_rng(0))
    res["seconds"] = time.time() - t0
    order = ["generator clips (ceiling)"] + modes
    md = ["Held-out composite prompts (%d prompts × %d seeds, %d frames):" % (
        sum(k == "composite" for _, _, k in plist), a.seeds, a.frames), "",
          table(summary, order, "composite", res["rows"]), "",
          "(won / lost: samples of the same prompt and seed where the mode shows every part and the backbone "
          "does not, and the reverse; p: two-sided exact sign test on them)", ""]
    if any(k == "composite2" for _, _, k in plist):
        md += ["The same pairs in a second phrasing (another subject, the grammar's second template of each "
               "part, the left hand):", "", table(summary, order, "composite2", res["rows"]), "",
               "Both phrasings pooled (%d prompts × %d seeds):" % (
                   sum(k in ("composite", "composite2") for _, _, k in plist), a.seeds), "",
               table(summary, order, "composites", res["rows"]), ""]
    md += [
          "Single-action prompts (%d prompts × %d seeds):" % (sum(k == "single" for _, _, k in plist), a.seeds), "",
          table(summary, order, "single", res["rows"])]
    md += ["", "Per held-out prompt, every part + co-occur (upper-body part) by mode:", "",
           "| prompt | " + " | ".join(order) + " |", "|---|" + "---|" * len(order)]
    for i, (p, _, k) in enumerate(plist):
        if k not in ("composite", "composite2"):
            continue
        cells = []
        for name in ["generator clips"] + modes:
            r = [x for x in res["rows"] if x["mode"] == name and x["prompt"] == p][0]
            cells.append("%.2f (%.2f)" % (r["all"], r["part_upper"]))
        md.append("| %s | %s |" % (p, " | ".join(cells)))
    if a.sweep:
        sw = res["sweeps"]
        md += ["", "Fixed θ, layer sweep (composites, 4 seeds, t̂ %d, candidate %d, η %g):" % (
            fixed["tstop"], fixed["candidate"], a.eta),
               "", "| ℓ | every part | upper-body part | dual MM-dist |", "|---|---|---|---|"]
        md += ["| %d | %.2f | %.2f | %.2f |" % (r["layer"], r["all"], r["part_upper"], r["err"]) for r in sw["layer"]]
        md += ["", "Fixed θ, η sweep (composites, 4 seeds, ℓ %d):" % fixed["layer"], "",
               "| η | every part | upper-body part | dual MM-dist |", "|---|---|---|---|"]
        md += ["| %g | %.2f | %.2f | %.2f |" % (r["eta"], r["all"], r["part_upper"], r["err"]) for r in sw["eta"]]
        at = sw["attention"]
        md += ["", "Attention of layer %d on the guided token %d of \"%s\" (seed %d), mean over frames, and the "
               "guidance loss L_atn = mean (1 − A)², after the step's guidance:" % (
                   fixed["layer"], at[0]["token"], at[0]["prompt"], a.seed), "",
               "| run | " + " | ".join("A at t=%d" % t for t in at[0]["steps"]) + " | L_atn at t=%d | heatmaps |" % at[0]["steps"][0],
               "|---|" + "---|" * (len(at[0]["steps"]) + 2)]
        for r in at:
            md.append("| %s | %s | %.4f | `%s` |" % (r["mode"], " | ".join("%.4f" % x for x in r["mean_attention_on_token"]),
                                                   r["loss_atn"][0], r["heatmap"]))
    if a.sequential:
        sq = res["sequential"]
        md += ["", "STMC, sequential timelines (%d timelines of three %d s locomotions × %d seeds, 15 s each):" % (
            sq["timelines"], SEQ_SECONDS, a.seeds), "",
               "| every interval detected in its window | intervals detected | transitions without a jump "
               "(fastest joint ≤ %.2f m/s = 2 × generator p99) | median peak speed at a transition |" % sq["limit_m_s"],
               "|---|---|---|---|",
               "| %.2f | %.2f | %.2f | %.2f m/s |" % (sq["every_interval"], sq["intervals"], sq["smooth_transitions"],
                                                   sq["peak_m_s_median"])]
    md += ["", "(%.0f s; `make bench-quality`; the dual MM-dist of this script and `multiact eval` agree to %.1e)" % (
        res["seconds"], res.get("cli_vs_python_err_max_abs", float("nan")))]
    text = "\n".join(md)
    print(text)
    with open(os.path.join(a.out, "results.json.tmp"), "w") as f:
        json.dump(res, f, indent=1)
    os.replace(os.path.join(a.out, "results.json.tmp"), os.path.join(a.out, "results.json"))
    with open(os.path.join(a.out, "table.md"), "w") as f:
        f.write(text + "\n")


if __name__ == "__main__":
    main()
