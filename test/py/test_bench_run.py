"""bench/run.py's arithmetic: the MAC count of one CFG sample and the pairing of
multiact rows with PyTorch's configurations (fastest valid row, same precision,
floors, guided ÷ backbone). The MAC counts are checked against hand-derived
totals of a tiny model and, independently, against a per-call enumeration of
the layers each implementation runs; the full-size naive count against the
273 GMAC of issue 14 (docs/benchmark.md)."""
import os
import sys
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import run  # noqa: E402

# Tiny model: D=4, L=2, FF=6, F=3, text dim 5; T=3 frames, N=2 tokens.
TINY = dict(D=4, L=2, FF=6, F=3, TD=5, T=3, N=2)
FULL = {"D": 512, "L": 8, "FF": 1024, "F": 263, "TD": 768, "steps": 50,
        "bert_dim": 768, "bert_layers": 6, "bert_hidden": 3072}


def enumerate_calls(D, L, FF, F, TD, T, N, steps, naive):
    """Every matrix product as (rows, inputs, outputs), attention products as
    (Tq, Tk, D) twice (scores and P V), listed call by call."""
    lin, att = [], []
    if naive:
        for _ in range(steps):
            for _branch in range(2):
                lin += [(1, D, D), (1, D, D), (N, TD, D), (T, F, D)]
                for _l in range(L):
                    lin += [(T, D, 3 * D), (T, D, D)]
                    att += [(T, T, D)] * 2
                    lin += [(T, D, D), (N, D, 2 * D), (T, D, D)]
                    att += [(T, N, D)] * 2
                    lin += [(T, D, FF), (T, FF, D)]
                lin += [(T, D, F)]
    else:
        lin += [(N, TD, D)] + [(N, D, 2 * D)] * L
        for _ in range(steps):
            lin += [(1, D, D), (1, D, D), (T, F, D)]
            for layer in range(L):
                rows = T if layer == 0 else 2 * T
                lin += [(rows, D, 3 * D), (rows, D, D)]
                att += [(T, T, D)] * (2 if layer == 0 else 4)
                lin += [(1, D, D), (T, D, D), (T, D, D), (1, D, D)]   # W_v te, cond q, cond out, uncond out
                att += [(T, N, D)] * 2
                lin += [(2 * T, D, FF), (2 * T, FF, D)]
            lin += [(2 * T, D, F)]
    return sum(m * k * n for m, k, n in lin) + sum(a * b * c for a, b, c in att)


class MacCount(unittest.TestCase):
    def test_tiny_by_hand(self):
        # Naive, per branch and step: time MLP 2*16 = 32, embed_text 2*5*4 = 40, input 3*3*4 = 36,
        # output 36; per layer qkv 3*4*12 = 144, scores 36 + P V 36, sa out 48, ca q 48,
        # ca K/V 2*4*8 = 64, scores 24 + P V 24, ca out 48, FFN 72 + 72 = 616, two layers 1232.
        # 1376 per branch, 2752 per step.
        self.assertEqual(run.mdm_sample_macs(steps=1, naive=True, **TINY), 2752)
        self.assertEqual(run.mdm_sample_macs(steps=3, naive=True, **TINY), 3 * 2752)
        # multiact: once embed_text 40 + K/V 2 layers * 64 = 168. Per step: time MLP 32,
        # input 36 (once), output both branches 72, layer 0 self-attention one branch
        # 144+36+36+48 = 264, layer 1 both 528, per layer W_v te 16 + q 48 + 24 + 24 + out 48
        # + uncond out 16 + FFN both 288 = 464, two layers 928: 1860 per step.
        self.assertEqual(run.mdm_sample_macs(steps=1, naive=False, **TINY), 168 + 1860)
        self.assertEqual(run.mdm_sample_macs(steps=2, naive=False, **TINY), 168 + 2 * 1860)

    def test_bert_by_hand(self):
        # dim 4, 1 layer, hidden 8, 2 tokens: q k v out 4*2*4*4 = 128, scores + P V 2*2*2*4 = 32,
        # FFN 2*4*8 + 2*8*4 = 128.
        self.assertEqual(run.bert_macs(4, 1, 8, 2), 288)
        self.assertEqual(run.bert_macs(4, 3, 8, 2), 3 * 288)

    def test_matches_enumeration(self):
        for cfg in (dict(D=8, L=3, FF=16, F=5, TD=7, T=11, N=4), dict(D=512, L=8, FF=1024, F=263, TD=768, T=196, N=13)):
            for naive in (False, True):
                self.assertEqual(run.mdm_sample_macs(steps=50, naive=naive, **cfg),
                                 enumerate_calls(steps=50, naive=naive, **cfg), (cfg, naive))

    def test_full_size_against_issue(self):
        naive = run.sample_macs(FULL, 120, 10, naive=True)
        ours = run.sample_macs(FULL, 120, 10)
        self.assertTrue(272.0e9 < naive < 274.0e9, naive)  # issue 14: "one sample is 273 GMAC"
        self.assertTrue(0.85 * naive < ours < 0.87 * naive, ours / naive)
        self.assertGreater(run.sample_macs(FULL, 196, 10), 1.6 * ours)


