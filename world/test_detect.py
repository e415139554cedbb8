"""Tests of the primitive detectors (world/detect.py):  /usr/bin/python3 world/test_detect.py

* precision and recall >= 0.95 for every locomotion and upper-body key with support >= 15 on a
  fresh validation set (800 clips, seed 4242, not the dataset's seed 8 nor the report's 1008);
* hand-derived cases: a static standing body detects only "stand"; mirroring a clip left/right
  swaps side_left/side_right, turn_left/turn_right and the ":0"/":1" keys; reversing a walk in
  time turns walk_fwd into walk_bwd (and back), side_left into side_right and turn_left into
  turn_right;
* robustness: 1 cm of Gaussian noise on every joint coordinate plus a foot slide (ankles and feet
  moved +-10 cm along the facing direction at 1.5 Hz, up to 0.94 m/s) leave the locomotion and
  upper-body verdicts of 40 clips unchanged;
* every key is returned with a [T] bool mask, and for the locomotion and upper-body keys except
  "stand", present == mask.any().
"""
import os
import sys
import time
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import compose  # noqa: E402
import detect as D  # noqa: E402
import features  # noqa: E402

MIN_SUPPORT = 15
ACTION_KEYS = D.LOCO_KEYS + D.UPPER_KEYS


def recovered(spec, seed, T=120):
    rng = np.random.default_rng(seed)
    J, _, _ = compose.synthesize(spec, rng, T)
    return features.recover_from_ric(features.process(J)[0])


def present(r):
    return {k for k, (p, _) in r.items() if p}


def mirror(J):
    M = np.asarray(J)[:, D.MIRROR].copy()
    M[..., 0] *= -1
    return M


def mirror_key(k):
    swap = {"side_left": "side_right", "side_right": "side_left", "turn_left": "turn_right",
            "turn_right": "turn_left"}
    if k in swap:
        return swap[k]
    if k.endswith(":0"):
        return k[:-1] + "1"
    if k.endswith(":1"):
        return k[:-1] + "0"
    return k


def perturb(J, rng, noise=0.01, slide=0.10, hz=1.5):
    J = np.asarray(J) + rng.normal(0.0, noise, np.shape(J))
    yaw = D.signals(J)["yaw"]
    t = np.arange(len(J)) / 20.0
    f = np.stack([np.sin(yaw), np.zeros(len(J)), np.cos(yaw)], -1)
    off = slide * np.sin(2 * np.pi * hz * t)[:, None] * f
    for j in (7, 8, 10, 11):
        J[:, j] += off
    return J


class TestDetect(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        t0 = time.time()
        cls.Js, cls.specs = D.validation_set(800, 4242)
        cls.t_gen = time.time() - t0

    def test_validation_precision_recall(self):
        t0 = time.time()
        res = D.score(self.Js, self.specs)
        bad = []
        for k in ACTION_KEYS:
            r = res[k]
            if r["support"] >= MIN_SUPPORT and (r["precision"] < 0.95 or r["recall"] < 0.95):
                bad.append("%s P %.3f R %.3f (support %d)" % (k, r["precision"], r["recall"], r["support"]))
        tested = [k for k in ACTION_KEYS if res[k]["support"] >= MIN_SUPPORT]
        print("\nvalidation: %d clips (%.1f s to make, %.1f s to detect), %d of %d action keys with support >= %d"
              % (len(self.Js), self.t_gen, time.time() - t0, len(tested), len(ACTION_KEYS), MIN_SUPPORT))
        self.assertGreaterEqual(len(tested), 36)
        self.assertEqual(bad, [])

    def test_masks(self):
        for J in self.Js[:40]:
            r = D.detect(J)
            self.assertEqual(sorted(r), sorted(D.KEYS))
            for k, (p, m) in r.items():
                self.assertEqual(m.shape, (len(J),), k)
                self.assertEqual(m.dtype, bool, k)
                if k in ACTION_KEYS and k != "stand":
                    self.assertEqual(p, bool(m.any()), k)

    def test_static_stand(self):
        J = recovered(dict(loco="stand", upper=None, side=0, style=None), 3)
        self.assertEqual(present(D.detect(J)), {"stand"})
        still = np.repeat(J[:1], 80, 0)   # a frozen pose
        self.assertEqual(present(D.detect(still)), {"stand"})

    def test_mirror_swaps_sides(self):
        cases = [dict(loco="side_left", upper="wave_one", side=0, style=None),
                 dict(loco="turn_left", upper="point", side=0, style=None),
                 dict(loco="walk_fwd", upper="raise_one", side=1, style=None),
                 dict(loco="stand", upper="punch", side=0, style=None),
                 dict(loco="stand", upper="drink", side=1, style=None),
                 dict(loco="side_right", upper="scratch_head", side=1, style=None),
                 dict(loco="turn_right", upper="dribble", side=0, style=None),
                 dict(loco="circle", upper="wave_both", side=0, style=None)]
        for i, spec in enumerate(cases):
            J = recovered(spec, 100 + i)
            a = present(D.detect(J)) & set(ACTION_KEYS)
            b = present(D.detect(mirror(J))) & set(ACTION_KEYS)
            self.assertEqual(a, D.truth(spec) & set(ACTION_KEYS), spec)
            self.assertEqual({mirror_key(k) for k in a}, b, spec)

    def test_time_reversal(self):
        pairs = [("walk_fwd", "walk_bwd"), ("walk_bwd", "walk_fwd"), ("side_left", "side_right"),
                 ("turn_left", "turn_right"), ("turn_right", "turn_left")]
        for i, (lo, rev) in enumerate(pairs):
            J = recovered(dict(loco=lo, upper=None, side=0, style=None), 200 + i)
            a = present(D.detect(J)) & set(D.LOCO_KEYS)
            b = present(D.detect(J[::-1].copy())) & set(D.LOCO_KEYS)
            self.assertEqual(a, {lo})
            self.assertEqual(b, {rev}, lo)
        # an upper-body action keeps its name when played backwards
        J = recovered(dict(loco="walk_fwd", upper="wave_one", side=1, style=None), 210)
        b = present(D.detect(J[::-1].copy()))
        self.assertIn("walk_bwd", b)
        self.assertIn("wave_one:1", b)

    def test_noise_and_foot_slide(self):
        rng = np.random.default_rng(7)
        n = 0
        for J, spec in zip(self.Js, self.specs):
            a = present(D.detect(J)) & set(ACTION_KEYS)
            if a != D.truth(spec) & set(ACTION_KEYS):
                continue
            b = present(D.detect(perturb(J, rng))) & set(ACTION_KEYS)
            self.assertEqual(a, b, (spec["loco"], spec["upper"], spec["side"], spec["style"]))
            n += 1
            if n == 40:
                break
        self.assertEqual(n, 40)


if __name__ == "__main__":
    unittest.main(verbosity=2)
