"""Tests of the demo world:  /usr/bin/python3 world/test_world.py

recover_from_ric (the torch reference in test/ref/gen_motion.py, MDM's operations) of the
features gives the joints back; stance feet do not slide; captions tokenize without [UNK] and
every word has a lemma/POS; held-out composite pairs never occur in training; seeded output.
"""
import os
import sys
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "test", "ref"))
import captions as C  # noqa: E402
import compose  # noqa: E402
import dataset  # noqa: E402
import features  # noqa: E402
import primitives as P  # noqa: E402
from gen_motion import recover_from_ric  # noqa: E402


def clips(seed, n_per=2, T=120):
    rng = np.random.default_rng(seed)
    for lo in P.LOCOMOTION:
        for j in range(n_per):
            up = P.UPPER[(j * 5 + len(lo)) % len(P.UPPER)] if j else None
            ok = [s for s in P.STYLES if lo in P.STYLE_OK[s]]
            st = ok[j % len(ok)] if ok and j else None
            spec = dict(loco=lo, upper=up, side=j % 2, style=st)
            yield spec, compose.synthesize(spec, rng, T)


class TestWorld(unittest.TestCase):
    def test_recover_from_ric_gives_joints_back(self):
        worst = 0.0
        for spec, (J, stance, params) in clips(1, T=196):
            f, glob = features.process(J)
            rec = recover_from_ric(torch.from_numpy(f.astype(np.float32)), 22).numpy()
            err = float(np.abs(rec - glob[:-1]).max())
            worst = max(worst, err)
            self.assertLess(err, 1e-4, spec)
            self.assertFalse(np.isnan(f).any(), spec)
        print("recover_from_ric: worst joint error %.2e m" % worst)

    def test_turning_past_180_degrees(self):
        rng = np.random.default_rng(5)
        spec = dict(loco="circle", upper=None, side=0, style=None)
        J, _, _ = compose.synthesize(spec, rng, 196)
        f, glob = features.process(J)
        self.assertGreater(abs(f[:, 0].sum()) * 2, np.pi)  # the facing really crosses 180 degrees
        rec = recover_from_ric(torch.from_numpy(f.astype(np.float32)), 22).numpy()
        self.assertLess(float(np.abs(rec - glob[:-1]).max()), 1e-4)

    def test_stance_feet_do_not_slide(self):
        n_stance = 0
        for spec, (J, stance, params) in clips(2):
            _, glob = features.process(J)
            for i, fj in enumerate((features.S.FEET_L, features.S.FEET_R)):
                both = stance[1:, i] & stance[:-1, i]
                v = np.linalg.norm(glob[1:, fj] - glob[:-1, fj], axis=-1).max(-1) * compose.FPS
                if both.any():
                    n_stance += int(both.sum())
                    self.assertLess(float(v[both].max()), 1e-3, (spec, i))   # m/s
            # the dataset's contact label agrees with the planted frames
            f, _ = features.process(J)
            for i, cols in ((0, [259, 260]), (1, [261, 262])):
                both = stance[1:, i] & stance[:-1, i]
                self.assertTrue(np.all(f[both, cols[0]] == 1.0), spec)
            self.assertGreater(J[:, 0, 1].min(), 0.3)
        self.assertGreater(n_stance, 1000)

    def test_walking_moves_and_standing_does_not(self):
        rng = np.random.default_rng(3)
        for lo, lo_d, hi_d in (("walk_fwd", 2.0, 9.0), ("walk_bwd", 1.0, 6.0), ("stand", 0.0, 0.01)):
            J, _, _ = compose.synthesize(dict(loco=lo, upper=None, side=0, style=None), rng, 120)
            _, g = features.process(J)
            dz = g[-1, 0, 2] - g[0, 0, 2]
            sgn = -1 if lo == "walk_bwd" else 1
            self.assertTrue(lo_d <= sgn * dz <= hi_d, (lo, dz))

    def test_captions_tokenize_without_unk(self):
        wp = C.WordPiece()
        rng = np.random.default_rng(4)
        held = dataset.held_out_pairs(8)
        n = 0
        for split in ("train", "test"):
            for _ in range(300):
                spec = dataset.sample_spec(rng, held, split)
                _, _, params = compose.synthesize(spec, rng, 80)
                for _ in range(3):
                    c = C.caption(spec, params, rng)
                    ids = wp.encode(c)
                    self.assertNotIn(wp.unk, ids, c)
                    self.assertLessEqual(len(ids), 128)
                    C.pos_tokens(c)  # KeyError if a word has no lemma/POS
                    n += 1
        self.assertEqual(wp.encode("a person walks backward while waving his right hand"),
                         [101, 1037, 2711, 7365, 8848, 2096, 12015, 2010, 2157, 2192, 102])
        self.assertGreater(n, 1000)

    def test_held_out_pairs_never_in_training(self):
        held = dataset.held_out_pairs(8)
        self.assertIn(("walk_bwd", "wave_one"), held)
        self.assertEqual(len(set(held)), len(held))
        rng = np.random.default_rng(8)
        feats, lens, caps, specs, _ = dataset.make_split(rng, 400, held, "train", 60, 120, False)
        pairs = {(s["loco"], s["upper"]) for s in specs}
        self.assertFalse(pairs & set(held))
        comp = sum(1 for s in specs if s["upper"] and s["loco"] != "stand")
        self.assertTrue(0.15 < comp / 400.0 < 0.4, comp)
        path = os.path.join(ROOT, "build", "world", "train.npz")
        if os.path.exists(path):   # the full dataset, when it has been built
            d = dataset.load_split(path)
            self.assertFalse({(s["loco"], s["upper"]) for s in d["specs"]} & set(map(tuple, held)))
            t = dataset.load_split(os.path.join(ROOT, "build", "world", "test.npz"))
            self.assertTrue({(s["loco"], s["upper"]) for s in t["specs"]} <= set(map(tuple, held)))

    def test_seeded(self):
        a = dataset.make_split(np.random.default_rng(11), 5, dataset.held_out_pairs(8), "train", 60, 120, False)
        b = dataset.make_split(np.random.default_rng(11), 5, dataset.held_out_pairs(8), "train", 60, 120, False)
        for x, y in zip(a[0], b[0]):
            np.testing.assert_array_equal(x, y)
        self.assertEqual(a[2], b[2])


