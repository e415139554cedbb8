"""examples/retarget_humanoid: forward kinematics of the robot angles it writes
(this file's own FK, from the CSV alone) against the human limb directions of the
same motion (joints.json of `multiact generate` with the same prompt and seed):
cosine >= 0.98 for every limb whose joints are inside their limits, every angle
inside its limits, 50 Hz rows, root height and heading."""
import csv
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np

import bvh_common as B

EXAMPLE = os.path.join(B.BUILD, "examples", "retarget_humanoid")
FOOT = np.array([0.0, -0.065, 0.13]) / np.linalg.norm([0.0, -0.065, 0.13])  # rest ankle -> foot
DOWN = np.array([0.0, -1.0, 0.0])


def rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(a.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[..., axis, axis] = 1
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def qmat(q):
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def read_csv(path):
    with open(path) as f:
        tok = f.readline().split()[3:]
        limits = {tok[i]: (float(tok[i + 1]), float(tok[i + 2])) for i in range(0, len(tok), 3)}
        rows = list(csv.DictReader(f))
    return limits, {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def robot_directions(c):
    """{limb: [N,3]} world directions from the CSV columns c."""
    R0 = qmat(np.stack([c["root_qw"], c["root_qx"], c["root_qy"], c["root_qz"]], -1))
    out = {}
    for side in ("left", "right"):
        H = R0 @ rot(1, c[side + "_hip_yaw"]) @ rot(2, c[side + "_hip_roll"]) @ rot(0, c[side + "_hip_pitch"])
        K = H @ rot(0, c[side + "_knee"])
        out[side + "_thigh"] = H @ DOWN
        out[side + "_shin"] = K @ DOWN
        out[side + "_foot"] = K @ rot(0, c[side + "_ankle_pitch"]) @ rot(2, c[side + "_ankle_roll"]) @ FOOT
        A = (R0 @ rot(1, c["torso_yaw"]) @ rot(0, c[side + "_shoulder_pitch"]) @ rot(2, c[side + "_shoulder_roll"])
             @ rot(1, c[side + "_shoulder_yaw"]))
        out[side + "_upper_arm"] = A @ DOWN
        out[side + "_forearm"] = A @ rot(0, c[side + "_elbow"]) @ DOWN
    return out


# limb: (child, parent) joints of the human, robot joints it depends on (without the side prefix)
LIMBS = {"thigh": ((4, 1), ["hip_yaw", "hip_roll", "hip_pitch"]), "shin": ((7, 4), ["hip_yaw", "hip_roll", "hip_pitch", "knee"]),
         "foot": ((10, 7), ["hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"]),
         "upper_arm": ((18, 16), ["shoulder_pitch", "shoulder_roll", "shoulder_yaw"]),
         "forearm": ((20, 18), ["shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow"])}
RIGHT = {4: 5, 1: 2, 7: 8, 10: 11, 18: 19, 16: 17, 20: 21}


@unittest.skipUnless(os.path.exists(EXAMPLE) and os.path.exists(B.CLI), "build/examples/retarget_humanoid or build/multiact missing")
class Retarget(unittest.TestCase):
    def test_fk_reproduces_limb_directions_within_limits(self):
        tmp = tempfile.mkdtemp(prefix="multiact_retarget_")
        try:
            worst, n_checked, n_skipped, report = 1.0, 0, 0, []
            for prompt, seed in ((B.PROMPT, 10), ("a person jumps in place while waving both hands", 11)):
                out = os.path.join(tmp, "r%d.csv" % seed)
                subprocess.run([EXAMPLE, B.MODEL, prompt, out, str(seed)], check=True, capture_output=True)
                limits, c = read_csv(out)
                J, _ = B.generate(os.path.join(tmp, "g%d" % seed), frames=120, samples=1, seed=seed, prompt=prompt)
                J = J[0]
                n = len(c["time"])
                self.assertEqual(n, 119 * 50 // 20 + 1)
                self.assertTrue(np.allclose(np.diff(c["time"]), 0.02, atol=1e-4))
                for name, (lo, hi) in limits.items():
                    self.assertTrue(np.all((c[name] >= lo - 1e-5) & (c[name] <= hi + 1e-5)), name)
                rows = np.arange(0, n, 5)  # t = 0, 0.1, ... s: the 20 fps frames 0, 2, 4, ...
                frames = rows * 20 // 50
                self.assertTrue(np.allclose(c["root_height"][rows], J[frames, 0, 1], atol=2e-5))
                fwd = np.cross(J[frames, 1] - J[frames, 2], J[frames, 3] - J[frames, 0])  # left x up = forward
                want = np.arctan2(fwd[:, 0], fwd[:, 2])
                dh = np.abs((c["heading"][rows] - want + np.pi) % (2 * np.pi) - np.pi)
                self.assertLessEqual(dh.max(), 0.2)  # the pelvis' up axis leans; heading from its +Z
                sub = {k: v[rows] for k, v in c.items()}
                robot = robot_directions(sub)
                for side in ("left", "right"):
                    for limb, ((cj, pj), deps) in LIMBS.items():
                        if side == "right":
                            cj, pj = RIGHT[cj], RIGHT[pj]
                        human = J[frames, cj] - J[frames, pj]
                        human /= np.linalg.norm(human, axis=-1, keepdims=True)
                        cos = (robot[side + "_" + limb] * human).sum(-1)
                        free = np.ones(len(rows), bool)
                        for d in ["torso_yaw"] * ("arm" in limb) + [side + "_" + d for d in deps]:
                            lo, hi = limits[d]
                            free &= (sub[d] > lo + 1e-4) & (sub[d] < hi - 1e-4)
                        n_checked += int(free.sum())
                        n_skipped += int((~free).sum())
                        if free.any():
                            worst = min(worst, cos[free].min())
                            report.append("%s_%s %.4f" % (side, limb, cos[free].min()))
            print("\nretarget: %d limb-frames within limits (%d at a limit, skipped); worst cosine %.4f\n  %s"
                  % (n_checked, n_skipped, worst, ", ".join(report)))
            self.assertGreater(n_checked, n_skipped)
            self.assertGreaterEqual(worst, 0.98)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    unittest.main()
