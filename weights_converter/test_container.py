"""mact.py: writer/reader round trip, storage rounding rules, layout and errors."""
import os
import struct
import sys
import tempfile
import unittest
import zlib

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mact  # noqa: E402


def f32(x):
    return float(np.float32(x))


def q8_block_scalar(xs):
    """One Q8_0 block by the C++ rule, in scalar Python with explicit float32 rounding."""
    amax = 0.0
    for x in xs:
        amax = max(amax, abs(f32(x)))
    d = f32(f32(amax) / f32(127.0))
    inv = f32(1.0 / d) if d != 0 else 0.0
    qs = []
    for x in xs:
        p = f32(f32(x) * inv)
        q = int(abs(p) + 0.5)  # floor(|p| + 0.5): half away from zero
        qs.append(q if p >= 0 else -q)
    return np.float16(d), qs


class StorageRules(unittest.TestCase):
    def test_q8_0_matches_scalar_rule(self):
        rng = np.random.default_rng(0)
        a = (rng.standard_normal((6, 64)) * rng.uniform(1e-5, 50, (6, 1))).astype(np.float32)
        a[0, :32] = [127.0, 2.5, -2.5, 0.5, -0.5, 126.5, -3.5, 1.4999999] + [0.25] * 24
        a[1, 32:] = 0.0
        q = mact.quantize_q8_0(a)
        self.assertEqual(q.shape, (6, 2))
        for r in range(6):
            for b in range(2):
                d, qs = q8_block_scalar(a[r, 32 * b:32 * (b + 1)].tolist())
                self.assertEqual(q[r, b]["d"].view(np.uint16), d.view(np.uint16))
                self.assertEqual(q[r, b]["qs"].tolist(), qs)
        self.assertEqual(q[0, 0]["qs"][:8].tolist(), [127, 3, -3, 1, -1, 127, -4, 1])
        self.assertEqual(float(q[1, 1]["d"]), 0.0)
        self.assertEqual(q[1, 1]["qs"].tolist(), [0] * 32)
        deq = mact.dequantize_q8_0(q, a.shape)
        np.testing.assert_array_equal(deq[0, :3], np.float32([127, 3, -3]))
        self.assertLessEqual(np.abs(deq - a).max(), np.abs(a).max() / 127 * 0.51 + 1e-3)

    def test_bf16_and_f16_round_to_nearest_even(self):
        x = np.float32([1 + 1 / 256, 1 + 3 / 256, 3.140625, -0.0, np.inf])
        self.assertEqual(mact.f32_to_bf16_bits(x).tolist(), [0x3F80, 0x3F82, 0x4049, 0x8000, 0x7F80])
        nan = mact.f32_to_bf16_bits(np.float32([np.nan]))[0]
        self.assertEqual(nan & 0x7FC0, 0x7FC0)
        y = mact.storage_roundtrip(np.float32([1 + 1 / 2048, 1 + 3 / 2048, 65504]), "f16")
        np.testing.assert_array_equal(y, np.float32([1.0, 1 + 4 / 2048, 65504]))

    def test_rejects_values_a_type_cannot_hold(self):
        with self.assertRaisesRegex(mact.MactError, "exceeds the f16 range"):
            mact.encode_tensor(np.float32([70000.0]), "f16", "big")
        with self.assertRaisesRegex(mact.MactError, "NaN or Inf"):
            mact.encode_tensor(np.float32([np.nan, 1]), "bf16", "x")
        with self.assertRaisesRegex(mact.MactError, "scale overflows f16"):
            mact.encode_tensor(np.full((1, 32), 1e10, np.float32), "q8_0", "x")
        with self.assertRaisesRegex(mact.MactError, "multiple of 32"):
            mact.quantize_q8_0(np.zeros((2, 33), np.float32))


