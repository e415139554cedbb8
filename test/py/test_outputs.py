"""Output files checked with numpy and json: results.npy (MDM's dict),
features.npy, joints.json, written by build/test_tools/write_outputs; the
atomic-write guarantees on failure; and the `multiact` CLI's argument errors."""
import json
import os
import resource
import shutil
import signal
import subprocess
import tempfile
import unittest

import numpy as np

BUILD = os.environ.get("MA_BUILD", "build")
TOOL = os.path.join(BUILD, "test_tools", "write_outputs")
CLI = os.path.join(BUILD, "multiact")

S, R, T = 3, 2, 7
N = S * R
PROMPTS = [
    "a person walks backward while waving his right hand",
    "une personne saute « vite » 🦘",
    "человек says \"hi\" \\ back",
]


def expected_joints():
    i = np.arange(N * T * 22 * 3, dtype=np.int64)
    return (((i * 7919) % 2001 - 1000).astype(np.float32) / np.float32(256)).reshape(N, T, 22, 3)


def expected_features():
    i = np.arange(N * T * 263, dtype=np.int64)
    return (((i * 104729) % 4001 - 2000).astype(np.float32) / np.float32(512)).reshape(N, T, 263)


def leftovers(d):
    return [n for n in os.listdir(d) if ".tmp." in n]