def gen_row(impl, typ, frames, threads, ms, **kw):
    r = {"bench": "generate", "impl": impl, "frames": frames, "threads": threads, "type": typ, "ms": ms}
    r.update(kw)
    return r


class Pairing(unittest.TestCase):
    def setUp(self):
        self.ours = [gen_row("multiact", "f32", 120, 2, 1000.0), gen_row("multiact", "q8_0", 120, 2, 500.0),
                     gen_row("multiact", "bf16", 120, 1, 800.0)]
        self.theirs = [
            gen_row("torch", "f32", 120, 2, 4000.0, cfg="sequential"),
            gen_row("torch", "f32", 120, 2, 3000.0, cfg="batched"),
            gen_row("torch", "bf16", 120, 2, 2000.0, cfg="batched"),
            gen_row("torch", "int8", 120, 2, 1500.0, cfg="batched", wrong=True),  # fastest, but off the reference
            gen_row("torch", "bf16", 120, 1, 3200.0, cfg="batched"),
            gen_row("torch", "f32", 120, 1, 100.0, cfg="batched", frames_note="x"),  # another key: never paired
            gen_row("torch", "f32", 196, 2, 50.0, cfg="batched"),                    # other frames: never paired
        ]
        self.peaks = run.peaks_from_rows([
            {"bench": "peak", "compute": "int8", "op": "a", "threads": 2, "gmacs": 800.0},
            {"bench": "peak", "compute": "int8", "op": "b", "threads": 2, "gmacs": 90.0},
            {"bench": "peak", "compute": "f32", "op": "c", "threads": 2, "gmacs": 200.0},
            {"bench": "peak", "compute": "f32", "op": "c", "threads": 1, "gmacs": 100.0},
        ])

    def test_fastest_valid_and_same_precision(self):
        g = {(r["type"], r["threads"]): r for r in run.generation_table(self.ours, self.theirs, self.peaks, FULL)}
        f32 = g[("f32", 2)]
        self.assertEqual(f32["torch_best"], "bf16 autocast batched")
        self.assertAlmostEqual(f32["x_best"], 2.0)
        self.assertEqual(f32["torch_same"], "f32 batched")
        self.assertAlmostEqual(f32["x_same"], 3.0)
        q8 = g[("q8_0", 2)]
        self.assertEqual(q8["torch_best"], "bf16 autocast batched")  # the wrong int8 row is never chosen
        self.assertAlmostEqual(q8["x_best"], 4.0)
        self.assertIsNone(q8["torch_same"])
        bf = g[("bf16", 1)]
        self.assertEqual(bf["torch_best"], "bf16 autocast batched")
        self.assertAlmostEqual(bf["x_best"], 4.0)

    def test_floors(self):
        g = {(r["type"], r["threads"]): r for r in run.generation_table(self.ours, self.theirs, self.peaks, FULL)}
        macs = run.sample_macs(FULL, 120, 10)
        self.assertEqual(g[("q8_0", 2)]["macs"], macs)
        # q8_0 at the int8 peak (the larger of the two int8 probes): macs / 800e9 s against 0.5 s.
        self.assertAlmostEqual(g[("q8_0", 2)]["pct_floor"], 100.0 * macs / 800e9 / 0.5)
        self.assertAlmostEqual(g[("f32", 2)]["pct_floor"], 100.0 * macs / 200e9 / 1.0)
        # No bf16 probe: bf16 falls back to the f32 FMA peak of the same thread count.
        self.assertAlmostEqual(g[("bf16", 1)]["pct_floor"], 100.0 * macs / 100e9 / 0.8)
        self.assertIsNone(run.floor_ms(macs, "q8_0", 4, self.peaks))

    def test_compute_bf16_rows(self):
        # An f32 file in compute mode bf16: paired with the same torch rows (compute is measured, not a
        # key), compared with bf16 autocast as its precision, and bounded by the bf16 peak.
        ours = [gen_row("multiact", "f32", 120, 2, 1000.0, compute="bf16")]
        peaks = dict(self.peaks)
        peaks[("bf16", 2)] = 400.0
        g = run.generation_table(ours, self.theirs, peaks, FULL)[0]
        self.assertEqual(g["type"], "f32, compute bf16")
        self.assertEqual(g["torch_best"], "bf16 autocast batched")
        self.assertEqual(g["torch_same"], "bf16 autocast batched")
        self.assertAlmostEqual(g["x_same"], 2.0)
        self.assertAlmostEqual(g["pct_floor"], 100.0 * run.sample_macs(FULL, 120, 10) / 400e9 / 1.0)

    def test_text_tokens_enter_the_count(self):
        ours = [gen_row("multiact", "f32", 120, 2, 1000.0, text_tokens=13)]
        g = run.generation_table(ours, [], self.peaks, FULL)[0]
        self.assertEqual(g["macs"], run.sample_macs(FULL, 120, 13))
        self.assertNotEqual(g["macs"], run.sample_macs(FULL, 120, 10))
        self.assertIsNone(g["torch_best"])

    def test_guided_over_backbone_within_a_configuration(self):
        rows = [
            {"bench": "guided", "impl": "multiact", "mode": "backbone", "frames": 120, "threads": 2, "type": "q8_0", "ms": 1000.0},
            {"bench": "guided", "impl": "multiact", "mode": "guided", "frames": 120, "threads": 2, "type": "q8_0", "ms": 3000.0},
            {"bench": "guided", "impl": "multiact", "mode": "backbone", "frames": 120, "threads": 2, "type": "f32", "ms": 2000.0},
            {"bench": "guided", "impl": "multiact", "mode": "guided", "frames": 120, "threads": 1, "type": "f32", "ms": 9.0},
            {"bench": "guided", "impl": "torch", "mode": "backbone", "frames": 120, "threads": 2, "type": "f32",
             "cfg": "batched", "ms": 4000.0},
            {"bench": "guided", "impl": "torch", "mode": "backbone", "frames": 120, "threads": 2, "type": "bf16",
             "cfg": "batched", "ms": 1000.0},
            {"bench": "guided", "impl": "torch", "mode": "guided", "frames": 120, "threads": 2, "type": "f32",
             "cfg": "batched", "ms": 7000.0},
        ]
        got = {(r["impl"], r["type"], r["threads"]): (b and r["ms"] / b) for r, b in run.mode_ratios(rows)}
        self.assertAlmostEqual(got[("multiact", "q8_0", 2)], 3.0)
        self.assertIsNone(got[("multiact", "f32", 1)])  # no backbone at 1 thread
        self.assertAlmostEqual(got[("torch", "f32", 2)], 1.75)
        self.assertEqual(len(got), 3)

    def test_bench_selection(self):
        here = os.path.join(ROOT, "bench")
        names = run.bench_names(here, "", "")
        self.assertEqual(names[0], "peak")
        self.assertIn("generate", names)
        self.assertEqual(run.bench_names(here, "generate,peak", ""), ["peak", "generate"])
        self.assertNotIn("gemm", run.bench_names(here, "", "gemm"))
        with self.assertRaises(SystemExit):
            run.bench_names(here, "generat", "")


if __name__ == "__main__":
    unittest.main()
