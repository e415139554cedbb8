"""world/diagnose_attention.py: its layer-by-layer decoder is MDMRef's (torch.nn.TransformerDecoder),
its per-head maps are nn.MultiheadAttention's, and its token classes are the hand-derived ones."""
import os
import sys
import unittest

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import diagnose_attention as DA  # noqa: E402

MODEL = os.path.join(DA.ROOT, "models", "demo.mact")


class DiagnoseTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.manual_seed(3)
        cls.model, cls.bert, cls.vocab, _, _ = DA.load(MODEL)
        cls.wp = DA.wordpiece(cls.vocab)

    def test_token_classes(self):
        ids, cats, words = DA.tokenize(self.wp, "a person walks backward while waving his right hand")
        self.assertEqual(words, ["[CLS]", "a", "person", "walks", "backward", "while", "waving", "his", "right",
                                 "hand", "[SEP]"])
        # [CLS] 0, [SEP] 1, subject 2, function 3, locomotion 4, upper body 5
        self.assertEqual(cats, [0, 2, 2, 4, 4, 3, 5, 3, 5, 5, 1])
        self.assertEqual(ids[0], self.wp.cls)
        self.assertEqual(ids[-1], self.wp.sep)

    def test_decoder_matches_the_reference(self):
        ids, _, _ = DA.tokenize(self.wp, "a person jogs forward while scratching his head")
        idt = torch.tensor([ids, ids])
        with torch.no_grad():
            H = self.bert(idt, torch.ones_like(idt))
            pad = torch.zeros(2, len(ids), dtype=torch.bool)
            x = torch.randn(2, 40, 263)
            for t in (49, 20, 0):
                for uncond in (False, True):
                    want = self.model(x, t, H, pad, uncond=uncond)
                    got, maps = DA.decoder(self.model, x, t, H, pad, uncond, keep_maps=True)
                    self.assertLess(float((got - want).abs().max()), 1e-5)
                    self.assertEqual(len(maps), len(self.model.seqTransDecoder.layers))
                    for w in maps:
                        self.assertEqual(tuple(w.shape), (2, 4, 40, len(ids)))
                        self.assertLess(float((w.sum(-1) - 1).abs().max()), 1e-5)

    def test_guided_token_gradient_is_the_finite_difference(self):
        # L(x) = mean_i (1 - A_i)^2 of "backward" at layer 5: autograd against a central difference.
        prompt = "a person walks backward while waving his right hand"
        ids, _, words = DA.tokenize(self.wp, prompt)
        m = words.index("backward")
        idt = torch.tensor([ids])
        H = self.bert(idt, torch.ones_like(idt)).detach()
        pad = torch.zeros(1, len(ids), dtype=torch.bool)
        model = self.model.double()
        try:
            x = torch.randn(1, 30, 263, dtype=torch.float64, requires_grad=True)

            def loss(xv):
                _, maps = DA.decoder(model, xv, 46, H.double(), pad, False, keep_maps=True)
                return ((1 - maps[5].mean(1)[0, :, m]) ** 2).mean()

            (g,) = torch.autograd.grad(loss(x), x)
            d = torch.randn_like(x)
            h = 1e-4
            with torch.no_grad():
                fd = (loss(x + h * d) - loss(x - h * d)) / (2 * h)
            self.assertAlmostEqual(float((g * d).sum()), float(fd), delta=1e-6 + 1e-4 * abs(float(fd)))
        finally:
            self.model.float()


if __name__ == "__main__":
    unittest.main()
