"""`multiact generate --mode stmc|onetext|singletrack` on the small random-weight
twin (test_outputs.small_twin): the files of a timeline longer than 196 frames,
their shapes and texts, the filmstrip with its strip, the same timeline given
by --at and by --timeline FILE, onetext's 196-frame cap, and command-line errors
(exit 2, a message naming the problem, nothing written)."""
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np

from test_outputs import CLI, png_size, small_twin

AT = ["0:5 a person walks forward", "3:8 a person waves his right hand", "5:10.5 a person jumps"]
FILE = ("a person walks forward # 0 # 5 # legs\n"
        "a person waves his right hand # 3 # 8 # right hand\n"
        "a person jumps # 5 # 10.5 # legs\n")
T = 210  # 10.5 s


def run(*args):
    return subprocess.run([CLI, *args], capture_output=True, text=True)


class TimelineCLI(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not os.path.exists(CLI):
            raise AssertionError("%s missing: build it with `make cli`" % CLI)
        cls.tmp = tempfile.mkdtemp(prefix="multiact_timeline_cli_")
        cls.model = small_twin(cls.tmp)
        cls.common = ["--model", cls.model, "--seed", "3", "--threads", "2"]
        ats = [x for a in AT for x in ("--at", a)]
        cls.at = run("generate", *cls.common, *ats, "--samples", "2", "--out", cls.d("at"))
        with open(cls.d("tl.txt"), "w") as f:
            f.write(FILE)
        cls.file = run("generate", *cls.common, "--mode", "stmc", "--timeline", cls.d("tl.txt"), "--samples", "2",
                       "--no-render", "--out", cls.d("file"))
        cls.one = run("generate", *cls.common, "--mode", "onetext", *ats, "--no-render", "--out", cls.d("one"))

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @classmethod
    def d(cls, name):
        return os.path.join(cls.tmp, name)

    def test_files_of_the_whole_timeline(self):
        self.assertEqual(self.at.returncode, 0, self.at.stderr)
        self.assertIn("timeline stmc: 3 intervals, 210 frames", self.at.stdout)
        self.assertIn("6 crops (3 transitions) of 115 frames", self.at.stdout)
        feats = np.load(self.d("at/features.npy"))
        self.assertEqual(feats.shape, (2, T, 263))
        res = np.load(self.d("at/results.npy"), allow_pickle=True).item()
        self.assertEqual(res["motion"].shape, (2, 22, 3, T))
        self.assertEqual(list(res["lengths"]), [T, T])
        self.assertEqual(res["text"][0], " | ".join(a.split(" ", 1)[1] for a in AT))
        for name in ("sample00.bvh", "sample01.bvh", "sample00.gif", "joints.json"):
            self.assertTrue(os.path.exists(self.d("at/" + name)), name)
        w, h = png_size(self.d("at/filmstrip.png"))
        self.assertEqual(w, 7 * 240)          # 210 frames: 7 key frames
        self.assertGreater(h, 2 * 320 + 5 * 22)  # two samples and the five part rows
        self.assertTrue(np.all(np.isfinite(feats)))
        self.assertGreater(np.abs(feats[0] - feats[1]).max(), 0)  # seeds 3 and 4

    def test_file_form_matches_at_form(self):
        self.assertEqual(self.file.returncode, 0, self.file.stderr)
        a = np.load(self.d("at/features.npy"))
        b = np.load(self.d("file/features.npy"))
        self.assertTrue(np.array_equal(a, b))  # same timeline (guessed parts = given parts), same seeds

    def test_onetext_is_one_crop_of_at_most_196_frames(self):
        self.assertEqual(self.one.returncode, 0, self.one.stderr)
        self.assertIn("1 crops (0 transitions) of 196 frames", self.one.stdout)
        res = np.load(self.d("one/results.npy"), allow_pickle=True).item()
        self.assertEqual(res["motion"].shape, (1, 22, 3, 196))
        self.assertEqual(res["text"][0],
                         "a person walks forward and then a person jumps while a person waves his right hand")

    def test_errors(self):
        cases = [
            (["--at", "0:4 walk", "--at", "3:6 jump"], "both drive the legs from 3.00 s to 4.00 s"),
            (["--at", "0:4 walk # tail"], "unknown body part 'tail'"),
            (["--at", "2:2 walk"], "empty"),
            (["--at", "0:4 walk", "--at", "5:8 jump"], "no interval covers 4.00 s to 5.00 s"),
            (["--at", "0:12 walk"], "crop of 240 frames"),
            (["--at", "0:4 walk", "--frames", "40"], "--frames/--seconds does not apply"),
            (["--at", "0:4 walk", "a prompt"], "a prompt does not apply"),
            (["--mode", "stmc"], "needs the timeline"),
            (["--at", "0:4 walk", "--mode", "fixed"], "need --mode stmc, onetext or singletrack"),
            (["--timeline", self.d("missing.txt")], "cannot read"),
        ]
        for args, msg in cases:
            out = self.d("err")
            r = run("generate", *self.common, *args, "--out", out)
            self.assertIn(r.returncode, (1, 2), args)
            self.assertIn(msg, r.stderr, args)
            self.assertFalse(os.path.exists(out), args)


if __name__ == "__main__":
    unittest.main()
