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

BUILD = os.environ.get("MULTIACT_BUILD", "build")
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
        cls.dir = tempfile.mkdtemp(prefix="multiact_outputs_")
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
        self.tmp = tempfile.mkdtemp(prefix="multiact_fail_")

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

    def test_output_folder_checked_before_generating(self):
        with tempfile.NamedTemporaryFile() as f:
            p = run_cli("generate", "--out", os.path.join(f.name, "sub"), "a person waves")
        self.assertEqual(p.returncode, 1)
        self.assertIn("--out", p.stderr)
        self.assertIn("Not a directory", p.stderr)

    def test_missing_model(self):
        p = run_cli("generate", "--model", "/nonexistent/m.mact", "--out", "/tmp/x", "a person waves")
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("/nonexistent/m.mact", p.stderr)
        p = run_cli("info", "--model", "/nonexistent/m.mact")
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("/nonexistent/m.mact", p.stderr)


if __name__ == "__main__":
    unittest.main()


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PY = "/usr/bin/python3"


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def small_twin(tmp):
    """A small random-weight MDM + DistilBERT twin (8 decoder layers, latent 64)
    from weights_converter, converted to tmp/small.mact; returns its path."""
    twin = os.path.join(tmp, "twin")
    conv = os.path.join(ROOT, "weights_converter")
    subprocess.run([PY, os.path.join(conv, "twins.py"), "--out", twin, "--size", "small", "--seed", "1",
                    "--what", "mdm,bert,stats"], check=True, capture_output=True)
    model = os.path.join(tmp, "small.mact")
    subprocess.run([PY, os.path.join(conv, "convert.py"), "mdm", "--mdm",
                    os.path.join(twin, "mdm", "model000600000.pt"), "--bert",
                    os.path.join(twin, "distilbert-base-uncased"), "--mean",
                    os.path.join(twin, "HumanML3D", "Mean.npy"), "--std",
                    os.path.join(twin, "HumanML3D", "Std.npy"), "-o", model], check=True, capture_output=True)
    return model


class EndToEnd(unittest.TestCase):
    """`multiact generate` on a small random-weight twin (weights_converter)."""

    @classmethod
    def setUpClass(cls):
        if not os.path.exists(CLI):
            raise AssertionError("%s missing: build it with `make cli`" % CLI)
        cls.tmp = tempfile.mkdtemp(prefix="multiact_e2e_")
        cls.model = small_twin(cls.tmp)
        cls.out = os.path.join(cls.tmp, "out", "nested")
        cls.T = 24
        cls.prompt = "a person walks backward while waving his right hand"
        cls.proc = subprocess.run([CLI, "generate", "--model", cls.model, "--frames", str(cls.T), "--samples", "2",
                                  "--seed", "7", "--threads", "2", "--out", cls.out, "--prompt", cls.prompt],
                                 capture_output=True, text=True)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_summary_and_files(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        self.assertIn("24 frames (1.20 s at 20 fps), 2 samples, seeds 7..8", self.proc.stdout)
        names = sorted(os.listdir(self.out))
        self.assertEqual(names, ["features.npy", "filmstrip.png", "joints.json", "results.npy", "results.txt",
                                 "results_len.txt", "sample00.bvh", "sample00.gif", "sample01.bvh", "sample01.gif"])

    def test_results_match_features_through_torch_recover_from_ric(self):
        import sys
        sys.path.insert(0, os.path.join(ROOT, "test", "ref"))
        import torch
        from gen_motion import recover_from_ric
        d = np.load(os.path.join(self.out, "results.npy"), allow_pickle=True).item()
        self.assertEqual(d["motion"].shape, (2, 22, 3, self.T))
        self.assertEqual(d["text"], [self.prompt] * 2)
        self.assertEqual(d["lengths"].tolist(), [self.T] * 2)
        self.assertEqual((d["num_samples"], d["num_repetitions"]), (2, 1))
        feat = np.load(os.path.join(self.out, "features.npy"))
        self.assertEqual(feat.shape, (2, self.T, 263))
        with torch.no_grad():
            ref = recover_from_ric(torch.from_numpy(feat), 22).numpy()  # [2,T,22,3]
        err = np.abs(d["motion"] - ref.transpose(0, 2, 3, 1)).max()
        self.assertLessEqual(err, 1e-5)
        with open(os.path.join(self.out, "joints.json"), encoding="utf-8") as f:
            doc = json.load(f)
        self.assertEqual([s["seed"] for s in doc["samples"]], [7, 8])
        got = np.array([s["joints"] for s in doc["samples"]], dtype=np.float32)
        self.assertTrue(np.array_equal(got.transpose(0, 2, 3, 1), d["motion"]))

    def test_pictures(self):
        self.assertEqual(png_size(os.path.join(self.out, "filmstrip.png")), (6 * 240, 2 * 320))
        with open(os.path.join(self.out, "sample00.gif"), "rb") as f:
            gif = f.read()
        self.assertEqual(gif[:6], b"GIF89a")
        self.assertIn(b"NETSCAPE2.0", gif)
        self.assertEqual(gif.count(b"\x21\xf9\x04\x04\x05\x00"), self.T)  # one 5 cs frame each
        try:
            from PIL import Image  # Debian package python3-pil
        except ImportError:
            return
        with Image.open(os.path.join(self.out, "sample01.gif")) as im:
            self.assertEqual(im.n_frames, self.T)
            self.assertEqual(im.size, (256, 320))
            self.assertEqual(im.info.get("duration"), 50)
            self.assertEqual(im.info.get("loop"), 0)

    def test_ctrl_c_cancels_and_writes_nothing(self):
        out = os.path.join(self.tmp, "cancelled")
        # Enough work (~7 s) that the signal lands mid-denoising, not after it (4 samples took < 1.5 s).
        p = subprocess.Popen([CLI, "generate", "--model", self.model, "--frames", "196", "--samples", "16",
                              "--threads", "1", "--out", out, "a person jumps"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        import time
        time.sleep(1.5)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
        self.assertEqual(p.returncode, 130, err)
        self.assertIn("cancelled", err)
        self.assertFalse(os.path.exists(out))
