"""ParamGate rules files (.mact) between the C++ library and weights_converter/mact.py:
build/test_tools/paramgate_rules writes rules that mact.py reads with the values
the tool's formula gives, mact.py rewrites them byte for byte, the library
reads rules that mact.py writes, refuses a model and a corrupted file, and the
shipped models/paramgate*.mact are bound to models/demo.mact by its hash."""
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
import zlib

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "weights_converter"))
import mact  # noqa: E402

BUILD = os.environ.get("MULTIACT_BUILD", "build")
TOOL = os.path.join(BUILD, "test_tools", "paramgate_rules")

PROMPTS = [
    "a person walks backward while waving his right hand",
    "une personne saute « vite » 🦘",
    "",
    "человек says \"hi\" \\ back",
    "someone jumps",
]
LAYERS = [2, 5, 7]
DIM = 24


def expected_emb():
    k = np.arange(len(PROMPTS) * DIM, dtype=np.int64)
    return ((k * 37 % 201 - 100).astype(np.float32) / np.float32(64)).reshape(len(PROMPTS), DIM)


def rules_metadata(model_hash=0x8000000000000001, token_mode=1, keep=True, eta=0.375, iters=18, layers=LAYERS,
                   steps=(48, 47, 46, -1), kappa=(-1.5, 0.25, 0.25), dim=DIM, prompts=PROMPTS, arch="multiact_paramgate",
                   step_rule=None):
    """The rules' metadata in the order and with the types docs/paramgate_format.md gives; a step rule
    makes it a version-2 file."""
    meta = {
        "general.architecture": arch,
        "paramgate.version": ("u32", 1 if step_rule is None else 2),
        "paramgate.model_hash": ("u64", model_hash),
        "paramgate.token_mode": ("u32", token_mode),
        "paramgate.keep_backbone": keep,
        "paramgate.eta": float(eta),
        "paramgate.iters": ("u32", iters),
        "paramgate.layers": np.array(layers, dtype=np.int32),
        "paramgate.steps": np.array(steps, dtype=np.int32),
        "paramgate.kappa": np.array(kappa, dtype=np.float32),
        "paramgate.dim": ("u32", dim),
        "paramgate.ref_layers": np.array([layers[r % len(layers)] for r in range(len(prompts))], dtype=np.int32),
        "paramgate.ref_prompts": list(prompts),
    }
    if step_rule is not None:
        meta["paramgate.step_rule"] = ("u32", step_rule)
    return meta


def f32_bits(x):
    return struct.unpack("<I", struct.pack("<f", x))[0]


def container_hash(path):
    """multiact_model_info.file_hash: FNV-1a 64 of the container's CRC (u32) and size (u64), little-endian."""
    with open(path, "rb") as f:
        head = f.read(64)
    size, = struct.unpack_from("<Q", head, 48)
    crc, = struct.unpack_from("<I", head, 56)
    h = 0xcbf29ce484222325
    for b in struct.pack("<IQ", crc, size):
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


