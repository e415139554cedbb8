"""Motion primitives of the demo world: locomotion, upper-body actions and styles.

Each locomotion returns per-frame "channels" over the time grid t (seconds, may start before 0):
  v      [N,2]  pelvis velocity in the facing frame (left, forward), m/s
  yaw    [N]    yaw rate, rad/s (> 0 turns left)
  phase  [N]    stepping phase in cycles (left foot in stance while frac(phase) < duty,
                right foot while frac(phase + 0.5) < duty) unless `stance` [N,2] is given
  duty, step_h  stance fraction and swing height
  dy     [N]    pelvis height offset; `air` [N] ballistic lift of both feet for jumps
  raised        None or 0/1: that foot is held up (one-leg hop)
  lean   [N]    extra torso pitch (rad), swing: arm-swing amplitude, bend: forearm bend
Each upper-body action returns wrist targets [N,2,3] relative to the shoulder in the torso frame
with x mirrored to point outward (out, up, forward), blend weights [N,2] and elbow poles [2,3].
Side index 0 = left, 1 = right. Random variation comes from the rng passed in.
"""
import numpy as np

LOCOMOTION = ["stand", "walk_fwd", "walk_bwd", "side_left", "side_right", "jog", "hop", "jump",
              "turn_left", "turn_right", "turn_around", "circle", "crouch"]
UPPER = ["wave_one", "wave_both", "raise_one", "raise_both", "punch", "clap", "point", "arms_out", "dribble",
         "drink", "scratch_head"]
STYLES = ["slowly", "quickly", "drunk", "happy", "sneaky"]
ONE_HANDED = {"wave_one", "raise_one", "punch", "point", "dribble", "drink", "scratch_head"}
# Which styles make sense with which locomotion (captions must stay true).
STYLE_OK = {
    "slowly": {"walk_fwd", "walk_bwd", "side_left", "side_right", "jog", "turn_left", "turn_right", "turn_around",
               "circle", "crouch"},
    "quickly": {"walk_fwd", "walk_bwd", "side_left", "side_right", "jog", "turn_left", "turn_right",
                "turn_around", "circle"},
    "drunk": {"walk_fwd", "circle", "stand"},
    "happy": {"walk_fwd", "jog", "hop", "jump", "walk_bwd"},
    "sneaky": {"walk_fwd", "walk_bwd", "side_left", "side_right"},
}
SPEED = {"slowly": 0.6, "quickly": 1.45}


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def window(t, t0, t1, ramp):
    """1 inside [t0, t1], smooth ramps of `ramp` seconds at both ends."""
    return smoothstep((t - t0) / ramp) * smoothstep((t1 - t) / ramp)


def _base(t):
    N = len(t)
    return dict(v=np.zeros((N, 2)), yaw=np.zeros(N), phase=np.zeros(N), duty=0.6, step_h=0.09, dy=np.zeros(N),
                air=None, stance=None, raised=None, lean=np.zeros(N), swing=0.0, bend=0.2)


def _gait(c, t, rate):
    c["phase"] = np.cumsum(np.full(len(t), rate)) * (t[1] - t[0]) + c.get("phase0", 0.0)


def _stepping_window(t, t0, t1, n_cycles):
    """phase rising smoothly from 0 to n_cycles on [t0, t1]: both feet planted before and after."""
    return n_cycles * smoothstep((t - t0) / max(t1 - t0, 1e-3))