class RoundTrip(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.dir.name, "t.mact")

    def tearDown(self):
        self.dir.cleanup()

    def test_every_kv_type_and_tensor_type(self):
        rng = np.random.default_rng(5)
        meta = {"a.u32": 7, "a.i32": -7, "a.big": 2 ** 33, "a.u64": ("u64", 5), "a.u8": ("u8", 255),
                "a.f32": 0.1, "a.f64": ("f64", 0.1), "a.bool": True, "a.str": "\u00e9\u2713", "a.empty": "",
                "a.strs": ["x", "", "\u65e5"], "a.nostrs": [],
                "a.af32": rng.standard_normal(5).astype(np.float32), "a.af64": rng.standard_normal(3),
                "a.ai32": np.array([-5, 6], np.int32), "a.au8": np.array([1, 2], np.uint8),
                "a.ab": np.array([True, False])}
        src = {"f32": rng.standard_normal((3, 7)).astype(np.float32),
               "f16": rng.standard_normal((2, 2, 5)).astype(np.float32),
               "bf16": rng.standard_normal(9).astype(np.float32) * 1000,
               "q8_0": rng.standard_normal((1, 2, 3, 64)).astype(np.float32)}
        tensors = [("t." + k, v, k) for k, v in src.items()]
        info = mact.write_mact(self.path, meta, tensors)
        m, arrays, storages = mact.read_mact(self.path)
        self.assertEqual(os.path.getsize(self.path), info["file_size"])
        self.assertEqual(m["a.u32"], 7)
        self.assertEqual(m["a.i32"], -7)
        self.assertEqual(m["a.big"], 2 ** 33)
        self.assertEqual(m["a.u64"], 5)
        self.assertEqual(m["a.u8"], 255)
        self.assertEqual(m["a.f32"], f32(0.1))
        self.assertEqual(m["a.f64"], 0.1)
        self.assertIs(m["a.bool"], True)
        self.assertEqual(m["a.str"], "\u00e9\u2713")
        self.assertEqual(m["a.empty"], "")
        self.assertEqual(m["a.strs"], ["x", "", "\u65e5"])
        self.assertEqual(m["a.nostrs"], [])
        for k in ("a.af32", "a.af64", "a.ai32", "a.au8", "a.ab"):
            np.testing.assert_array_equal(m[k], meta[k])
            self.assertEqual(m[k].dtype, meta[k].dtype)
        for k, v in src.items():
            self.assertEqual(storages["t." + k], k)
            self.assertEqual(arrays["t." + k].shape, v.shape)
            np.testing.assert_array_equal(arrays["t." + k], mact.storage_roundtrip(v, k))
        # Layout: every kv type code as in mact.h, 8-aligned arrays, 64-aligned data, CRC of [64, end).
        with open(self.path, "rb") as f:
            raw = f.read()
        p = mact.parse_mact(raw)
        types = {k: t for k, t, _, _ in p["kv"]}
        self.assertEqual([types[k] for k in ("a.u8", "a.i32", "a.u32", "a.f32", "a.u64", "a.f64", "a.bool",
                                             "a.str", "a.strs")], list(range(9)))
        self.assertEqual(raw[:4], b"MACT")
        self.assertEqual(struct.unpack_from("<I", raw, 56)[0], zlib.crc32(raw[64:]))
        for t in p["tensors"]:
            self.assertEqual(t["offset"] % 64, 0)
        self.assertEqual(p["data_offset"] + p["data_size"], len(raw))

    def test_checksum_and_structure_errors(self):
        mact.write_mact(self.path, {"k": "v"}, [("w", np.ones((2, 32), np.float32), "q8_0")])
        with open(self.path, "rb") as f:
            raw = bytearray(f.read())
        raw[-1] ^= 1
        with self.assertRaisesRegex(mact.MactError, "checksum mismatch"):
            mact.parse_mact(bytes(raw))
        mact.parse_mact(bytes(raw), verify_checksum=False)
        with self.assertRaisesRegex(mact.MactError, "bad magic"):
            mact.parse_mact(b"GGUF" + bytes(raw[4:]))
        with self.assertRaisesRegex(mact.MactError, "truncated"):
            mact.parse_mact(bytes(raw[:40]))

    def test_writer_rejects_bad_input(self):
        cases = [
            ({}, [("a", np.zeros(3, np.float32), "f32"), ("a", np.zeros(3, np.float32), "f32")], "duplicate"),
            ({}, [("", np.zeros(3, np.float32), "f32")], "tensor name"),
            ({}, [("x" * 128, np.zeros(3, np.float32), "f32")], "tensor name"),
            ({}, [("a", np.zeros((1, 1, 1, 1, 1), np.float32), "f32")], "1..4 positive dims"),
            ({}, [("a", np.zeros((0, 3), np.float32), "f32")], "1..4 positive dims"),
            ({}, [("a", np.zeros((2, 48), np.float32), "q8_0")], "multiple of 32"),
            ({}, [("a", np.zeros(3, np.float32), "int4")], "unknown storage"),
            ({"k" * 256: 1}, [], "metadata key"),
            ({"k": object()}, [], "cannot store"),
            ({"k": [1, 2]}, [], "only strings"),
            ({"k": np.zeros((2, 2), np.float32)}, [], "1-D"),
            ({"k": np.zeros(2, np.int16)}, [], "unsupported array dtype"),
            ({"k": -2 ** 40}, [], "does not fit"),
        ]
        for meta, tensors, msg in cases:
            with self.subTest(msg=msg):
                with self.assertRaisesRegex(mact.MactError, msg):
                    mact.write_mact(self.path, meta, tensors)


if __name__ == "__main__":
    unittest.main()
