"""Ground-truth primitive detectors of the demo world (issue 8), on joint positions.

    /usr/bin/python3 world/detect.py --validate [--n 2000 --seed 1008 --out build/world/detect_validation.json]

detect(J) measures the physical meaning of each primitive on joints [T,22,3] (metres, Y up,
HumanML3D order, the output of features.recover_from_ric) from smoothed signals, with thresholds
placed between the classes' ranges; it does not use foot-contact flags, exact plants or exact wrist
targets of the generator. truth(spec) gives the keys a generator clip contains; validate() measures
precision and recall per key on fresh generator clips (validation_set), recovered through the
263-d features like the benchmark's generated motions.

Frames of reference
  facing yaw    from the hips and shoulders (as features.py), unwrapped and smoothed;
  root velocity horizontal pelvis velocity rotated into the facing frame (left, forward);
  torso frame   x = left shoulder - right shoulder, y = neck - spine3 (orthogonalised), z = x * y;
                a wrist is expressed relative to its shoulder in that frame with x mirrored to point
                outward: (out, up, fwd);
  floor         a running minimum of the lowest ankle; foot lift = ankle height above it;
  leg length    median hip-knee + knee-ankle, so heights are compared as fractions of the leg.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import compose  # noqa: E402
import dataset  # noqa: E402
import features  # noqa: E402
import primitives as P  # noqa: E402

LOCO_KEYS = list(P.LOCOMOTION)
UPPER_KEYS = []
for _u in P.UPPER:
    UPPER_KEYS.append(_u)
    if _u in P.ONE_HANDED:
        UPPER_KEYS += ["%s:0" % _u, "%s:1" % _u]
STYLE_KEYS = list(P.STYLES)
KEYS = LOCO_KEYS + UPPER_KEYS + STYLE_KEYS

# left/right joint pairs (skeleton.py order) for mirroring
MIRROR = list(range(22))
for _a, _b in ((1, 2), (4, 5), (7, 8), (10, 11), (13, 14), (16, 17), (18, 19), (20, 21)):
    MIRROR[_a], MIRROR[_b] = _b, _a


def _g(a, sigma):
    """Gaussian smoothing along time (mode 'nearest'); sigma in frames."""
    if sigma <= 0:
        return np.asarray(a, dtype=np.float64)
    return features.gaussian_filter1d(np.asarray(a, dtype=np.float64), sigma, axis=0)


def _runs(mask):
    """[(a, b)) half-open index ranges where mask is True."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


def _keep_long(mask, n):
    """mask with runs shorter than n frames removed."""
    out = np.zeros(len(mask), bool)
    for a, b in _runs(mask):
        if b - a >= n:
            out[a:b] = True
    return out


def _close(mask, n):
    """fill gaps shorter than n frames between runs."""
    out = np.asarray(mask, bool).copy()
    r = _runs(out)
    for (a1, b1), (a2, b2) in zip(r[:-1], r[1:]):
        if a2 - b1 < n:
            out[b1:a2] = True
    return out


def _wmax(x, h):
    """running max over a centred window of 2h+1 frames."""
    p = np.concatenate([np.full(h, -np.inf), x, np.full(h, -np.inf)])
    return np.max(np.stack([p[i:i + len(x)] for i in range(2 * h + 1)]), 0)


def _wmin(x, h):
    return -_wmax(-np.asarray(x, dtype=np.float64), h)


def _wpct(x, h, q):
    """running q-th percentile over a centred window of 2h+1 frames (edges repeated)."""
    x = np.asarray(x, dtype=np.float64)
    p = np.concatenate([np.full(h, x[0]), x, np.full(h, x[-1])])
    w = np.stack([p[i:i + len(x)] for i in range(2 * h + 1)])
    return np.percentile(w, q, axis=0)


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def _dominant_freq(x, fps, lo=0.3, hi=4.0):
    """frequency (Hz) of the strongest sinusoid in x (de-meaned), searched on a fine grid."""
    x = np.asarray(x, dtype=np.float64) - np.mean(x)
    if len(x) < 8 or np.std(x) < 1e-6:
        return 0.0
    t = np.arange(len(x)) / fps
    fr = np.linspace(lo, hi, 300)
    e = np.exp(-2j * np.pi * fr[:, None] * t[None])
    p = np.abs(e @ (x * np.hanning(len(x)))) ** 2
    return float(fr[int(np.argmax(p))])