class OutputFiles(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not os.path.exists(TOOL):
            raise AssertionError("%s missing: build it with `make %s`" % (TOOL, TOOL))
        cls.dir = tempfile.mkdtemp(prefix="ma_outputs_")
        p = subprocess.run([TOOL, cls.dir], capture_output=True, text=True)
        if p.returncode != 0:
            raise AssertionError("write_outputs failed: " + p.stderr)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def test_results_npy_is_mdm_dict(self):
        d = np.load(os.path.join(self.dir, "results.npy"), allow_pickle=True).item()
        self.assertIsInstance(d, dict)
        self.assertEqual(list(d.keys()), ["motion", "text", "lengths", "num_samples", "num_repetitions"])
        m = d["motion"]
        self.assertIsInstance(m, np.ndarray)
        self.assertEqual(m.dtype, np.float32)
        self.assertEqual(m.shape, (N, 22, 3, T))
        self.assertTrue(m.flags["C_CONTIGUOUS"])
        want = expected_joints().transpose(0, 2, 3, 1)  # [N,T,22,3] -> [N,22,3,T]
        self.assertTrue(np.array_equal(m, want))
        plain = np.load(os.path.join(self.dir, "joints_plain.npy"))
        self.assertTrue(np.array_equal(m, plain.transpose(0, 2, 3, 1)))
        self.assertIsInstance(d["text"], list)
        self.assertEqual(d["text"], [PROMPTS[r % S] for r in range(N)])
        self.assertEqual(d["lengths"].dtype, np.int64)
        self.assertEqual(d["lengths"].shape, (N,))
        self.assertEqual(d["lengths"].tolist(), [T - (r % 3) for r in range(N)])
        self.assertIs(type(d["num_samples"]), int)
        self.assertIs(type(d["num_repetitions"]), int)
        self.assertEqual((d["num_samples"], d["num_repetitions"]), (S, R))

    def test_side_files(self):
        with open(os.path.join(self.dir, "results.txt"), encoding="utf-8") as f:
            self.assertEqual(f.read(), "\n".join(PROMPTS[r % S] for r in range(N)))
        with open(os.path.join(self.dir, "results_len.txt")) as f:
            self.assertEqual(f.read(), "\n".join(str(T - (r % 3)) for r in range(N)))

    def test_features_npy(self):
        a = np.load(os.path.join(self.dir, "features.npy"))
        self.assertEqual(a.dtype, np.float32)
        self.assertTrue(np.array_equal(a, expected_features()))

    def test_joints_json(self):
        with open(os.path.join(self.dir, "joints.json"), encoding="utf-8") as f:
            doc = json.load(f)
        self.assertEqual(doc["fps"], 20)
        self.assertEqual(doc["n_frames"], T)
        self.assertEqual(len(doc["joint_names"]), 22)
        self.assertEqual(doc["joint_names"][0], "pelvis")
        self.assertEqual(doc["joint_names"][15], "head")
        self.assertEqual(len(doc["samples"]), N)
        want = expected_joints()
        for r, s in enumerate(doc["samples"]):
            self.assertEqual(s["prompt"], PROMPTS[r % S])
            self.assertEqual(s["seed"], 10 + r)
            got = np.array(s["joints"], dtype=np.float64)
            self.assertEqual(got.shape, (T, 22, 3))
            self.assertTrue(np.array_equal(got.astype(np.float32), want[r]))

    def test_no_temporary_files_left(self):
        self.assertEqual(leftovers(self.dir), [])


class FailedWrites(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="ma_fail_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_folder_under_a_file(self):
        blocker = os.path.join(self.tmp, "file")
        open(blocker, "w").close()
        p = subprocess.run([TOOL, os.path.join(blocker, "out")], capture_output=True, text=True)
        self.assertEqual(p.returncode, 1)
        self.assertIn("cannot create", p.stderr)
        self.assertIn(os.path.join(blocker, "out", "results.npy"), p.stderr)
        self.assertEqual(os.listdir(self.tmp), ["file"])

    def test_disk_full_mid_write_leaves_nothing(self):
        # A 4 KiB file-size limit makes write() fail inside results.npy.
        def limit():
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

        p = subprocess.run([TOOL, self.tmp], capture_output=True, text=True, preexec_fn=limit)
        self.assertEqual(p.returncode, 1)
        self.assertIn("cannot write", p.stderr)
        self.assertIn("results.npy", p.stderr)
        self.assertEqual(os.listdir(self.tmp), [])

    def test_rename_failure_keeps_earlier_files_whole(self):
        os.mkdir(os.path.join(self.tmp, "joints.json"))  # rename onto a folder fails
        p = subprocess.run([TOOL, self.tmp], capture_output=True, text=True)
        self.assertEqual(p.returncode, 1)
        self.assertIn("joints.json", p.stderr)
        self.assertEqual(leftovers(self.tmp), [])
        d = np.load(os.path.join(self.tmp, "results.npy"), allow_pickle=True).item()
        self.assertEqual(d["motion"].shape, (N, 22, 3, T))


def run_cli(*args):
    if not os.path.exists(CLI):
        raise AssertionError("%s missing: build it with `make cli`" % CLI)
    return subprocess.run([CLI, *args], capture_output=True, text=True)


class CommandLine(unittest.TestCase):
    def test_help(self):
        p = run_cli("--help")
        self.assertEqual(p.returncode, 0)
        for cmd in ("generate", "tokens", "info"):
            self.assertIn(cmd, p.stdout)
        p = run_cli("generate", "--help")
        self.assertEqual(p.returncode, 0)
        for opt in ("--prompt", "--frames", "--seconds", "--seed", "--samples", "--guidance", "--threads", "--out"):
            self.assertIn(opt, p.stdout)

    def test_bad_arguments(self):
        cases = [
            (["generate", "--frobnicate"], "unknown option '--frobnicate'"),
            (["generate", "--frames", "abc", "hi"], "--frames"),
            (["generate", "--frames", "0", "hi"], "1..196"),
            (["generate", "--frames", "197", "hi"], "1..196"),
            (["generate", "--seconds", "20", "hi"], "--seconds"),
            (["generate", "--samples", "-1", "hi"], "--samples"),
            (["generate", "--frames"], "needs a value"),
            (["generate", "--guidance", "nan", "hi"], "--guidance"),
            (["wibble"], "unknown command 'wibble'"),
        ]
        for args, msg in cases:
            with self.subTest(args=args):
                p = run_cli(*args)
                self.assertEqual(p.returncode, 2, p.stderr)
                self.assertIn(msg, p.stderr)

    def test_missing_model(self):
        p = run_cli("generate", "--model", "/nonexistent/m.mact", "--out", "/tmp/x", "a person waves")
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("/nonexistent/m.mact", p.stderr)
        p = run_cli("info", "--model", "/nonexistent/m.mact")
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("/nonexistent/m.mact", p.stderr)


if __name__ == "__main__":
    unittest.main()