def loco(name, rng, t, T, k=1.0):
    """Channels of locomotion `name` over time grid t for a clip of T seconds; k scales speed."""
    c = _base(t)
    p = {"name": name}
    if name == "stand":
        c["dy"] = 0.005 * np.sin(2 * np.pi * 0.25 * t + rng.uniform(0, 6))
    elif name in ("walk_fwd", "walk_bwd", "side_left", "side_right", "circle"):
        if name in ("walk_fwd", "circle"):
            speed, rate, vec = rng.uniform(0.9, 1.2) * k, rng.uniform(1.0, 1.1) * k ** 0.6, (0.0, 1.0)
        elif name == "walk_bwd":
            speed, rate, vec = rng.uniform(0.5, 0.85) * k, rng.uniform(0.8, 0.95) * k ** 0.6, (0.0, -1.0)
        else:
            s = 1.0 if name == "side_left" else -1.0
            speed, rate, vec = rng.uniform(0.35, 0.6) * k, rng.uniform(0.75, 0.9) * k ** 0.6, (s, 0.0)
        c["v"][:] = np.array(vec) * speed
        c["phase0"] = rng.uniform(0, 1)
        _gait(c, t, rate)
        c["swing"] = 0.12 if name != "side_left" and name != "side_right" else 0.04
        c["dy"] = -0.015 * np.cos(4 * np.pi * c["phase"])
        if name == "circle":
            radius = rng.uniform(1.0, 2.0)
            d = rng.choice([-1.0, 1.0])
            c["yaw"][:] = d * speed / radius
            p["clockwise"] = bool(d < 0)  # seen from above (+Y), a right turn is clockwise
        p["speed"] = speed
    elif name == "jog":
        in_place = rng.uniform() < 0.3
        speed = 0.0 if in_place else rng.uniform(1.8, 2.6) * k
        c["v"][:, 1] = speed
        c["duty"], c["step_h"] = 0.42, 0.15
        c["phase0"] = rng.uniform(0, 1)
        _gait(c, t, rng.uniform(1.25, 1.45) * k ** 0.5)
        c["dy"] = -0.03 + 0.03 * np.abs(np.sin(2 * np.pi * c["phase"]))
        c["swing"], c["bend"] = 0.2, 1.3
        c["lean"][:] = 0.08
        p["in_place"] = bool(in_place)
    elif name in ("hop", "jump"):
        c["stance"] = np.ones((len(t), 2), bool)
        c["air"] = np.zeros(len(t))
        hop = name == "hop"
        side = int(rng.integers(2))
        forward = hop and rng.uniform() < 0.5
        period = rng.uniform(0.55, 0.7) / k ** 0.3 if hop else rng.uniform(1.2, 1.8) / k ** 0.3
        flight = rng.uniform(0.22, 0.3) if hop else rng.uniform(0.32, 0.42)
        crouch = 0.05 if hop else rng.uniform(0.1, 0.16)
        t0 = rng.uniform(0.2, 0.6)
        starts = np.arange(t0, T - 0.5, period)
        if not hop:
            starts = starts[:int(rng.integers(1, 4))]
        g = 9.81
        for s0 in starts:
            prep = 0.25 if hop else 0.4
            a, b = s0 + prep, s0 + prep + flight
            u = (t - s0) / prep
            m = (u >= 0) & (u < 1)
            c["dy"][m] -= crouch * np.sin(np.pi * u[m]) ** 2
            f = (t >= a) & (t < b)
            tau = t[f] - a
            lift = 0.5 * g * tau * (flight - tau)
            c["air"][f] = lift
            c["dy"][f] += lift
            c["stance"][f] = False
            u = (t - b) / prep
            m = (u >= 0) & (u < 1)
            c["dy"][m] -= crouch * np.sin(np.pi * u[m]) ** 2
            if forward:
                c["v"][f, 1] = rng.uniform(0.25, 0.4) / flight
        if hop:
            c["raised"] = 1 - side   # hopping on `side`, the other foot held up
            c["stance"][:, 1 - side] = False
        p.update(side=side, forward=bool(forward), jumps=len(starts))
        c["swing"] = 0.0
    elif name in ("turn_left", "turn_right", "turn_around"):
        angle = {"turn_left": np.pi / 2, "turn_right": -np.pi / 2}.get(name)
        if angle is None:
            angle = rng.choice([-1.0, 1.0]) * np.pi
        angle *= rng.uniform(0.85, 1.1)
        dur = abs(angle) / (rng.uniform(1.6, 2.4) * k)
        t0 = rng.uniform(0.2, max(0.25, T - dur - 0.4))
        t1 = t0 + dur
        prof = np.sin(np.pi * np.clip((t - t0) / dur, 0, 1)) * ((t >= t0) & (t <= t1))
        c["yaw"] = prof * angle / (dur * 2 / np.pi)
        c["phase"] = _stepping_window(t, t0 - 0.1, t1 + 0.2, max(1, int(round(abs(angle) / 1.2))))
        c["duty"] = 0.7
        c["step_h"] = 0.06
        p.update(angle=float(angle), t0=float(t0), t1=float(t1))
    elif name == "crouch":
        depth = rng.uniform(0.25, 0.42)
        t0 = rng.uniform(0.2, 1.0)
        down = rng.uniform(0.6, 1.0) / k
        stay = rng.uniform(0.5, 2.5)
        up = rng.uniform() < 0.6
        t1 = t0 + down + stay if up else 1e9
        w = smoothstep((t - t0) / down) * (1 - smoothstep((t - t1) / down))
        c["dy"] = -depth * w
        c["lean"] = 0.35 * w
        p.update(depth=float(depth), up=bool(up))
    else:
        raise ValueError("unknown locomotion %r" % name)
    return c, p