def signals(J, fps=20):
    """The smoothed physical signals the detectors threshold."""
    J = np.asarray(J, dtype=np.float64)
    T = len(J)
    Js = _g(J, 1.0)
    s = {"T": T, "fps": fps}
    across = (Js[:, 2] - Js[:, 1]) + (Js[:, 17] - Js[:, 16])
    f = np.cross(np.array([0.0, 1.0, 0.0]), across)
    yaw = np.unwrap(np.arctan2(f[:, 0], f[:, 2]))
    s["yaw_fine"] = yaw
    yaw = _g(yaw, 2.0)
    s["yaw"] = yaw
    s["omega"] = np.gradient(yaw) * fps if T > 1 else np.zeros(T)
    root = _g(J[:, 0], 2.0)
    v = np.gradient(root, axis=0) * fps if T > 1 else np.zeros((T, 3))
    c, sn = np.cos(yaw), np.sin(yaw)
    vl = v[:, 0] * c - v[:, 2] * sn
    vf = v[:, 0] * sn + v[:, 2] * c
    s["v"] = np.stack([vl, vf], -1)            # per-frame (left, forward), m/s
    s["vw"] = _g(s["v"], 6.0)                  # over about 0.6 s
    s["vy"] = v[:, 1]
    # legs and floor
    leg = np.median(np.linalg.norm(Js[:, [4, 5]] - Js[:, [1, 2]], axis=-1).sum(1) * 0.5 +
                    np.linalg.norm(Js[:, [7, 8]] - Js[:, [4, 5]], axis=-1).sum(1) * 0.5)
    leg = max(float(leg), 0.3)
    s["leg"] = leg
    ank = _g(Js[:, [7, 8], 1], 1.0)
    low = ank.min(1)
    floor = _g(_wpct(low, int(0.75 * fps), 20), 3.0)   # robust to noise: a running 20th percentile
    s["floor"] = floor
    s["lift"] = ank - floor[:, None]                     # [T,2] ankle height above the floor
    s["lift_diff"] = _g(ank[:, 0] - ank[:, 1], 6.0)      # left minus right, slow part
    s["low_lift"] = low - floor                          # both feet above the floor by this much
    s["height"] = (Js[:, 0, 1] - low) / leg              # pelvis over the lower ankle, in legs
    s["root_y"] = Js[:, 0, 1]
    # torso frame
    x = _unit(Js[:, 16] - Js[:, 17])
    y = Js[:, 12] - Js[:, 9]
    y = _unit(y - np.sum(y * x, -1, keepdims=True) * x)
    z = np.cross(x, y)
    R = np.stack([x, y, z], -1)  # columns
    s["R"] = R
    wl = []
    hd = []
    for side, (sh, wr) in enumerate(((16, 20), (17, 21))):
        mir = np.array([1.0 if side == 0 else -1.0, 1.0, 1.0])
        wl.append(np.einsum("tji,tj->ti", R, Js[:, wr] - Js[:, sh]) * mir)
        hd.append(np.einsum("tji,tj->ti", R, Js[:, 15] - Js[:, sh]) * mir)
    s["wrist"] = np.stack(wl, 1)   # [T,2,3] (out, up, fwd) from the shoulder
    s["head"] = np.stack(hd, 1)    # head joint in the same per-side frame
    # posture: torso pitch (forward lean) and shoulder roll
    tr = Js[:, 12] - Js[:, 0]
    fh = np.stack([np.sin(yaw), np.cos(yaw)], -1)
    s["pitch"] = np.arctan2(tr[:, 0] * fh[:, 0] + tr[:, 2] * fh[:, 1], tr[:, 1])
    sl = Js[:, 16] - Js[:, 17]
    s["roll"] = np.arcsin(np.clip(sl[:, 1] / np.maximum(np.linalg.norm(sl, axis=-1), 1e-9), -1, 1))
    return s


