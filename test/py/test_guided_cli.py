"""`multiact generate` with guidance modes and the attention export, on the
small random-weight twin (test_outputs.small_twin): the exported arrays'
shapes and rows, the heatmap PNGs, backbone vs fixed on the same seed, and
command-line errors (exit 2, a message, nothing written)."""
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np

from test_outputs import CLI, png_size, small_twin

PROMPT = "a person walks forward and raises both arms"
# [CLS] a person walks forward and raises both arms [SEP]
PIECES = ["[CLS]", "a", "person", "walks", "forward", "and", "raises", "both", "arms", "[SEP]"]
ARMS = PIECES.index("arms")
T = 24
STEPS = 50  # the twin's diffusion steps
LAYERS = 8  # the small twin's decoder layers


def run(*args):
    return subprocess.run([CLI, *args], capture_output=True, text=True)


class GuidedCLI(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not os.path.exists(CLI):
            raise AssertionError("%s missing: build it with `make cli`" % CLI)
        cls.tmp = tempfile.mkdtemp(prefix="multiact_guided_cli_")
        cls.model = small_twin(cls.tmp)
        common = ["--model", cls.model, "--frames", str(T), "--samples", "2", "--seed", "5", "--threads", "2",
                  "--no-render"]
        d = lambda name: os.path.join(cls.tmp, name)
        cls.plain = run("generate", *common, "--out", d("plain"), PROMPT)
        cls.back = run("generate", *common, "--mode", "backbone", "--attention-out", d("back_att"),
                       "--attention-layer", "4", "--out", d("back"), PROMPT)
        # The twin's attention is near-uniform and its gradients tiny (random weights): a large
        # eta makes the edit measurable (max |feature change| ~5e-7 against ~1 here).
        cls.fixed = run("generate", "--model", cls.model, "--frames", str(T), "--samples", "2", "--seed", "5",
                        "--threads", "2", "--mode", "fixed", "--word", "arms", "--layer", "4", "--tstop", "46",
                        "--eta", "1000", "--attention-out", d("fixed_att"), "--attention-layer", "4",
                        "--attention-steps", "10,49,48", "--out", d("fixed"), PROMPT)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def path(self, *p):
        return os.path.join(self.tmp, *p)

    def test_runs_succeeded_and_summary_names_theta(self):
        for p in (self.plain, self.back, self.fixed):
            self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("mode     backbone (no guidance)", self.back.stdout)
        self.assertIn("theta = (token %d 'arms', layer 4, tstop 46), guiding t = 49..47; phi = (eta 1000, iters 18)"
                      % ARMS, self.fixed.stdout)
        self.assertIn("attention layer 4, 3 steps (t = 49..10)", self.fixed.stdout)
        self.assertIn("attention layer 4, 50 steps (t = 49..0)", self.back.stdout)

    def test_export_files_and_shapes(self):
        n_tok = len(PIECES)
        for sub, k, png in (("back_att", STEPS, False), ("fixed_att", 3, True)):
            names = sorted(os.listdir(self.path(sub)))
            want = ["attention_s00.npy", "attention_s01.npy", "steps.txt", "tokens.txt"]
            if png:
                want = sorted(want + ["attention_s00.png", "attention_s01.png"])
            self.assertEqual(names, want)
            for s in (0, 1):
                a = np.load(self.path(sub, "attention_s%02d.npy" % s))
                self.assertEqual(a.dtype, np.float32)
                self.assertEqual(a.shape, (k, T, n_tok))
            with open(self.path(sub, "tokens.txt"), encoding="utf-8") as f:
                self.assertEqual(f.read().split("\n")[:-1], PIECES)
        with open(self.path("back_att", "steps.txt")) as f:
            self.assertEqual([int(x) for x in f.read().split()], list(range(49, -1, -1)))
        with open(self.path("fixed_att", "steps.txt")) as f:
            self.assertEqual([int(x) for x in f.read().split()], [49, 48, 10])

    def test_rows_are_distributions_over_the_real_tokens(self):
        for sub in ("back_att", "fixed_att"):
            for s in (0, 1):
                a = np.load(self.path(sub, "attention_s%02d.npy" % s)).astype(np.float64)
                self.assertTrue(np.all(a >= 0) and np.all(a <= 1))
                self.assertLessEqual(np.abs(a.sum(axis=2) - 1).max(), 1e-5)

    def test_attention_export_does_not_change_the_motion(self):
        a = np.load(self.path("plain", "features.npy"))
        b = np.load(self.path("back", "features.npy"))
        self.assertTrue(np.array_equal(a, b))

    def test_fixed_guidance_moves_the_motion_and_the_guided_token(self):
        b = np.load(self.path("back", "features.npy"))
        f = np.load(self.path("fixed", "features.npy"))
        self.assertEqual(b.shape, f.shape)
        # Same seed, same noise: the runs are bit-identical (see the test above) unless guidance acts.
        diff = np.abs(b - f).max()
        self.assertGreater(diff, 1e-7)
        # Both runs start from the same x_T; at t = 49 the guided map is taken after guidance.
        for s in (0, 1):
            ab = np.load(self.path("back_att", "attention_s%02d.npy" % s))[0]
            af = np.load(self.path("fixed_att", "attention_s%02d.npy" % s))[0]
            self.assertGreater(af[:, ARMS].mean(), ab[:, ARMS].mean())

    def test_heatmap_pngs(self):
        out = self.path("png_att")
        p = run("generate", "--model", self.model, "--frames", "30", "--threads", "2", "--attention-out", out,
                "--attention-steps", "49", "--out", self.path("png"), PROMPT)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("attention layer 5, 1 step (t = 49)", p.stdout)
        w1, h1 = png_size(os.path.join(out, "attention_s00.png"))
        # One panel: 30 frames x 8 px wide (480 / 30, at most 8), 10 tokens x 16 px tall, plus labels and the bar.
        self.assertGreater(w1, 30 * 8)
        self.assertLess(w1, 30 * 8 + 200)
        self.assertGreater(h1, 10 * 16)
        self.assertLess(h1, 10 * 16 + 80)
        p = run("generate", "--model", self.model, "--frames", "30", "--threads", "2", "--attention-out", out,
                "--attention-steps", "49,48,47,46", "--out", self.path("png"), PROMPT)
        self.assertEqual(p.returncode, 0, p.stderr)
        w4, h4 = png_size(os.path.join(out, "attention_s00.png"))
        self.assertGreater(w4, 4 * 30 * 4)  # a row of four smaller panels, 4 px per frame
        self.assertLess(h4, h1)
        self.assertEqual(np.load(os.path.join(out, "attention_s00.npy")).shape, (4, 30, len(PIECES)))

    def test_aande_and_several_tokens(self):
        p = run("generate", "--model", self.model, "--frames", "16", "--threads", "2", "--no-render", "--mode",
                "aande", "--token", "6,8", "--aande-scale", "2", "--out", self.path("aande"), PROMPT)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("aande (Attend-and-Excite*), tokens 6 'raises', 8 'arms'; all 8 layers, steps t = 49..25",
                      p.stdout)
        p = run("generate", "--model", self.model, "--frames", "16", "--threads", "2", "--no-render", "--mode",
                "fixed", "--token", "6", "--token", "8", "--out", self.path("multi"), PROMPT)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("theta = (tokens 6 'raises', 8 'arms', layer 5, tstop 47)", p.stdout)

    def test_errors_exit_2_with_a_message_and_write_nothing(self):
        m = ["--model", self.model, "--frames", "8"]
        cases = [
            (["--mode", "multiact"], "needs --paramgate"),
            (["--mode", "wibble"], "'wibble' is not one of backbone, fixed, aande"),
            (["--mode", "fixed"], "needs the token to guide"),
            (["--mode", "fixed", "--word", "jumps"], "--word 'jumps' is not a word of the prompt"),
            (["--mode", "fixed", "--word", "arm"], "--word 'arm' is not a word"),
            (["--mode", "fixed", "--word", "both arms"], "is not a word"),
            (["--mode", "fixed", "--word", "arms", "--token", "3"], "--token or --word, not both"),
            (["--mode", "fixed", "--token", "10"], "--token 10 is outside 0..9"),
            (["--mode", "fixed", "--token", "3,3"], "given twice"),
            (["--mode", "fixed", "--token", "3,"], "empty item"),
            (["--mode", "fixed", "--token", "1,2,3,4,5,6,7,8,9"], "at most 8"),
            (["--mode", "fixed", "--word", "arms", "--layer", "8"], "--layer 8 is outside 0..7"),
            (["--mode", "fixed", "--word", "arms", "--layer", "-1"], "--layer"),
            (["--mode", "fixed", "--word", "arms", "--tstop", "50"], "--tstop 50 is outside -1..49"),
            (["--mode", "fixed", "--word", "arms", "--eta", "-1"], "--eta"),
            (["--mode", "fixed", "--word", "arms", "--iters", "5000"], "--iters"),
            (["--mode", "fixed", "--word", "arms", "--aande-scale", "3"], "--aande-scale needs --mode aande"),
            (["--mode", "aande", "--word", "arms", "--layer", "3"], "need --mode fixed"),
            (["--word", "arms"], "need --mode fixed or --mode aande"),
            (["--attention-layer", "3"], "need --attention-out"),
            (["--attention-out", self.path("e_att"), "--attention-layer", "8"], "--attention-layer 8 is outside 0..7"),
            (["--attention-out", self.path("e_att"), "--attention-steps", "50"], "step 50 is outside 0..49"),
            (["--attention-out", self.path("e_att"), "--attention-steps", "3,4,3"], "step 3 given twice"),
        ]
        for args, msg in cases:
            with self.subTest(args=args):
                p = run("generate", *m, *args, "--out", self.path("e_out"), PROMPT)
                self.assertEqual(p.returncode, 2, p.stderr)
                self.assertIn(msg, p.stderr)
                self.assertFalse(os.path.exists(self.path("e_out")))
                self.assertFalse(os.path.exists(self.path("e_att")))

    def test_help_lists_the_guidance_options(self):
        p = run("generate", "--help")
        self.assertEqual(p.returncode, 0)
        for opt in ("--mode", "--token", "--word", "--layer", "--tstop", "--eta", "--iters", "--aande-scale",
                    "--attention-out", "--attention-layer", "--attention-steps"):
            self.assertIn(opt, p.stdout)


if __name__ == "__main__":
    unittest.main()
