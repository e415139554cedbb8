"""convert.py on small layout twins: every stored tensor equals its source
within the storage type's rounding, the right weights are picked, and bad
checkpoints fail with a message that names the problem."""
import contextlib
import io
import json
import os
import shutil
import struct
import sys
import tempfile
import unittest

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import convert  # noqa: E402
import mact  # noqa: E402
import twins  # noqa: E402

TMP = None


def setUpModule():
    global TMP
    TMP = tempfile.mkdtemp(prefix="mact_convert_")
    twins.write_all(TMP, "small", seed=3, bert_format="both", prefix=True)
    twins.write_bert(os.path.join(TMP, "bert_noprefix"), "small", seed=3, fmt="both", prefix=False)


def tearDownModule():
    shutil.rmtree(TMP, ignore_errors=True)


def run(args):
    """convert.main(args) -> (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    code = 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            convert.main(args)
        except SystemExit as e:
            code = e.code
    return code, out.getvalue(), err.getvalue()


def p(*parts):
    return os.path.join(TMP, *parts)


def mdm_args(out, typ="f32", ckpt=None, bert=None, extra=()):
    return ["mdm", "--mdm", ckpt or p("mdm", "model000600000.pt"), "--bert", bert or p("distilbert-base-uncased"),
            "--mean", p("HumanML3D", "Mean.npy"), "--std", p("HumanML3D", "Std.npy"), "--type", typ,
            "-o", out] + list(extra)


def bert_source(folder):
    sd = torch.load(os.path.join(folder, "pytorch_model.bin"), map_location="cpu")
    return {k[len("distilbert."):] if k.startswith("distilbert.") else k: v.numpy() for k, v in sd.items()}


class ConvertMDM(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        obj = torch.load(p("mdm", "model000600000.pt"), map_location="cpu")
        cls.avg = {k: v.numpy() for k, v in obj["model_avg"].items()}
        cls.model = {k: v.numpy() for k, v in obj["model"].items()}
        cls.bert = bert_source(p("distilbert-base-uncased"))

    def check_against_source(self, path, typ, mdm_src, bert_src):
        meta, arrays, storages = mact.read_mact(path)
        n_bert = n_mdm = 0
        for name, a in arrays.items():
            if name.startswith("bert."):
                src, n_bert = bert_src[name[5:]], n_bert + 1
            elif name == "mdm.sequence_pos_encoder.pe":
                src = twins.positional_table(5000, 64).numpy()[:256]
                np.testing.assert_array_equal(src, mdm_src["sequence_pos_encoder.pe"][:256])
                n_mdm += 1
            else:
                src, n_mdm = mdm_src[name[4:]], n_mdm + 1
            want = convert.storage_for(name, src, typ, {"bert.embeddings.position_embeddings.weight"})
            self.assertEqual(storages[name], want, name)
            if src.ndim != 2 or name.endswith("position_embeddings.weight") or name.endswith(".pe"):
                self.assertEqual(want, "f32", name)
            np.testing.assert_array_equal(a, mact.storage_roundtrip(src, want), err_msg=name)
            if want != "f32":  # and the rounding is small, not just self-consistent
                tol = {"f16": 2 ** -11, "bf16": 2 ** -8, "q8_0": 1 / 254 + 2 ** -10}[want]  # q8_0: half step + f16 scale
                self.assertLessEqual(np.abs(a - src).max(), tol * np.abs(src).max() + 1e-7, name)
        self.assertEqual(n_bert, 4 + 16 * 2)
        self.assertEqual(n_mdm, len(mdm_src) - 1)  # the duplicate timestep pe is dropped
        return meta, storages

    def test_f32_bin_with_prefix_all_values_and_metadata(self):
        out = p("f32_bin.mact")
        code, so, se = run(mdm_args(out, "f32", extra=["--bert-weights", "bin"]))
        self.assertEqual(code, 0, se)
        self.assertIn("weights 'model_avg'", so)
        meta, _ = self.check_against_source(out, "f32", self.avg, self.bert)
        expect = {"general.architecture": "mdm_trans_dec", "bert.dim": 64, "bert.n_layers": 2, "bert.n_heads": 4,
                  "bert.hidden_dim": 128, "bert.max_positions": 512, "bert.vocab_size": 30522,
                  "mdm.latent_dim": 64, "mdm.layers": 8, "mdm.heads": 4, "mdm.ff_size": 128, "mdm.n_features": 263,
                  "mdm.text_dim": 64, "mdm.diffusion_steps": 50, "mdm.noise_schedule": "cosine",
                  "mdm.sigma_small": True, "tokenizer.do_lower_case": True, "mdm.guidance_scale": 2.5}
        for k, v in expect.items():
            self.assertEqual(meta[k], v, k)
        self.assertAlmostEqual(meta["bert.ln_eps"], 1e-12, delta=1e-18)
        self.assertAlmostEqual(meta["mdm.ln_eps"], 1e-5, delta=1e-11)
        with open(twins.REAL_VOCAB, encoding="utf-8") as f:
            vocab = f.read().split("\n")[:-1]
        self.assertEqual(meta["tokenizer.vocab"], vocab)
        self.assertEqual(meta["tokenizer.vocab"][101:103], ["[CLS]", "[SEP]"])
        np.testing.assert_array_equal(meta["motion.mean"], np.load(p("HumanML3D", "Mean.npy")))
        np.testing.assert_array_equal(meta["motion.std"], np.load(p("HumanML3D", "Std.npy")))

    def test_every_storage_type_without_prefix_bin_and_safetensors(self):
        for typ, fmt in (("f16", "bin"), ("bf16", "safetensors"), ("q8_0", "auto")):
            with self.subTest(typ=typ):
                out = p("st_%s.mact" % typ)
                code, so, se = run(mdm_args(out, typ, bert=p("bert_noprefix"), extra=["--bert-weights", fmt]))
                self.assertEqual(code, 0, se)
                self.assertIn("pytorch_model.bin" if fmt == "bin" else "model.safetensors", so)
                self.assertIn("worst relative error", so)
                _, st = self.check_against_source(out, typ, self.avg, bert_source(p("bert_noprefix")))
                self.assertEqual(st["bert.embeddings.word_embeddings.weight"], typ)
                if typ == "q8_0":  # 263 columns are not whole blocks
                    self.assertEqual(st["mdm.input_process.poseEmbedding.weight"], "f32")
                    self.assertEqual(st["mdm.output_process.poseFinal.weight"], "q8_0")

    def test_weight_selection(self):
        out = p("sel.mact")
        code, so, se = run(mdm_args(out, extra=["--weights", "model"]))
        self.assertEqual(code, 0, se)
        _, arrays, _ = mact.read_mact(out)
        np.testing.assert_array_equal(arrays["mdm.embed_text.weight"], self.model["embed_text.weight"])
        self.assertFalse(np.array_equal(self.model["embed_text.weight"], self.avg["embed_text.weight"]))
        for layout, expect_key in (("model", "model"), ("bare", "state_dict")):
            with self.subTest(layout=layout):
                d = p("mdm_" + layout)
                twins.write_mdm(d, "small", seed=3, layout=layout)
                src = torch.load(os.path.join(d, "model000600000.pt"))
                src = src["model"] if layout == "model" else src
                code, so, se = run(mdm_args(out, ckpt=os.path.join(d, "model000600000.pt")))
                self.assertEqual(code, 0, se)
                self.assertIn("weights '%s'" % expect_key, so)
                _, arrays, _ = mact.read_mact(out)
                np.testing.assert_array_equal(arrays["mdm.seqTransDecoder.layers.7.linear2.weight"],
                                              src["seqTransDecoder.layers.7.linear2.weight"].numpy())
        # args.json with use_ema false picks 'model' even though 'model_avg' exists (MDM's load_saved_model).
        d = p("mdm_noema")
        twins.write_mdm(d, "small", seed=3, layout="ema", args_extra={"use_ema": False, "num_heads": 8})
        code, so, se = run(mdm_args(out, ckpt=os.path.join(d, "model000600000.pt")))
        self.assertEqual(code, 0, se)
        self.assertIn("weights 'model'", so)
        meta, _, _ = mact.read_mact(out)
        self.assertEqual(meta["mdm.heads"], 8)


class BadInputs(unittest.TestCase):
    def edited_ckpt(self, name, edit, sub="model_avg"):
        obj = torch.load(p("mdm", "model000600000.pt"))
        edit(obj[sub])
        d = p("bad_" + name)
        os.makedirs(d, exist_ok=True)
        shutil.copy(p("mdm", "args.json"), d)
        torch.save(obj, os.path.join(d, "model.pt"))
        return os.path.join(d, "model.pt")

    def expect_error(self, args, msg):
        code, _, se = run(args)
        self.assertEqual(code, 2, se)
        self.assertIn(msg, se)
        self.assertTrue(se.startswith("convert.py: error: "), se)

    def test_mdm_key_and_shape_errors(self):
        out = p("bad.mact")
        ck = self.edited_ckpt("missing", lambda sd: sd.pop("seqTransDecoder.layers.3.linear1.bias"))
        self.expect_error(mdm_args(out, ckpt=ck), "['model_avg']: missing keys: seqTransDecoder.layers.3.linear1.bias")
        ck = self.edited_ckpt("shape", lambda sd: sd.__setitem__("embed_text.bias", torch.zeros(65)))
        self.expect_error(mdm_args(out, ckpt=ck), "'embed_text.bias' has shape [65] but [64] is expected")
        ck = self.edited_ckpt("unexpected", lambda sd: sd.__setitem__("seqTransDecoder.norm.weight", torch.ones(64)))
        self.expect_error(mdm_args(out, ckpt=ck), "unexpected keys: seqTransDecoder.norm.weight")
        ck = self.edited_ckpt("emb", lambda sd: sd.pop("embed_text.weight"))
        self.expect_error(mdm_args(out, ckpt=ck), "missing key 'embed_text.weight'")
        # clip_model.* and missing positional tables are fine (MDM's loader accepts both).
        def ok_edit(sd):
            sd["clip_model.text_model.embeddings.word_embeddings.weight"] = torch.zeros(3, 3)
            sd.pop("embed_timestep.sequence_pos_encoder.pe")
        ck = self.edited_ckpt("clip", ok_edit)
        code, _, se = run(mdm_args(out, ckpt=ck))
        self.assertEqual(code, 0, se)
        self.assertFalse(os.path.exists(p("bad_missing", "never.mact")))

    def test_mdm_args_and_stats_errors(self):
        out = p("bad.mact")
        d = p("bad_args")
        twins.write_mdm(d, "small", seed=3, args_extra={"latent_dim": 512})
        self.expect_error(mdm_args(out, ckpt=os.path.join(d, "model000600000.pt")),
                          "says latent_dim = 512 but the checkpoint shapes give 64")
        twins.write_mdm(d, "small", seed=3, args_extra={"arch": "trans_enc"})
        self.expect_error(mdm_args(out, ckpt=os.path.join(d, "model000600000.pt")), "arch 'trans_enc' is not supported")
        np.save(p("bad_std.npy"), -np.ones(263, np.float32))
        a = mdm_args(out)
        a[a.index("--std") + 1] = p("bad_std.npy")
        self.expect_error(a, "std must be positive")
        np.save(p("bad_mean.npy"), np.zeros(262, np.float32))
        a = mdm_args(out)
        a[a.index("--mean") + 1] = p("bad_mean.npy")
        self.expect_error(a, "expected float (263,) but got float32 (262,)")
        self.expect_error(mdm_args(out, ckpt=p("nope.pt")), "no such file")
        self.expect_error(mdm_args(out, bert=p("mdm")), "no config.json")

    def test_bert_errors(self):
        out = p("bad.mact")
        d = p("bert_bad")
        shutil.copytree(p("distilbert-base-uncased"), d, dirs_exist_ok=True)
        os.remove(os.path.join(d, "model.safetensors"))
        sd = torch.load(os.path.join(d, "pytorch_model.bin"))
        del sd["distilbert.transformer.layer.1.ffn.lin2.bias"]
        torch.save(sd, os.path.join(d, "pytorch_model.bin"))
        self.expect_error(mdm_args(out, bert=d), "missing keys: transformer.layer.1.ffn.lin2.bias")
        with open(os.path.join(d, "vocab.txt"), "a") as f:
            f.write("extra\n")
        shutil.copy(p("distilbert-base-uncased", "pytorch_model.bin"), d)
        self.expect_error(mdm_args(out, bert=d), "30523 tokens but config.json says vocab_size 30522")
        # A pickle that wants to run code is refused without --unsafe-pickle.
        marker = os.path.join(d, "pwned")
        cmd = ("touch " + marker).encode()
        with open(os.path.join(d, "pytorch_model.bin"), "wb") as f:
            f.write(b"\x80\x02cos\nsystem\nq\x00X" + struct.pack("<I", len(cmd)) + cmd + b"q\x01\x85q\x02Rq\x03.")
        self.expect_error(mdm_args(out, bert=d, extra=["--bert-weights", "bin"]), "refusing to load os.system")
        self.assertFalse(os.path.exists(marker))

    def test_safetensors_reader_validates(self):
        path = p("x.safetensors")
        twins.write_safetensors(path, {"a": np.arange(4, dtype=np.float32), "b": np.ones((2, 2), np.float16)})
        got = convert.read_safetensors(path)
        np.testing.assert_array_equal(got["a"], np.arange(4, dtype=np.float32))
        self.assertEqual(got["b"].dtype, np.float16)

        def hdr(h, data):
            raw = json.dumps(h).encode()
            with open(path, "wb") as f:
                f.write(struct.pack("<Q", len(raw)) + raw + data)

        hdr({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}, "b": {"dtype": "F32", "shape": [1],
             "data_offsets": [12, 16]}}, b"\0" * 16)
        with self.assertRaisesRegex(convert.ConvertError, "hole or overlap"):
            convert.read_safetensors(path)
        hdr({"a": {"dtype": "F32", "shape": [3], "data_offsets": [0, 8]}}, b"\0" * 8)
        with self.assertRaisesRegex(convert.ConvertError, "do not fit"):
            convert.read_safetensors(path)
        hdr({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}}, b"\0" * 12)
        with self.assertRaisesRegex(convert.ConvertError, "after the last tensor"):
            convert.read_safetensors(path)
        hdr({"a": {"dtype": "C64", "shape": [1], "data_offsets": [0, 8]}}, b"\0" * 8)
        with self.assertRaisesRegex(convert.ConvertError, "unsupported dtype"):
            convert.read_safetensors(path)
        with open(path, "wb") as f:
            f.write(struct.pack("<Q", 10 ** 9))
        with self.assertRaisesRegex(convert.ConvertError, "header length"):
            convert.read_safetensors(path)


class ConvertT2M(unittest.TestCase):
    def args(self, out, typ, ckpt=None):
        return ["t2m", "--ckpt", ckpt or p("t2m", "text_mot_match", "model", "finest.tar"), "--glove", p("glove"),
                "--mean", p("dataset", "t2m_mean.npy"), "--std", p("dataset", "t2m_std.npy"), "--type", typ, "-o", out]

    def test_values_and_metadata(self):
        obj = torch.load(p("t2m", "text_mot_match", "model", "finest.tar"))
        for typ in ("f32", "q8_0"):
            with self.subTest(typ=typ):
                out = p("t2m_%s.mact" % typ)
                code, _, se = run(self.args(out, typ))
                self.assertEqual(code, 0, se)
                meta, arrays, st = mact.read_mact(out)
                n = 0
                for sub in ("text_encoder", "motion_encoder", "movement_encoder"):
                    for k, v in obj[sub].items():
                        name = "t2m.%s.%s" % (sub, k)
                        src = v.numpy()
                        self.assertEqual(st[name], convert.storage_for(name, src, typ))
                        np.testing.assert_array_equal(arrays[name], mact.storage_roundtrip(src, st[name]))
                        n += 1
                self.assertEqual(len(arrays), n + 1)
                self.assertEqual(st["t2m.movement_encoder.main.0.weight"], "f32")  # conv kernels stay f32
                self.assertEqual(st["t2m.text_encoder.pos_emb.weight"], "f32")  # 15 columns
                if typ == "q8_0":
                    self.assertEqual(st["t2m.motion_encoder.gru.weight_hh_l0"], "q8_0")
                np.testing.assert_array_equal(arrays["t2m.glove.vectors"], np.load(p("glove", "our_vab_data.npy")))
                self.assertEqual(st["t2m.glove.vectors"], "f32")
                words = meta["t2m.glove.words"]
                self.assertEqual(words[:5], ["sos", "eos", "unk", "a", "man"])
                self.assertEqual(len(words), 600)
                self.assertEqual(meta["t2m.dim_word"], 300)
                self.assertEqual(meta["t2m.dim_pos_ohot"], 15)
                self.assertEqual(meta["t2m.dim_motion_hidden"], 64)
                self.assertEqual(meta["t2m.dim_pose"], 263)
                self.assertEqual(meta["t2m.epoch"], 97)
                self.assertEqual(meta["t2m.pos_enumerator"][9], "Loc_VIP")
                np.testing.assert_array_equal(meta["t2m.std_f64"], np.load(p("dataset", "t2m_std.npy")))
                np.testing.assert_array_equal(meta["t2m.mean"], np.load(p("dataset", "t2m_mean.npy")).astype(np.float32))

    def test_errors(self):
        obj = torch.load(p("t2m", "text_mot_match", "model", "finest.tar"))
        del obj["motion_encoder"]["gru.bias_hh_l0_reverse"]
        bad = p("bad_finest.tar")
        torch.save(obj, bad)
        code, _, se = run(self.args(p("t.mact"), "f32", bad))
        self.assertEqual(code, 2)
        self.assertIn("['motion_encoder']: missing keys: gru.bias_hh_l0_reverse", se)
        del obj["text_encoder"]
        torch.save(obj, bad)
        code, _, se = run(self.args(p("t.mact"), "f32", bad))
        self.assertIn("missing state dict 'text_encoder'", se)


if __name__ == "__main__":
    unittest.main()