# ---------------------------------------------------------------- thresholds
TH = dict(
    move_speed=0.14,        # m/s, windowed root speed of a gait
    fwd_sector=50.0,        # deg: walk forward within +-50 of facing, backward beyond 130
    circle_yaw=0.5,         # rad net heading change over a forward segment
    circle_rate=0.2,        # rad/s mean yaw rate over that segment
    turn_rate=0.35,         # rad/s: a turn segment
    turn_min=0.8,           # rad net turn
    turn_around=2.2,        # rad: beyond this a turn is a turn around
    turn_speed=0.3,         # m/s: a turn stays in place
    jog_speed=1.85,         # m/s: faster than any walk
    jog_lift_frac=0.49,     # fraction of time a foot is off the floor (above 30% of its step height)
    hop_diff=0.13,          # m: one ankle held above the other (slow part)
    jump_lift=0.06,         # m: both feet off the floor
    crouch_drop=0.15,       # legs: pelvis lowered by this fraction of the leg
    crouch_speed=0.12,      # m/s: a crouch stays in place (the slowest sneaky side step is 0.19)
    stand_height=1.069,     # pelvis over ankle / leg of a standing world body
)


def _loco(s, out):
    T, fps = s["T"], s["fps"]
    vw = s["vw"]
    speed = np.linalg.norm(vw, axis=-1)
    ang = np.degrees(np.arctan2(vw[:, 0], vw[:, 1]))
    moving = speed > TH["move_speed"]
    lift = s["lift"]
    # hop: one foot held up (slowly varying ankle difference) while the body bounces
    hop_m = np.abs(s["lift_diff"]) > TH["hop_diff"]
    bounce = _wmax(s["root_y"], fps // 2) - _wmin(s["root_y"], fps // 2) > 0.03
    hop_m = _keep_long(_close(hop_m & bounce, 6), int(0.8 * fps))
    # jump: both feet clearly off the floor together, feet side by side in height
    jl = _g(s["low_lift"], 0.7)
    rise = s["root_y"] - _wpct(s["root_y"], fps, 50)
    jump_f = (jl > TH["jump_lift"]) & (np.abs(lift[:, 0] - lift[:, 1]) < 0.1) & (rise > 0.04) & ~hop_m
    jump_m = np.zeros(T, bool)
    for a, b in _runs(jump_f):
        if b - a >= 3:
            jump_m[max(0, a - 4):b + 4] = True
    # jog: faster than a walk, or a gait whose feet are off the floor most of the time
    peak = np.stack([_wmax(lift[:, i], fps // 2) for i in (0, 1)], -1)
    off = _g(((lift > 0.3 * peak) & (peak > 0.06)).astype(float).mean(1), 8.0)
    s["off"] = off
    jog_m = ((speed > TH["jog_speed"]) | ((off > TH["jog_lift_frac"]) & (peak.min(1) > 0.08))) & ~hop_m & ~jump_m
    jog_m = _keep_long(_close(jog_m, 6), int(0.8 * fps))
    # crouch: pelvis lowered, in place
    drop = TH["stand_height"] - s["height"]
    crouch_m = (_g(drop, 2.0) > TH["crouch_drop"]) & (speed < TH["crouch_speed"]) & ~jump_m & ~hop_m
    crouch_m = _keep_long(_close(crouch_m, 4), int(0.5 * fps))
    busy = hop_m | jump_m | jog_m
    # turns: runs of one-signed yaw rate, in place
    om = _g(s["omega"], 2.0)
    tl = np.zeros(T, bool)
    tr = np.zeros(T, bool)
    ta = np.zeros(T, bool)
    for sign in (1.0, -1.0):
        for a, b in _runs(sign * om > TH["turn_rate"]):
            net = s["yaw"][min(b, T - 1)] - s["yaw"][a]
            if abs(net) < TH["turn_min"] or np.mean(speed[a:b]) > TH["turn_speed"]:
                continue
            if abs(net) > TH["turn_around"]:
                ta[a:b] = True
            elif net > 0:
                tl[a:b] = True
            else:
                tr[a:b] = True
    turning = tl | tr | ta
    # gaits by direction of the windowed root velocity in the facing frame
    free = moving & ~busy & ~crouch_m & ~turning
    fw = free & (np.abs(ang) < TH["fwd_sector"])
    bw = free & (np.abs(ang) > 180 - TH["fwd_sector"])
    sl = free & (ang >= TH["fwd_sector"]) & (ang <= 180 - TH["fwd_sector"])
    sr = free & (ang <= -TH["fwd_sector"]) & (ang >= -180 + TH["fwd_sector"])
    walk = np.zeros(T, bool)
    circ = np.zeros(T, bool)
    for a, b in _runs(_close(fw, 6)):
        net = s["yaw"][min(b, T - 1)] - s["yaw"][a]
        dur = (b - a) / fps
        if abs(net) > TH["circle_yaw"] and abs(net) / max(dur, 1e-3) > TH["circle_rate"]:
            circ[a:b] = True
        else:
            walk[a:b] = True
    n_gait = int(0.8 * fps)
    masks = {"walk_fwd": _keep_long(walk, n_gait), "walk_bwd": _keep_long(_close(bw, 6), n_gait),
             "side_left": _keep_long(_close(sl, 6), n_gait), "side_right": _keep_long(_close(sr, 6), n_gait),
             "circle": _keep_long(circ, n_gait), "jog": jog_m, "hop": hop_m, "jump": jump_m,
             "turn_left": tl, "turn_right": tr, "turn_around": ta, "crouch": crouch_m}
    any_loco = np.zeros(T, bool)
    for k, m in masks.items():
        out[k] = (bool(m.any()), m)
        any_loco |= m
    stand = ~any_loco & (speed < 0.3) & (np.abs(om) < 0.6)
    out["stand"] = (bool(not any_loco.any() and stand.mean() > 0.5), stand)


def _punches(fw, u, fps):
    """frames of punching: short forward extensions of the fist at about shoulder height
    (< 0.5 s each, reaching 0.38 m in front of the shoulder), retracted before and after; hits
    no more than 1.6 s apart are joined."""
    T = len(fw)
    ext = (fw > 0.32) & (u > -0.15)
    back = fw < 0.27
    hits = []
    for a, b in _runs(ext):
        if b - a > int(0.5 * fps) or fw[a:b].max() < 0.38:
            continue
        before = back[max(0, a - fps):a].any()
        after = back[b:b + fps].any()
        if before and after:
            hits.append((a, b))
    m = np.zeros(T, bool)
    for a, b in hits:
        m[max(0, a - 4):min(T, b + 4)] = True
    for (a1, b1), (a2, b2) in zip(hits[:-1], hits[1:]):
        if a2 - b1 <= int(1.6 * fps):
            m[b1:a2] = True
    return m


def _upper(s, out):
    T, fps = s["T"], s["fps"]
    W = _g(s["wrist"], 1.0)     # [T,2,3] out, up, fwd
    H = _g(s["head"], 1.0)
    hp = s["wrist"] - _g(s["wrist"], 6.0)   # fast part (above about 1 Hz), lightly smoothed
    rms = np.sqrt(_g(hp ** 2, 8.0))
    wo, wu, wf = W[..., 0], W[..., 1], W[..., 2]
    n_hold = int(0.5 * fps)
    per = {}
    for side in (0, 1):
        o, u, fw = wo[:, side], wu[:, side], wf[:, side]
        m = {}
        m["raise"] = _keep_long(_close(u > 0.40, 3), int(0.3 * fps))
        m["wave"] = _keep_long(_close((u > 0.15) & (u < 0.42) & (_g(o, 6.0) > 0.05) & (rms[:, side, 0] > 0.03), 4),
                               n_hold)
        dh = W[:, side] - H[:, side]
        near_head = np.linalg.norm(dh, axis=-1) < 0.17
        m["scratch"] = _keep_long(_close(near_head & (dh[:, 1] > -0.02) & (u > 0.12) & (u < 0.42), 3), n_hold)
        mouth = H[:, side] + np.array([0.0, -0.11, 0.10])
        m["drink"] = _keep_long(_close((np.linalg.norm(W[:, side] - mouth, axis=-1) < 0.12) & (dh[:, 1] < -0.02),
                                       3), int(0.25 * fps))
        m["point"] = _keep_long(_close((fw > 0.38) & (np.abs(u) < 0.15) & (np.abs(o) < 0.2), 3), n_hold)
        m["punch"] = _punches(s["wrist"][:, side, 2], s["wrist"][:, side, 1], fps)
        m["out"] = _keep_long(_close((o > 0.38) & (np.abs(u) < 0.15), 3), n_hold)
        low = _wmax(u, fps // 2) < -0.22
        m["dribble"] = _keep_long(_close(low & (fw > 0.12) & (rms[:, side, 1] > 0.025) &
                                         (rms[:, side, 1] > 0.8 * rms[:, side, 2]), 4), int(0.75 * fps))
        per[side] = m
    n_min = int(0.25 * fps)

    def one(name, key):
        a, b = per[0][key], per[1][key]
        m0 = _keep_long(a & ~b, n_min)
        m1 = _keep_long(b & ~a, n_min)
        out[name + ":0"] = (bool(m0.any()), m0)
        out[name + ":1"] = (bool(m1.any()), m1)
        out[name] = (bool(m0.any() or m1.any()), m0 | m1)

    def both(name, key):
        m = _keep_long(per[0][key] & per[1][key], n_min)
        out[name] = (bool(m.any()), m)

    one("wave_one", "wave")
    both("wave_both", "wave")
    one("raise_one", "raise")
    both("raise_both", "raise")
    both("arms_out", "out")
    one("point", "point")
    one("punch", "punch")
    one("dribble", "dribble")
    one("drink", "drink")
    one("scratch_head", "scratch")
    # clap: both hands in front, their distance opening and closing
    d = _g(np.linalg.norm(s["wrist_world_gap"], axis=-1), 1.0) if "wrist_world_gap" in s else None
    h = int(0.75 * fps)
    clap = (_wmin(d, h) < 0.12) & (_wmax(d, h) - _wmin(d, h) > 0.1) & (wf.min(1) > 0.12) & (wu.max(1) < 0.15)
    clap = _keep_long(_close(clap, 4), n_hold)
    out["clap"] = (bool(clap.any()), clap)


def _turn_rate(s, m):
    """mean yaw rate (rad/s) of the turn in mask m: the sine-shaped turn of the world covers its
    middle 80% of angle in 59% of its duration, so rate = 0.59 * |net| / (t90 - t10)."""
    fps = s["fps"]
    idx = np.nonzero(m)[0]
    a, b = max(0, idx[0] - 4), min(s["T"], idx[-1] + 5)
    y = s["yaw_fine"][a:b] - s["yaw_fine"][a]
    net = y[-1]
    if abs(net) < 1e-3:
        return 0.0
    c = np.maximum.accumulate(y / net)
    t10 = np.interp(0.1, c, np.arange(len(c)))
    t90 = np.interp(0.9, c, np.arange(len(c)))
    return 0.59 * abs(net) / max((t90 - t10) / fps, 1e-3)


def _cadence(s, m):
    """stride frequency (Hz) of the stepping during mask m: the dominant frequency of the
    left-minus-right ankle height."""
    d = s["lift"][m, 0] - s["lift"][m, 1]
    return _dominant_freq(d, s["fps"])


# slowly / quickly, given the locomotion: (measure, slow below, quick above)
TEMPO = {"walk_fwd": ("speed*cadence", 0.72, 1.47), "circle": ("speed*cadence", 0.72, 1.47),
         "walk_bwd": ("cadence", 0.75, 0.975), "side_left": ("cadence", 0.705, 0.92),
         "side_right": ("cadence", 0.705, 0.92), "jog": ("speed*cadence or cadence in place", 1.18, 1.48),
         "turn_left": ("turn rate", 1.5, 2.37), "turn_right": ("turn rate", 1.5, 2.37),
         "turn_around": ("turn rate", 1.5, 2.37), "crouch": ("descent time", 0.608, None)}


def _style(s, out):
    T, fps = s["T"], s["fps"]
    full = np.ones(T, bool)
    none = np.zeros(T, bool)
    res = {}
    # drunk: the shoulder line rolls from side to side (slow sway)
    roll = s["roll"] - _g(s["roll"], 40.0)
    res["drunk"] = float(np.std(roll)) > 0.05
    lo = [k for k in LOCO_KEYS if out[k][0]]
    gait = [k for k in ("walk_fwd", "walk_bwd", "side_left", "side_right") if out[k][0]]
    gm = np.zeros(T, bool)
    for k in gait:
        gm |= out[k][1]
    # sneaky: walking bent forward with the pelvis lowered
    res["sneaky"] = bool(gm.any()) and float(np.median(s["pitch"][gm])) > 0.17 and \
        float(np.median(TH["stand_height"] - s["height"][gm])) > 0.17
    # happy: high bouncy steps for gaits; for hop/jump the world's happy is only the arm carriage
    # (elbows bent, hands carried forward), so that is what is measured there
    happy = False
    lift = np.percentile(s["lift"].max(1), 95)
    if out["walk_fwd"][0] or out["walk_bwd"][0]:
        happy = lift > 0.11
    elif out["jog"][0]:
        happy = lift > 0.185
    elif out["hop"][0] or out["jump"][0]:
        busy = np.zeros((T, 2), bool)
        for k in UPPER_KEYS:
            if ":" in k:
                busy[:, int(k[-1])] |= out[k][1]
            elif k not in P.ONE_HANDED:
                busy |= out[k][1][:, None]
        busy = np.stack([_wmax(busy[:, i].astype(float), fps // 2) > 0 for i in (0, 1)], -1)  # and its ramps
        ups = [np.median(s["wrist"][~busy[:, i], i, 1]) for i in (0, 1) if (~busy[:, i]).sum() > fps // 2]
        happy = bool(ups) and max(ups) > -0.42
    res["happy"] = bool(happy) and not res["sneaky"]
    slow, quick = False, False
    if not (res["drunk"] or res["sneaky"] or res["happy"]) and len(lo) == 1 and lo[0] in TEMPO:
        k = lo[0]
        m = out[k][1]
        _, lo_t, hi_t = TEMPO[k]
        speed = np.linalg.norm(s["vw"], axis=-1)
        if k in ("walk_fwd", "circle"):
            x = float(np.median(speed[m])) * _cadence(s, m)
        elif k in ("walk_bwd", "side_left", "side_right"):
            x = _cadence(s, m)
        elif k == "jog":
            v = float(np.median(speed[m]))
            x = _cadence(s, m)
            if v > 0.5:   # jogging forward: speed * cadence
                x, lo_t, hi_t = v * x, 2.0, 3.84
        elif k.startswith("turn"):
            x = _turn_rate(s, m)
        else:  # crouch: time from 10% to 90% of the way down (smoothstep: 0.608 of the descent)
            d = _g(TH["stand_height"] - s["height"], 1.0)
            i = int(np.argmax(d))
            c = np.maximum.accumulate(d[:i + 1] / max(d[i], 1e-3))
            x = None
            if i < T - 3 and len(c) > 4 and c[0] < 0.1:
                x = (np.interp(0.9, c, np.arange(len(c))) - np.interp(0.1, c, np.arange(len(c)))) / fps
            slow = x is not None and x > lo_t
            x = None
        if x is not None:
            slow, quick = x < lo_t, hi_t is not None and x > hi_t
    res["slowly"], res["quickly"] = slow, quick
    for k, v in res.items():
        out[k] = (bool(v), full if v else none)


def detect(J, fps=20):
    """J: joints [T,22,3] float (metres, Y up, HumanML3D 22-joint order, the output of
    features.recover_from_ric). Returns {key: (present: bool, mask: np.ndarray[T] bool)},
    mask = the frames where that primitive is active (for co-occurrence in time)."""
    s = signals(J, fps)
    Js = _g(np.asarray(J, dtype=np.float64), 1.0)
    s["wrist_world_gap"] = Js[:, 20] - Js[:, 21]
    out = {}
    _loco(s, out)
    _upper(s, out)
    _style(s, out)
    return {k: out[k] for k in KEYS}


def truth(spec):
    """set of keys a clip of this spec (dict loco, upper, side, style, params as in dataset.py) contains."""
    keys = {spec["loco"]}
    up = spec.get("upper")
    if up:
        keys.add(up)
        if up in P.ONE_HANDED:
            keys.add("%s:%d" % (up, int(spec.get("side", 1))))
    if spec.get("style"):
        keys.add(spec["style"])
    return keys


HELD_OUT_WEIGHT = 0.04   # 16 pairs at about 0.25% each, like one training composite pair (28% / 116)


def validation_set(n, seed):
    """n fresh generator clips (compose.synthesize, NOT the dataset's seed 8; same distribution as
    dataset.sample_spec's training mix incl. styles, PLUS the held-out composite pairs of
    dataset.held_out_pairs(8) at about the same weight as the rarer composites; lengths 40..196
    frames), returned as (list of joints recovered via features.recover_from_ric(features.process(J)[0]),
    list of specs). Must be the same path the benchmark uses (recover_from_ric of 263-d features)."""
    rng = np.random.default_rng(seed)
    held = dataset.held_out_pairs(8)
    Js, specs = [], []
    for _ in range(n):
        if rng.uniform() < HELD_OUT_WEIGHT:
            lo, up = held[int(rng.integers(len(held)))]
            spec = dict(loco=lo, upper=up, side=int(rng.integers(2)), style=None)
        else:
            spec = dataset.sample_spec(rng, held, "train")
        T = int(rng.integers(40, 197))
        J, _, params = compose.synthesize(spec, rng, T)
        f, _ = features.process(J)
        Js.append(features.recover_from_ric(f))
        specs.append(dict(spec, params=params))
    return Js, specs


def score(joint_list, spec_list, fps=20):
    cnt = {k: [0, 0, 0] for k in KEYS}   # tp, fp, fn
    for J, sp in zip(joint_list, spec_list):
        r = detect(J, fps)
        want = truth(sp)
        for k in KEYS:
            p, w = r[k][0], k in want
            if p and w:
                cnt[k][0] += 1
            elif p:
                cnt[k][1] += 1
            elif w:
                cnt[k][2] += 1
    res = {}
    for k, (tp, fp, fn) in cnt.items():
        res[k] = {"precision": tp / (tp + fp) if tp + fp else 1.0, "recall": tp / (tp + fn) if tp + fn else 1.0,
                  "tp": tp, "fp": fp, "fn": fn, "support": tp + fn}
    return res


def validate(n=2000, seed=1008):
    """{key: {"precision", "recall", "tp", "fp", "fn", "support"}} over validation_set(n, seed)."""
    Js, specs = validation_set(n, seed)
    return score(Js, specs)


def table(res):
    lines = ["| key | support | precision | recall |", "|---|---|---|---|"]
    for k in KEYS:
        r = res[k]
        lines.append("| %s | %d | %.3f | %.3f |" % (k, r["support"], r["precision"], r["recall"]))
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--validate", action="store_true")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1008)
    ap.add_argument("--out", default="build/world/detect_validation.json")
    a = ap.parse_args()
    if not a.validate:
        ap.print_help()
        return
    t0 = time.time()
    Js, specs = validation_set(a.n, a.seed)
    t1 = time.time()
    res = score(Js, specs)
    t2 = time.time()
    print(table(res))
    print("\n%d clips, seed %d: generation %.1f s, detection %.1f s" % (a.n, a.seed, t1 - t0, t2 - t1))
    if a.out:
        os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
        with open(a.out, "w") as f:
            json.dump({"n": a.n, "seed": a.seed, "results": res}, f, indent=1)


if __name__ == "__main__":
    main()
