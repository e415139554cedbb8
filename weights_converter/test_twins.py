"""twins.py: key tables against the parameter counts in the specs, the files'
layout, and determinism under --seed."""
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import twins  # noqa: E402


def count(keys, skip=()):
    return sum(int(np.prod(s)) for k, s in keys if not any(x in k for x in skip))


class KeyTables(unittest.TestCase):
    def test_full_size_counts_match_the_specs(self):
        b = twins.SIZES["full"]["bert"]
        bk = twins.bert_keys(b["dim"], b["n_layers"], b["hidden_dim"], b["vocab_size"], b["max_pos"])
        self.assertEqual(len(bk), 100)  # docs/backbone.md §5.3
        self.assertEqual(count(bk), 66362880)
        m = twins.SIZES["full"]["mdm"]
        mk = twins.mdm_keys(m["latent"], m["layers"], m["ff"], m["n_feat"], 768, m["pe_len"])
        self.assertEqual(count(mk, skip=(".pe",)), 26424583)  # docs/backbone.md §2.2
        self.assertEqual(dict(mk)["sequence_pos_encoder.pe"], (5000, 1, 512))
        self.assertEqual(dict(mk)["seqTransDecoder.layers.7.multihead_attn.in_proj_weight"], (1536, 512))
        tk = twins.t2m_keys(**twins.SIZES["full"]["t2m"])  # docs/evaluator.md §2.5
        self.assertEqual(count(tk["movement_encoder"]), 1842688)
        self.assertEqual(count(tk["text_encoder"]), 4100288)
        self.assertEqual(count(tk["motion_encoder"]), 15747584)

    def test_positional_table_formula(self):
        pe = twins.positional_table(10, 8).numpy()
        self.assertEqual(pe.shape, (10, 1, 8))
        p, i = 7, 2
        ang = p * np.exp(np.float32(2 * i) * np.float32(-np.log(10000.0) / 8))
        self.assertAlmostEqual(float(pe[p, 0, 2 * i]), np.sin(ang), places=6)
        self.assertAlmostEqual(float(pe[p, 0, 2 * i + 1]), np.cos(ang), places=6)


class Files(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="mact_twins_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def test_cli_layout_and_seed(self):
        a, b, c = (os.path.join(self.dir, x) for x in "abc")
        for out, seed in ((a, 7), (b, 7), (c, 8)):
            r = subprocess.run([sys.executable, os.path.join(HERE, "twins.py"), "--out", out, "--size", "small",
                                "--seed", str(seed)], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
        ck = torch.load(os.path.join(a, "mdm", "model000600000.pt"))
        self.assertEqual(sorted(ck), ["model", "model_avg"])
        self.assertEqual(list(ck["model_avg"]), [k for k, _ in twins.mdm_keys(64, 8, 128, 263, 64, 5000)])
        for k, v in ck["model_avg"].items():
            self.assertEqual(v.dtype, torch.float32, k)
        same = torch.load(os.path.join(b, "mdm", "model000600000.pt"))
        other = torch.load(os.path.join(c, "mdm", "model000600000.pt"))
        w = "seqTransDecoder.layers.2.linear1.weight"
        self.assertTrue(torch.equal(ck["model_avg"][w], same["model_avg"][w]))
        self.assertFalse(torch.equal(ck["model_avg"][w], other["model_avg"][w]))
        self.assertFalse(torch.equal(ck["model_avg"][w], ck["model"][w]))
        self.assertTrue(torch.equal(ck["model"]["sequence_pos_encoder.pe"], ck["model_avg"]["sequence_pos_encoder.pe"]))
        self.assertLess(float(ck["model_avg"][w].std()), 0.03)
        self.assertAlmostEqual(float(ck["model_avg"]["seqTransDecoder.layers.0.norm1.weight"].mean()), 1.0, places=1)

        bert = os.path.join(a, "distilbert-base-uncased")
        sd = torch.load(os.path.join(bert, "pytorch_model.bin"))
        self.assertEqual(sum(k.startswith("distilbert.") for k in sd), 4 + 16 * 2)
        self.assertEqual(sorted(k for k in sd if not k.startswith("distilbert.")),
                         ["vocab_layer_norm.bias", "vocab_layer_norm.weight", "vocab_projector.bias",
                          "vocab_projector.weight", "vocab_transform.bias", "vocab_transform.weight"])
        self.assertEqual(tuple(sd["distilbert.embeddings.word_embeddings.weight"].shape), (30522, 64))
        with open(os.path.join(bert, "vocab.txt"), "rb") as f1, open(twins.REAL_VOCAB, "rb") as f2:
            self.assertEqual(f1.read(), f2.read())
        self.assertTrue(os.path.isfile(os.path.join(bert, "model.safetensors")))

        std = np.load(os.path.join(a, "HumanML3D", "Std.npy"))
        self.assertEqual((std.dtype, std.shape), (np.float32, (263,)))
        self.assertTrue((std > 0).all())
        for lo, hi in twins.FEATURE_GROUPS:
            self.assertEqual(len(set(std[lo:hi].tolist())), 1)

        t2m = torch.load(os.path.join(a, "t2m", "text_mot_match", "model", "finest.tar"))
        self.assertEqual(sorted(t2m), ["epoch", "iter", "motion_encoder", "movement_encoder", "opt_motion_encoder",
                                       "opt_text_encoder", "text_encoder"])
        with open(os.path.join(a, "glove", "our_vab_words.pkl"), "rb") as f:
            words = pickle.load(f)
        with open(os.path.join(a, "glove", "our_vab_idx.pkl"), "rb") as f:
            idx = pickle.load(f)
        self.assertEqual(len(set(words)), len(words))
        self.assertTrue(all(w.isascii() and w.isalpha() and w.islower() for w in words))
        self.assertEqual([idx[w] for w in words], list(range(len(words))))
        self.assertNotIn("feet", words)
        self.assertEqual(np.load(os.path.join(a, "glove", "our_vab_data.npy")).shape, (len(words), 300))
        self.assertEqual(np.load(os.path.join(a, "dataset", "t2m_std.npy")).dtype, np.float64)


if __name__ == "__main__":
    unittest.main()
