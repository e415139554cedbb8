"""Fixtures for test/test_mact.cpp: .mact files written by weights_converter/mact.py.

valid.mact holds every metadata type and every tensor type; for each tensor the
float32 source (<name>_src.npy) and the values the C++ side must read back
after its storage rounding (<name>_exp.npy) are saved next to it.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "weights_converter"))
import mact  # noqa: E402


def q8_source(rng):
    a = rng.standard_normal((3, 64)).astype(np.float32)
    # Block 0 of row 0: amax 127 -> d = 1, 1/d = 1, so x*id = x exactly: halves must round away from zero.
    a[0, :32] = np.float32(0.25)
    a[0, 0] = 127.0
    a[0, 1:9] = [2.5, -2.5, 0.5, -0.5, 126.5, -3.5, 1.4999999, 100.49999]
    a[1, 32:] = 0.0  # all-zero block: d = 0, q = 0
    a[2, 32:] = rng.standard_normal(32).astype(np.float32) * np.float32(1e-6)  # f16-subnormal scale
    return a


def q8_ties():
    """Blocks with d = 2^k exactly (amax = 127 * 2^k), so x*id lands exactly on .5 ties."""
    rows = []
    for r in range(8):
        scale = np.float32(2.0 ** (r - 4))
        k = np.arange(32, dtype=np.float32) * np.float32(4) - np.float32(62)  # -62 .. 62
        row = (k + np.float32(0.5) * np.sign(k + 0.1)) * scale
        row[0] = np.float32(127) * scale
        rows.append(row.astype(np.float32))
    return np.stack(rows)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(1234)

    arr_f32 = rng.standard_normal(263).astype(np.float32)
    arr_f64 = np.array([np.pi, -1e300, 5e-324, 0.0, 1.0 / 3.0], dtype=np.float64)
    meta = {
        "general.architecture": "mact_test",
        "test.u8": ("u8", 200),
        "test.i32": -123456,
        "test.i32pos": ("i32", 77),
        "test.u32": 4000000000,
        "test.f32": 0.15625,
        "test.f32pi": 3.14159,
        "test.u64": ("u64", 2 ** 40 + 5),
        "test.f64": ("f64", 2.718281828459045),
        "test.bool_t": True,
        "test.bool_f": False,
        "test.str": "h\u00e9llo w\u00f6rld \u2713",
        "test.str_empty": "",
        "test.arr_str": ["[PAD]", "", "##ing", "na\u00efve", "\u65e5\u672c"],
        "test.arr_f32": arr_f32,
        "test.arr_f64": arr_f64,
        "test.arr_i32": np.array([-1, 0, 7, 2 ** 31 - 1], dtype=np.int32),
        "test.arr_u8": np.array([0, 255, 7], dtype=np.uint8),
        "test.arr_bool": np.array([True, False, True], dtype=np.bool_),
        "test.arr_empty": [],
    }
    f16_src = (rng.standard_normal((4, 6)) * 3).astype(np.float32)
    f16_src[0, :6] = [60000.0, -65504.0, 1e-7, -3e-5, 1.0 + 1.0 / 2048, 0.0]
    tensors = [
        ("t.f32", rng.standard_normal((3, 5)).astype(np.float32), "f32"),
        ("t.f16", f16_src, "f16"),
        ("t.bf16", (rng.standard_normal((2, 3, 4)) * 100).astype(np.float32), "bf16"),
        ("t.q8", q8_source(rng), "q8_0"),
        ("t.1d", rng.standard_normal(7).astype(np.float32), "f32"),
        ("t.4d", rng.standard_normal((2, 1, 3, 32)).astype(np.float32), "q8_0"),
        ("t.q8big", (rng.standard_normal((16, 256)) * rng.uniform(0.01, 10, (16, 1))).astype(np.float32), "q8_0"),
        ("t.f16big", rng.standard_normal((64, 96)).astype(np.float32), "f16"),
        ("t.q8ties", q8_ties(), "q8_0"),
    ]
    mact.write_mact(os.path.join(args.out, "valid.mact"), meta, tensors)
    for name, a, storage in tensors:
        stem = name.replace(".", "_")
        np.save(os.path.join(args.out, stem + "_src.npy"), a)
        np.save(os.path.join(args.out, stem + "_exp.npy"), mact.storage_roundtrip(a, storage))
    np.save(os.path.join(args.out, "arr_f32.npy"), arr_f32)
    np.save(os.path.join(args.out, "arr_f64.npy"), arr_f64)
    # Edge cases that must also open: no entries at all, and a 16-byte alignment.
    mact.write_mact(os.path.join(args.out, "empty.mact"), {}, [])
    mact.write_mact(os.path.join(args.out, "align16.mact"), {"k": 1},
                    [("a", np.arange(3, dtype=np.float32), "f32"), ("b", np.ones((1, 32), np.float32), "q8_0")],
                    alignment=16)
    # Python must read back what it wrote (the C++ side is tested against the .npy files).
    m, arrays, storages = mact.read_mact(os.path.join(args.out, "valid.mact"))
    assert m["test.u64"] == 2 ** 40 + 5 and m["test.arr_str"] == meta["test.arr_str"]
    for name, a, storage in tensors:
        assert storages[name] == storage
        np.testing.assert_array_equal(arrays[name], mact.storage_roundtrip(a, storage))


if __name__ == "__main__":
    main()
