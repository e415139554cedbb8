"""Synthesis of one clip: a locomotion, an optional upper-body action and an optional style,
played simultaneously on the skeleton (skeleton.py).

Feet are planned in world space: every stance segment of a foot gets one fixed plant (the hip's
ground point at mid-stance), swings interpolate between plants with an arc, legs reach the ankle
targets by two-bone IK and the pelvis is lowered where a leg could not reach, so a stance foot
never slides. Arms reach wrist targets by IK; the upper body follows the pelvis and a spine lean.
"""
import numpy as np

import primitives as P
import skeleton as S

FPS = 20
PAD = 10  # frames simulated before and after the clip so stance segments have whole plants


def _segments(mask):
    """[(a, b)] inclusive index ranges where mask is True."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1))


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _plan_foot(mask, G, theta, sgn, width, step_h, air):
    N = len(mask)
    pos = np.zeros((N, 3))
    yaw = np.zeros(N)
    segs = _segments(mask)
    if not segs:
        return None, None
    plants = []
    for a, b in segs:
        m = (a + b) // 2
        p = np.array([G[m, 0], 0.0, G[m, 1]]) + S.apply(S.ry(theta[m]), np.array([sgn * width, 0.0, 0.0]))
        p[1] = S.ANKLE_Y
        plants.append((a, b, p, theta[m]))
        pos[a:b + 1] = p
        yaw[a:b + 1] = theta[m]
    first, last = plants[0], plants[-1]
    pos[:first[0]] = first[2]
    yaw[:first[0]] = first[3]
    pos[last[1] + 1:] = last[2]
    yaw[last[1] + 1:] = last[3]
    for (a1, b1, p1, y1), (a2, b2, p2, y2) in zip(plants[:-1], plants[1:]):
        k = np.arange(b1 + 1, a2)
        if len(k) == 0:
            continue
        s = (k - b1) / float(a2 - b1)
        e = P.smoothstep(s)[:, None]
        pos[k] = p1 + e * (p2 - p1)
        yaw[k] = y1 + e[:, 0] * _wrap(y2 - y1)
        pos[k, 1] = S.ANKLE_Y + (0.9 * air[k] if air is not None else step_h * 4 * s * (1 - s))
    return pos, yaw


def synthesize(spec, rng, T):
    """spec: dict(loco=name, upper=name|None, side=0|1, style=name|None). T: number of feature
    frames; returns joints [T+1,22,3] (T+1 positions give T feature rows), stance [T+1,2] and
    the sampled parameters."""
    n = T + 1 + 2 * PAD
    t = (np.arange(n) - PAD) / FPS
    dur = T / FPS
    st = spec.get("style")
    k = P.SPEED.get(st, 1.0)
    c, lp = P.loco(spec["loco"], rng, t, dur, k)
    roll = P.style(st, rng, t, c) if st else np.zeros(n)
    dt = 1.0 / FPS
    theta = np.cumsum(c["yaw"]) * dt
    theta -= theta[PAD]
    vw = S.apply(S.ry(theta), np.stack([c["v"][:, 0], np.zeros(n), c["v"][:, 1]], -1))
    G = np.cumsum(vw[:, [0, 2]], 0) * dt
    G -= G[PAD]
    if c["stance"] is not None:
        stance = c["stance"].copy()
    else:
        ph = c["phase"]
        stance = np.stack([np.mod(ph, 1.0) < c["duty"], np.mod(ph + 0.5, 1.0) < c["duty"]], -1)
    width = 0.10 if st == "sneaky" else 0.09
    feet, fyaw = [], []
    for i, sgn in ((0, 1.0), (1, -1.0)):
        if c["raised"] == i:
            feet.append(None)
            fyaw.append(None)
            continue
        p, y = _plan_foot(stance[:, i], G, theta, sgn, width, c["step_h"], c["air"])
        feet.append(p)
        fyaw.append(y)
    if c["raised"] is not None:
        stance[:, c["raised"]] = False
    # Pelvis: height, heading, roll; lowered where a planted leg could not reach.
    py = S.STAND_PELVIS_Y + c["dy"]
    Rp_base = S.ry(theta) @ S.rz(0.4 * roll)
    for _ in range(3):
        pel = np.stack([G[:, 0], py, G[:, 1]], -1)
        for i, sgn in ((0, 1.0), (1, -1.0)):
            if feet[i] is None:
                continue
            hip = pel + S.apply(Rp_base, S.HIP * np.array([sgn, 1, 1]))
            r2 = np.sum((hip[:, [0, 2]] - feet[i][:, [0, 2]]) ** 2, -1)
            reach = np.sqrt(np.maximum(S.LEG_MAX ** 2 - r2, 0.05 ** 2))
            py = py - np.maximum(hip[:, 1] - feet[i][:, 1] - reach, 0.0)
    pel = np.stack([G[:, 0], py, G[:, 1]], -1)
    J = np.zeros((n, 22, 3))
    J[:, 0] = pel
    fwd_h = S.apply(S.ry(theta), np.array([0.0, 0.0, 1.0]))
    for i, sgn in ((0, 1.0), (1, -1.0)):
        hip = pel + S.apply(Rp_base, S.HIP * np.array([sgn, 1, 1]))
        if feet[i] is None:   # held-up foot: knee bent, foot behind
            ank = hip + S.apply(S.ry(theta), np.array([sgn * 0.02, -0.52, -0.28]))
            yaw_i = theta
        else:
            ank, yaw_i = feet[i], fyaw[i]
        pole = S.apply(S.ry(yaw_i), np.array([sgn * 0.15, 0.0, 1.0]))
        knee, ankle = S.two_bone_ik(hip, ank, S.THIGH, S.SHIN, pole)
        toe = ankle + S.apply(S.ry(yaw_i), S.TOE)
        J[:, 1 + i], J[:, 4 + i], J[:, 7 + i], J[:, 10 + i] = hip, knee, ankle, toe
    # Upper-body action (wrist targets) or the default arm swing.
    if spec.get("upper"):
        tgt, w, apole, head, up = P.upper(spec["upper"], rng, t, dur, spec.get("side", 1), k)
    else:
        tgt, w, apole, head, up = np.zeros((n, 2, 3)), np.zeros((n, 2)), np.zeros((2, 3)), np.zeros(n), None
    # Spine: lean and roll split over three joints.
    Rl = S.rx(c["lean"] / 3 + 0.02) @ S.rz(0.6 * roll / 3)
    R = Rp_base
    prev = pel
    for j, off in zip((3, 6, 9), S.SPINE):
        J[:, j] = prev + S.apply(R, off)
        R = R @ Rl
        prev = J[:, j]
    R3 = R
    J[:, 12] = J[:, 9] + S.apply(R3, S.NECK)
    J[:, 15] = J[:, 12] + S.apply(R3 @ S.rx(-head - 0.5 * c["lean"]), S.HEAD)
    ph = c["phase"]
    jump_up = 2.0 * c["air"] if c["air"] is not None and spec["loco"] == "jump" else 0.0
    for i, sgn in ((0, 1.0), (1, -1.0)):
        mir = np.array([sgn, 1.0, 1.0])
        J[:, 13 + i] = J[:, 9] + S.apply(R3, S.COLLAR * mir)
        sh = J[:, 13 + i] + S.apply(R3, S.SHOULDER * mir)
        J[:, 16 + i] = sh
        swing = c["swing"] * np.cos(2 * np.pi * ph) * (-1 if i == 0 else 1)
        rest = np.stack([np.full(n, 0.04 + (0.12 if st == "drunk" else 0.0)),
                         np.full(n, -0.49 + 0.13 * c["bend"]) + jump_up, 0.04 + 0.12 * c["bend"] + swing + np.zeros(n)], -1)
        wi = w[:, i:i + 1]
        loc = (1 - wi) * rest + wi * tgt[:, i]
        rest_pole = np.array([0.3, -0.3, -1.0])
        pl = (1 - wi) * rest_pole + wi * apole[i]
        wt = sh + S.apply(R3, loc * mir)
        elbow, wrist = S.two_bone_ik(sh, wt, S.UPPER_ARM, S.FOREARM, S.apply(R3, pl * mir))
        J[:, 18 + i], J[:, 20 + i] = elbow, wrist
    sl = slice(PAD, PAD + T + 1)
    params = {"loco": lp, "upper": up, "style": st}
    return J[sl].astype(np.float64), stance[sl], params