class TestV2Training(unittest.TestCase):
    """Demo world v2 (issue 15): the evaluator's extra composites and the MDM's auxiliary losses."""

    def test_composites_split_holds_training_pairs_only(self):
        held = dataset.held_out_pairs(8)
        rng = np.random.default_rng(5)
        for _ in range(300):
            s = dataset.sample_spec(rng, held, "composites")
            self.assertNotEqual(s["loco"], "stand")
            self.assertIsNotNone(s["upper"])
            self.assertNotIn((s["loco"], s["upper"]), held)

    def test_extra_composites_keep_the_validation_clips_last(self):
        import train_eval
        rng = np.random.default_rng(2)
        held = dataset.held_out_pairs(8)
        feats, lens, caps, specs, _ = dataset.make_split(rng, 10, held, "train", 60, 70, False)
        off = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
        d = dict(features=np.concatenate(feats), offsets=off, lengths=np.array(lens, np.int32), captions=caps,
                 specs=specs)
        out = train_eval.add_composites(d, 3, 8, n_val=2)
        self.assertEqual(len(out["lengths"]), 13)
        self.assertEqual(out["specs"][-2:], specs[-2:])          # validation clips unchanged, last
        self.assertEqual(out["specs"][:8], specs[:8])
        for i in (11, 12):
            j = i - 3
            a = out["features"][out["offsets"][i]:out["offsets"][i] + out["lengths"][i]]
            np.testing.assert_array_equal(a, d["features"][off[j]:off[j] + lens[j]])
        for s in out["specs"][8:11]:
            self.assertNotIn((s["loco"], s["upper"]), held)
        self.assertEqual(int(out["offsets"][-1]), len(out["features"]))

    def test_aux_losses_against_hand_computed_values(self):
        import train_mdm as M
        T = 4
        mean, std = torch.zeros(263), torch.ones(263)
        x0 = torch.zeros(1, T, 263)
        x0[0, :, M.CONTACT[0]] = 1.0                            # left ankle in contact on every frame
        valid = torch.ones(1, T, 1)
        self.assertEqual(float(M.aux_losses(x0.clone(), x0, valid, mean, std, 1.0, 1.0)), 0.0)
        out = x0.clone()
        out[0, 2, M.FOOT_VEL[0]] = 0.5                          # the ankle moves at frame 2 (its x velocity)
        # L_vel: differences (0, +0.5, -0.5) on one feature of 3 × 263 entries; L_foot: 0.25 on one of
        # the 4 frames × 3 velocity channels of the contact joint
        got = float(M.aux_losses(out, x0, valid, mean, std, 1.0, 0.0))
        self.assertAlmostEqual(got, 0.5 / (3 * 263), places=7)
        got = float(M.aux_losses(out, x0, valid, mean, std, 0.0, 1.0))
        self.assertAlmostEqual(got, 0.25 / 12, places=7)
        valid[0, 2] = 0.0                                       # a padded frame counts for neither
        self.assertEqual(float(M.aux_losses(out, x0, valid, mean, std, 1.0, 1.0)), 0.0)


if __name__ == "__main__":
    unittest.main(verbosity=2)
