"""Continuity of the rotations over the demo world's benchmark prompts
(world/bench_quality.prompts(): 16 held-out composites and 23 single actions):
no quaternion sign flips between frames, no Euler jump over 180 degrees in any
BVH channel, and the hips'/shoulders' twist about their bone never turns more
than the IK's 20 degrees per frame. Every 8th prompt by default (5 prompts x 2
seeds x 120 frames); MULTIACT_BVH_ALL_PROMPTS=1 runs all 39."""
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np

import bvh_common as B

TOOL = os.path.join(B.BUILD, "test_tools", "motion_rotations")
T = 120
POLE = {1: (0, -1, 0), 2: (0, -1, 0), 16: (1, 0, 0), 17: (-1, 0, 0)}  # rest bone direction of each pole joint


def benchmark_prompts():
    sys.path.insert(0, os.path.join(B.ROOT, "world"))
    sys.path.insert(0, B.ROOT)
    import bench_quality  # noqa: E402  (world/: needs torch and numpy)
    return [p for p, _, _ in bench_quality.prompts(1)]


@unittest.skipUnless(os.path.exists(B.CLI) and os.path.exists(TOOL), "build/multiact or test_tools/motion_rotations missing")
class Continuity(unittest.TestCase):
    def test_benchmark_prompts(self):
        try:
            prompts = benchmark_prompts()
        except ImportError as e:
            self.skipTest("world/bench_quality.py does not import here (%s)" % e)
        self.assertEqual(len(prompts), 39)  # one phrasing: 16 held-out composites + 23 singles
        if os.environ.get("MULTIACT_BVH_ALL_PROMPTS") != "1":
            prompts = prompts[::8]
        tmp = tempfile.mkdtemp(prefix="multiact_bvh_cont_")
        try:
            sign_flips = euler_jumps = 0
            worst_euler = worst_twist = worst_step = worst_data = 0.0
            n_motions = 0
            t0 = time.time()
            for i, prompt in enumerate(prompts):
                out = os.path.join(tmp, "p%02d" % i)
                J, _ = B.generate(out, frames=T, samples=2, prompt=prompt)
                for s in range(J.shape[0]):
                    _, counts, _, data = B.bvh_channels(os.path.join(out, "sample%02d.bvh" % s))
                    rot = np.concatenate([np.arange(3, 6)] + [np.arange(6 + 3 * k, 9 + 3 * k) for k in range(21)])
                    d = np.abs(np.diff(data[:, rot], axis=0))
                    euler_jumps += int((d > 180).sum())
                    worst_euler = max(worst_euler, d.max())
                raw = os.path.join(out, "joints.f32")
                J.astype(np.float32).tofile(raw)
                qpath = os.path.join(out, "quats.f32")
                subprocess.run([TOOL, raw, str(T), "motion", qpath], check=True)
                Q = np.fromfile(qpath, dtype=np.float32).reshape(J.shape[0], T, 22, 4).astype(np.float64)
                dots = (Q[:, 1:] * Q[:, :-1]).sum(-1)
                sign_flips += int((dots < 0).sum())
                worst_step = max(worst_step, np.degrees(2 * np.arccos(np.clip(np.abs(dots), 0, 1))).max())
                for j, a0 in POLE.items():  # swing-twist about the rest bone: the twist is the IK's phi
                    q = Q[:, :, j]
                    tw = 2 * np.arctan2(q[..., 1:] @ np.array(a0, dtype=np.float64), q[..., 0])
                    dt = np.abs((np.diff(tw, axis=1) + np.pi) % (2 * np.pi) - np.pi)
                    worst_twist = max(worst_twist, np.degrees(dt).max())
                for j in range(1, 22):  # the data's own fastest bone turn, for comparison
                    v = J[:, :, j] - J[:, :, B.PARENTS[j]]
                    v /= np.linalg.norm(v, axis=-1, keepdims=True)
                    c = np.clip((v[:, 1:] * v[:, :-1]).sum(-1), -1, 1)
                    worst_data = max(worst_data, np.degrees(np.arccos(c)).max())
                n_motions += J.shape[0]
            print("\ncontinuity over %d prompts, %d motions x %d frames (%.0f s): %d quaternion sign flips, "
                  "%d Euler jumps > 180 deg (largest Euler step %.1f deg); largest twist step %.2f deg; "
                  "largest joint rotation step %.1f deg (the data's fastest bone turn: %.1f deg per frame)"
                  % (len(prompts), n_motions, T, time.time() - t0, sign_flips, euler_jumps, worst_euler, worst_twist,
                     worst_step, worst_data))
            self.assertEqual(sign_flips, 0)
            self.assertEqual(euler_jumps, 0)
            self.assertLessEqual(worst_twist, 20.01)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    unittest.main()
