"""Tests of the benchmark's own measures (world/bench_quality.py), on hand-built motions:
    /usr/bin/python3 world/test_bench_quality.py
"""
import os
import sys
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_quality as B  # noqa: E402
import compose  # noqa: E402


def standing(T=60):
    J, _, _ = compose.synthesize(dict(loco="stand", upper=None, side=1, style=None), np.random.default_rng(3), T)
    J = J[:T].copy()
    J[:] = J[0]          # exactly still
    return J


class TestMeasures(unittest.TestCase):
    def test_still_body_has_no_skating_and_no_jitter(self):
        J = standing()
        self.assertEqual(B.foot_skate(J), 0.0)
        self.assertAlmostEqual(B.jitter(J), 0.0, places=9)

    def test_body_sliding_on_the_floor_skates_every_frame(self):
        J = standing()
        J[..., 2] += np.arange(len(J))[:, None] * 0.05      # 5 cm per frame = 1 m/s, feet on the floor
        self.assertEqual(B.foot_skate(J), 1.0)
        self.assertAlmostEqual(B.jitter(J), 0.0, places=6)  # constant velocity: no jerk

    def test_slow_slide_and_lifted_feet_do_not_count(self):
        J = standing()
        J[..., 2] += np.arange(len(J))[:, None] * 0.02      # 2 cm per frame, under the 2.5 cm threshold
        self.assertEqual(B.foot_skate(J), 0.0)
        K = standing()
        K[..., 2] += np.arange(len(K))[:, None] * 0.05
        K[:, [7, 8, 10, 11], 1] += 0.2 * (np.arange(len(K)) % 2 == 1)[:, None]   # every other frame 20 cm up
        self.assertAlmostEqual(B.foot_skate(K), 0.5, delta=0.02)

    def test_jitter_of_a_cubic_is_its_third_derivative(self):
        J = standing(40)
        t = np.arange(40) / 20.0
        J[..., 0] += (t ** 3)[:, None]                      # d3/dt3 = 6 m/s^3 for every joint
        self.assertAlmostEqual(B.jitter(J), 6.0, places=5)

    def test_prompt_split_matches_the_deviation_measure(self):
        self.assertEqual(B.split_prompt("a person walks backward while waving his right hand"),
                         ("a person walks backward", "waving his right hand"))
        self.assertEqual(B.split_prompt("a person claps and jumps"), ("a person claps", "jumps"))
        self.assertIsNone(B.split_prompt("a person claps"))

    def test_prompts_cover_the_held_out_pairs_and_every_single_primitive(self):
        ps = B.prompts()
        comp = [p for p in ps if p[2] == "composite"]
        self.assertEqual(len(comp), 16)
        self.assertEqual(comp[0][0], "a person walks backward while waving his right hand")
        self.assertEqual(B.required(comp[0][1]), ["walk_bwd", "wave_one:1"])
        singles = [p for p in ps if p[2] == "single"]
        self.assertEqual(len(singles), 12 + 11)
        self.assertEqual(B.required(dict(loco="stand", upper="clap", side=1, style=None)), ["clap"])
        for p, _, _ in ps:                                  # every word has a lemma/POS for the evaluator
            B.C.pos_tokens(p)

    def test_second_phrasing_changes_subject_words_and_hand(self):
        comp2 = [p for p in B.prompts() if p[2] == "composite2"]
        self.assertEqual(len(comp2), 16)
        self.assertEqual(comp2[0][0], "a woman walks backwards while waving with her left hand")
        self.assertEqual(B.required(comp2[0][1]), ["walk_bwd", "wave_one:0"])
        first = [p for p in B.prompts() if p[2] == "composite"]
        for (p1, s1, _), (p2, s2, _) in zip(first, comp2):
            self.assertEqual((s1["loco"], s1["upper"]), (s2["loco"], s2["upper"]))
            self.assertNotEqual(p1, p2)
            self.assertTrue(p2.startswith("a woman "))
            if s2["upper"] in B.P.ONE_HANDED:               # the hand is named, and it is the left one
                self.assertIn("left", p2.split(" while ")[1])
        self.assertEqual(len(B.prompts(1)), 16 + 12 + 11)

    def test_sign_test_against_hand_computed_binomial_tails(self):
        self.assertAlmostEqual(B.sign_test(0, 5), 2 * 1 / 32)            # 2·P(X ≤ 0), n = 5
        self.assertAlmostEqual(B.sign_test(9, 3), 2 * (1 + 12 + 66 + 220) / 4096)
        self.assertEqual(B.sign_test(4, 4), 1.0)
        self.assertEqual(B.sign_test(0, 0), 1.0)
        self.assertLess(B.sign_test(20, 5), 0.05)
        rows = [dict(mode="backbone", prompt="p", kind="composite", ok=[False, False, True, True]),
                dict(mode="m", prompt="p", kind="composite", ok=[True, False, True, False]),
                dict(mode="backbone", prompt="q", kind="composite2", ok=[False, False]),
                dict(mode="m", prompt="q", kind="composite2", ok=[True, True])]
        self.assertEqual(B.paired(rows, "m", "composite")[:2], (1, 1))
        self.assertEqual(B.paired(rows, "m", "composites")[:2], (3, 1))   # both phrasings pooled

    def test_co_occurrence_needs_overlapping_masks(self):
        T = 80
        a = np.zeros(T, bool)
        b = np.zeros(T, bool)
        a[:30] = True
        b[50:] = True                                       # 20 frames apart: never together
        both = B._dilate(a, 5) & B._dilate(b, 5)
        self.assertEqual(int(both.sum()), 0)
        b[20:] = True                                       # overlap of 10 frames, widened to 20
        both = B._dilate(a, 5) & B._dilate(b, 5)
        self.assertEqual(int(both.sum()), 20)

    def test_r_precision_ranks_the_own_prompt(self):
        rng = np.random.default_rng(0)
        temb = rng.normal(size=(40, 8))
        memb = temb[[3, 7]] + 1e-3                           # each motion sits on its own prompt
        r = B.r_precision(memb, [3, 7], [str(i) for i in range(40)], temb, rng)
        self.assertEqual(list(r), [1.0, 1.0, 1.0])
        far = temb[[3, 7]] + 100.0                           # and far from everything: rank is random
        r = B.r_precision(far, [3, 7], [str(i) for i in range(40)], temb, rng)
        self.assertTrue(0.0 <= r[0] <= r[1] <= r[2] <= 1.0)

    def test_generator_clips_of_a_held_out_pair_pass_the_judge(self):
        spec = dict(loco="walk_bwd", upper="wave_one", side=1, style=None)
        J, F = B.real_clips([spec], 3, 120, seed=1)
        self.assertEqual(F[0].shape, (120, 263))
        for j in J:
            ok, per = B.judge(j, B.required(spec))
            self.assertTrue(ok, per)
        ok, per = B.judge(J[0], ["walk_fwd", "wave_one:0"])  # wrong direction and wrong hand
        self.assertFalse(per["walk_fwd"])
        self.assertFalse(per["wave_one:0"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