def upper(name, rng, t, T, side, k=1.0):
    """Wrist targets of upper-body action `name` (side: 0 left, 1 right, ignored for two-handed)."""
    N = len(t)
    tgt = np.zeros((N, 2, 3))
    w = np.zeros((N, 2))
    pole = np.tile(np.array([0.3, -0.5, -0.8]), (2, 1))
    t0 = rng.uniform(0.0, 0.7)
    t1 = T - rng.uniform(0.0, 0.6) if rng.uniform() < 0.5 else 1e9
    ramp = rng.uniform(0.3, 0.5) / k ** 0.5
    env = window(t, t0, t1, ramp)
    sides = [side] if name in ONE_HANDED else [0, 1]
    f = rng.uniform(0.8, 1.2) * k
    ph = rng.uniform(0, 2 * np.pi)
    head = np.zeros(N)
    for s in sides:
        if name in ("wave_one", "wave_both"):
            amp = rng.uniform(0.08, 0.15)
            tgt[:, s] = np.stack([0.22 + amp * np.sin(2 * np.pi * 2.0 * f * t + ph), np.full(N, 0.30),
                                  np.full(N, 0.08)], -1)
            pole[s] = [1.0, -0.6, -0.2]
        elif name in ("raise_one", "raise_both"):
            tgt[:, s] = [rng.uniform(0.0, 0.08), 0.49, rng.uniform(0.0, 0.08)]
            pole[s] = [1.0, 0.0, -0.3]
        elif name == "punch":
            period = rng.uniform(0.5, 0.8) / k
            u = ((t - t0) % period) / period
            ext = np.sin(np.pi * np.clip(u / 0.5, 0, 1)) ** 2
            guard = np.array([-0.06, -0.18, 0.22])
            hit = np.array([-0.12, -0.02, 0.49])
            tgt[:, s] = guard + ext[:, None] * (hit - guard)
            o = 1 - s
            tgt[:, o] = guard  # the other fist stays up in guard
            w[:, o] = env
            pole[:, :] = [0.4, -1.0, -0.3]
        elif name == "clap":
            gap = 0.02 + 0.12 * (1 + np.cos(2 * np.pi * 1.6 * f * t + ph))
            tgt[:, s] = np.stack([-0.19 + gap / 2, np.full(N, -0.12), np.full(N, 0.33)], -1)
            pole[s] = [0.6, -1.0, -0.2]
        elif name == "point":
            tgt[:, s] = [-0.03, 0.02, 0.50]
            pole[s] = [0.3, -1.0, 0.0]
        elif name == "arms_out":
            tgt[:, s] = [0.50, rng.uniform(-0.03, 0.05), 0.03]
            pole[s] = [0.0, -0.3, -1.0]
        elif name == "dribble":
            tgt[:, s] = np.stack([np.full(N, 0.08), -0.36 + 0.09 * np.sin(2 * np.pi * 1.8 * f * t + ph),
                                  np.full(N, 0.28)], -1)
            pole[s] = [0.5, 0.3, -1.0]
        elif name == "drink":
            period = rng.uniform(2.0, 3.0) / k
            u = ((t - t0) % period) / period
            lift = smoothstep(u / 0.25) * (1 - smoothstep((u - 0.7) / 0.25))
            rest = np.array([0.02, -0.40, 0.18])
            mouth = np.array([-0.14, 0.10, 0.13])
            tgt[:, s] = rest + lift[:, None] * (mouth - rest)
            head = head + 0.25 * lift * env
            pole[s] = [0.3, -1.0, -0.2]
        elif name == "scratch_head":
            osc = 0.025 * np.sin(2 * np.pi * 3.0 * f * t + ph)
            tgt[:, s] = np.stack([-0.10 + osc, np.full(N, 0.30), np.full(N, 0.02) + osc], -1)
            pole[s] = [1.0, 0.0, 0.3]
            head = head - 0.1 * env
        else:
            raise ValueError("unknown upper-body action %r" % name)
        w[:, s] = env
    return tgt, w, pole, head, {"name": name, "side": int(side), "t0": float(t0)}


def style(name, rng, t, c):
    """Applies style `name` in place to locomotion channels c (speed scaling is done by the caller
    through k). Returns extra per-frame torso roll and pelvis lateral wobble."""
    N = len(t)
    roll = np.zeros(N)
    if name == "drunk":
        f = rng.uniform(0.3, 0.5)
        ph = rng.uniform(0, 2 * np.pi)
        amp = rng.uniform(0.25, 0.45)
        c["v"][:, 0] += amp * np.sin(2 * np.pi * f * t + ph)
        c["yaw"] += 0.4 * np.sin(2 * np.pi * 0.23 * t + 2 * ph)
        c["v"][:, 1] *= 0.6
        roll = 0.15 * np.sin(2 * np.pi * f * t + ph + 1.0)
        c["lean"] = c["lean"] + 0.1
        if c["phase"].ptp() < 1e-6:  # drunk standing: sway, shuffle in place
            c["v"][:, 0] *= 0.3
            c["phase"] = np.cumsum(np.full(N, 0.5)) * (t[1] - t[0])
        c["swing"] *= 0.5
    elif name == "happy":
        rate = np.gradient(c["phase"], t)
        c["dy"] = c["dy"] + 0.05 * np.abs(np.sin(2 * np.pi * c["phase"])) * (rate > 0.1)
        c["step_h"] *= 1.6
        c["swing"] = c["swing"] * 1.8 + 0.05
        c["bend"] = 1.0
    elif name == "sneaky":
        c["dy"] = c["dy"] - 0.17
        c["lean"] = c["lean"] + 0.45
        c["v"] *= 0.55
        c["step_h"] *= 0.6
        c["swing"] = 0.03
        c["bend"] = 1.6
    return roll