class RulesFiles(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not os.path.exists(TOOL):
            raise AssertionError("%s missing: build it with `make %s`" % (TOOL, TOOL))
        cls.dir = tempfile.mkdtemp(prefix="multiact_paramgate_")
        cls.cpp = os.path.join(cls.dir, "cpp.mact")
        p = subprocess.run([TOOL, "write", cls.cpp], capture_output=True, text=True)
        if p.returncode != 0:
            raise AssertionError("paramgate_rules write failed: " + p.stderr)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def dump(self, path):
        p = subprocess.run([TOOL, "dump", path], capture_output=True, text=True)
        return p.returncode, (json.loads(p.stdout) if p.returncode == 0 else p.stderr)

    def test_python_reads_cpp_rules(self):
        meta, arrays, storages = mact.read_mact(self.cpp)
        want = rules_metadata()
        self.assertEqual(list(meta.keys()), list(want.keys()))
        with open(self.cpp, "rb") as f:
            types = {k: (t, e) for k, t, e, _ in mact.parse_mact(f.read())["kv"]}
        self.assertEqual(types["paramgate.model_hash"], (mact.KV_U64, None))
        self.assertEqual(types["paramgate.keep_backbone"], (mact.KV_BOOL, None))
        self.assertEqual(types["paramgate.eta"], (mact.KV_F32, None))
        self.assertEqual(types["paramgate.layers"], (mact.KV_ARR, mact.KV_I32))
        self.assertEqual(types["paramgate.kappa"], (mact.KV_ARR, mact.KV_F32))
        self.assertEqual(types["paramgate.ref_prompts"], (mact.KV_ARR, mact.KV_STR))
        self.assertEqual(meta["general.architecture"], "multiact_paramgate")
        self.assertEqual(meta["paramgate.version"], 1)
        self.assertEqual(meta["paramgate.model_hash"], 0x8000000000000001)
        self.assertEqual(meta["paramgate.token_mode"], 1)
        self.assertIs(meta["paramgate.keep_backbone"], True)
        self.assertEqual(meta["paramgate.eta"], 0.375)
        self.assertEqual(meta["paramgate.iters"], 18)
        self.assertEqual(meta["paramgate.layers"].tolist(), LAYERS)
        self.assertEqual(meta["paramgate.steps"].tolist(), [48, 47, 46, -1])
        self.assertEqual(meta["paramgate.kappa"].tolist(), [-1.5, 0.25, 0.25])
        self.assertEqual(meta["paramgate.dim"], DIM)
        self.assertEqual(meta["paramgate.ref_layers"].tolist(), [2, 5, 7, 2, 5])
        self.assertEqual(meta["paramgate.ref_prompts"], PROMPTS)
        self.assertEqual(storages, {"paramgate.ref_emb": "f16"})
        self.assertEqual(arrays["paramgate.ref_emb"].shape, (len(PROMPTS), DIM))
        self.assertTrue(np.array_equal(arrays["paramgate.ref_emb"], expected_emb()))

    def test_python_writer_rewrites_cpp_rules_byte_for_byte(self):
        out = os.path.join(self.dir, "py.mact")
        mact.write_mact(out, rules_metadata(), [("paramgate.ref_emb", expected_emb(), "f16")])
        with open(out, "rb") as a, open(self.cpp, "rb") as b:
            self.assertEqual(a.read(), b.read())

    def test_cpp_reads_python_rules(self):
        out = os.path.join(self.dir, "other.mact")
        emb = expected_emb()[:3] * np.float32(-0.5)
        prompts = ["one", "twó", "three"]
        mact.write_mact(out, rules_metadata(model_hash=12345, token_mode=0, keep=False, eta=20.0, iters=0, layers=[4],
                                            steps=[30], kappa=[], dim=DIM, prompts=prompts),
                        [("paramgate.ref_emb", emb, "f16")])
        rc, d = self.dump(out)
        self.assertEqual(rc, 0, d)
        self.assertEqual(d["model_hash"], "%016x" % 12345)
        self.assertEqual((d["token_mode"], d["keep_backbone"], d["iters"]), (0, False, 0))
        self.assertEqual(d["eta_bits"], f32_bits(20.0))
        self.assertEqual((d["layers"], d["steps"], d["kappa_bits"]), ([4], [30], []))
        self.assertEqual(d["ref_layers"], [4, 4, 4])
        self.assertEqual([bytes.fromhex(h).decode("utf-8") for h in d["ref_prompts_hex"]], prompts)
        self.assertEqual(d["ref_emb_f16"], emb.astype("<f2").view("<u2").reshape(-1).tolist())

    def test_version_2_step_rule_both_ways(self):
        # The C++ writer's normalized rules: version 2, the key last before the tensor, bytes that
        # mact.py writes the same; mact.py's version-2 file read back by the library.
        cpp2 = os.path.join(self.dir, "cpp2.mact")
        p = subprocess.run([TOOL, "write2", cpp2], capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        meta, _, _ = mact.read_mact(cpp2)
        self.assertEqual(list(meta.keys()), list(rules_metadata(step_rule=1).keys()))
        self.assertEqual((meta["paramgate.version"], meta["paramgate.step_rule"]), (2, 1))
        py2 = os.path.join(self.dir, "py2.mact")
        mact.write_mact(py2, rules_metadata(step_rule=1), [("paramgate.ref_emb", expected_emb(), "f16")])
        with open(py2, "rb") as a, open(cpp2, "rb") as b:
            self.assertEqual(a.read(), b.read())
        for path, rule in ((self.cpp, 0), (cpp2, 1)):
            rc, d = self.dump(path)
            self.assertEqual(rc, 0, d)
            self.assertEqual(d["step_rule"], rule)
        bad = os.path.join(self.dir, "rule7.mact")
        mact.write_mact(bad, rules_metadata(step_rule=7), [("paramgate.ref_emb", expected_emb(), "f16")])
        rc, msg = self.dump(bad)
        self.assertEqual(rc, 1)
        self.assertIn("step_rule 7 unknown", msg)

    def test_cpp_round_trip_through_its_dump(self):
        rc, d = self.dump(self.cpp)
        self.assertEqual(rc, 0, d)
        self.assertEqual(d["kappa_bits"], [f32_bits(k) for k in (-1.5, 0.25, 0.25)])
        self.assertEqual([bytes.fromhex(h).decode("utf-8") for h in d["ref_prompts_hex"]], PROMPTS)
        self.assertEqual(d["ref_emb_f16"], expected_emb().astype("<f2").view("<u2").reshape(-1).tolist())

    def test_cpp_refuses_a_model_and_a_corrupted_file(self):
        out = os.path.join(self.dir, "model_like.mact")
        mact.write_mact(out, rules_metadata(arch="mdm_trans_dec"), [("paramgate.ref_emb", expected_emb(), "f16")])
        rc, msg = self.dump(out)
        self.assertEqual(rc, 1)
        self.assertIn('not a ParamGate rules file: general.architecture is "mdm_trans_dec"', msg)
        with open(self.cpp, "rb") as f:
            b = bytearray(f.read())
        b[len(b) // 2] ^= 0x10
        bad = os.path.join(self.dir, "flipped.mact")
        with open(bad, "wb") as f:
            f.write(b)
        rc, msg = self.dump(bad)
        self.assertEqual(rc, 1)
        self.assertIn("checksum mismatch", msg)
        self.assertIn("status 5", msg)  # MULTIACT_ERR_CHECKSUM


class ShippedRules(unittest.TestCase):
    def test_shipped_rules_are_bound_to_the_demo_model(self):
        demo = os.path.join(ROOT, "models", "demo.mact")
        for name, eta in (("paramgate.mact", 20.0), ("paramgate_paper_phi.mact", 0.02)):
            path = os.path.join(ROOT, "models", name)
            meta, arrays, storages = mact.read_mact(path)
            self.assertEqual(meta["general.architecture"], "multiact_paramgate")
            self.assertEqual(meta["paramgate.eta"], float(np.float32(eta)))
            self.assertEqual(meta["paramgate.model_hash"], container_hash(demo), name)
            n = len(meta["paramgate.ref_prompts"])
            self.assertEqual(n, 24)
            self.assertEqual(meta["paramgate.dim"], 128)
            self.assertEqual(arrays["paramgate.ref_emb"].shape, (n, 128))
            self.assertTrue(np.isfinite(arrays["paramgate.ref_emb"]).all())
            self.assertEqual(len(meta["paramgate.kappa"]), len(meta["paramgate.steps"]) - 1)
            self.assertTrue(set(meta["paramgate.ref_layers"].tolist()) <= set(meta["paramgate.layers"].tolist()))
            with open(path, "rb") as f:
                raw = f.read()
            self.assertEqual(zlib.crc32(raw[64:]), struct.unpack_from("<I", raw, 56)[0])
            p = subprocess.run([TOOL, "dump", path], capture_output=True, text=True)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertEqual(json.loads(p.stdout)["eta_bits"], f32_bits(eta))


if __name__ == "__main__":
    unittest.main()
