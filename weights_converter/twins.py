"""Layout twins: files laid out exactly like the public releases (key names,
shapes, containers, side files) with seeded random weights, at full and at a
reduced size, so the converter and the C++ loaders can be tested here.

    /usr/bin/python3 weights_converter/twins.py --out build/twins/small --size small --seed 1

writes under OUT:
    mdm/model000600000.pt + mdm/args.json           MDM checkpoint {'model', 'model_avg'} (docs/backbone.md §2)
    distilbert-base-uncased/{config.json, vocab.txt, tokenizer_config.json,
                             pytorch_model.bin [, model.safetensors]}     (docs/backbone.md §5.3)
    HumanML3D/Mean.npy, HumanML3D/Std.npy           float32 (263,), Std group-averaged
    t2m/text_mot_match/model/finest.tar             T2M evaluator (docs/evaluator.md §2.5)
    glove/our_vab_{data.npy,words.pkl,idx.pkl}      (docs/evaluator.md §5.4)
    dataset/t2m_mean.npy, dataset/t2m_std.npy       float64 (263,) evaluator statistics
"""
import argparse
import collections
import json
import math
import os
import pickle
import struct

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
REAL_VOCAB = os.path.join(HERE, "..", "models", "vocab", "bert-base-uncased-vocab.txt")

SIZES = {
    "full": {
        "bert": dict(dim=768, n_layers=6, n_heads=12, hidden_dim=3072, vocab_size=30522, max_pos=512),
        "mdm": dict(latent=512, layers=8, heads=4, ff=1024, n_feat=263, pe_len=5000),
        "t2m": dict(dim_word=300, dim_pos=15, text_hidden=512, motion_hidden=1024, coemb=512,
                    movement_hidden=512, movement_latent=512, dim_pose=263, n_words=4199),
    },
    "small": {
        "bert": dict(dim=64, n_layers=2, n_heads=4, hidden_dim=128, vocab_size=30522, max_pos=512),
        "mdm": dict(latent=64, layers=8, heads=4, ff=128, n_feat=263, pe_len=5000),
        "t2m": dict(dim_word=300, dim_pos=15, text_hidden=32, motion_hidden=64, coemb=32,
                    movement_hidden=32, movement_latent=32, dim_pose=263, n_words=600),
    },
}

# HumanML3D's 7 feature groups (docs/backbone.md §8.4): one std per group.
FEATURE_GROUPS = [(0, 1), (1, 3), (3, 4), (4, 67), (67, 193), (193, 259), (259, 263)]


class _Init:
    """Seeded tensors: matrices N(0, 0.02), biases N(0, 0.01), norms ~1."""

    def __init__(self, seed):
        self.g = torch.Generator().manual_seed(seed)

    def normal(self, shape, std):
        return torch.randn(*shape, generator=self.g) * std

    def mat(self, *shape):
        return self.normal(shape, 0.02)

    def bias(self, n):
        return self.normal((n,), 0.01)

    def ln_w(self, n):
        return 1.0 + self.normal((n,), 0.02)

    def uniform(self, shape, k):
        return (torch.rand(*shape, generator=self.g) * 2 - 1) * k


# ---------------------------------------------------------------- MDM
def positional_table(max_len, d):
    """MDM's PositionalEncoding buffer (docs/backbone.md §3.6): [max_len, 1, d], float32, interleaved sin/cos."""
    pe = torch.zeros(max_len, d)
    position = torch.arange(0, max_len, dtype=torch.float).unsqueeze(1)
    div_term = torch.exp(torch.arange(0, d, 2).float() * (-math.log(10000.0) / d))
    pe[:, 0::2] = torch.sin(position * div_term)
    pe[:, 1::2] = torch.cos(position * div_term)
    return pe.unsqueeze(0).transpose(0, 1).contiguous()


def mdm_keys(latent, layers, ff, n_feat, text_dim, pe_len):
    """(key, shape) in module registration order (docs/backbone.md §2.4)."""
    D = latent
    ks = [("input_process.poseEmbedding.weight", (D, n_feat)), ("input_process.poseEmbedding.bias", (D,)),
          ("sequence_pos_encoder.pe", (pe_len, 1, D))]
    for i in range(layers):
        p = "seqTransDecoder.layers.%d." % i
        ks += [(p + "self_attn.in_proj_weight", (3 * D, D)), (p + "self_attn.in_proj_bias", (3 * D,)),
               (p + "self_attn.out_proj.weight", (D, D)), (p + "self_attn.out_proj.bias", (D,)),
               (p + "multihead_attn.in_proj_weight", (3 * D, D)), (p + "multihead_attn.in_proj_bias", (3 * D,)),
               (p + "multihead_attn.out_proj.weight", (D, D)), (p + "multihead_attn.out_proj.bias", (D,)),
               (p + "linear1.weight", (ff, D)), (p + "linear1.bias", (ff,)),
               (p + "linear2.weight", (D, ff)), (p + "linear2.bias", (D,))]
        for n in ("norm1", "norm2", "norm3"):
            ks += [(p + n + ".weight", (D,)), (p + n + ".bias", (D,))]
    ks += [("embed_timestep.sequence_pos_encoder.pe", (pe_len, 1, D)),
           ("embed_timestep.time_embed.0.weight", (D, D)), ("embed_timestep.time_embed.0.bias", (D,)),
           ("embed_timestep.time_embed.2.weight", (D, D)), ("embed_timestep.time_embed.2.bias", (D,)),
           ("embed_text.weight", (D, text_dim)), ("embed_text.bias", (D,)),
           ("output_process.poseFinal.weight", (n_feat, D)), ("output_process.poseFinal.bias", (n_feat,))]
    return ks


def mdm_state_dict(init, latent, layers, ff, n_feat, text_dim, pe_len, **_):
    sd = collections.OrderedDict()
    pe = positional_table(pe_len, latent)
    for k, shape in mdm_keys(latent, layers, ff, n_feat, text_dim, pe_len):
        if k.endswith("sequence_pos_encoder.pe"):
            sd[k] = pe.clone()
        elif "norm" in k and k.endswith(".weight"):
            sd[k] = init.ln_w(shape[0])
        elif len(shape) == 1:
            sd[k] = init.bias(shape[0])
        else:
            sd[k] = init.mat(*shape)
    return sd


def write_mdm(out_dir, size="small", seed=0, layout="ema", text_dim=None, with_args=True, args_extra=None):
    """layout: 'ema' -> {'model', 'model_avg'} (model = model_avg + noise), 'model' -> {'model'}, 'bare'."""
    cfg = dict(SIZES[size]["mdm"])
    cfg["text_dim"] = text_dim if text_dim is not None else SIZES[size]["bert"]["dim"]
    os.makedirs(out_dir, exist_ok=True)
    init = _Init(seed)
    avg = mdm_state_dict(init, **cfg)
    if layout == "ema":
        model = collections.OrderedDict(
            (k, v.clone() if k.endswith(".pe") else v + init.normal(v.shape, 0.01)) for k, v in avg.items())
        obj = {"model": model, "model_avg": avg}
    elif layout == "model":
        obj = {"model": avg}
    elif layout == "bare":
        obj = avg
    else:
        raise ValueError("layout must be ema, model or bare")
    path = os.path.join(out_dir, "model000600000.pt")
    torch.save(obj, path)
    if with_args:
        args = {"arch": "trans_dec", "text_encoder_type": "bert", "dataset": "humanml", "latent_dim": cfg["latent"],
                "layers": cfg["layers"], "diffusion_steps": 50, "noise_schedule": "cosine", "sigma_small": True,
                "cond_mask_prob": 0.1, "mask_frames": True, "use_ema": layout == "ema", "emb_trans_dec": False,
                "pos_embed_max_len": cfg["pe_len"], "lambda_vel": 0.0, "seed": seed}
        args.update(args_extra or {})
        with open(os.path.join(out_dir, "args.json"), "w") as f:
            json.dump(args, f, indent=4, sort_keys=True)
    return path


# ---------------------------------------------------------------- DistilBERT
def bert_keys(dim, n_layers, hidden_dim, vocab_size, max_pos, **_):
    ks = [("embeddings.word_embeddings.weight", (vocab_size, dim)),
          ("embeddings.position_embeddings.weight", (max_pos, dim)),
          ("embeddings.LayerNorm.weight", (dim,)), ("embeddings.LayerNorm.bias", (dim,))]
    for i in range(n_layers):
        p = "transformer.layer.%d." % i
        for n in ("q_lin", "k_lin", "v_lin", "out_lin"):
            ks += [(p + "attention.%s.weight" % n, (dim, dim)), (p + "attention.%s.bias" % n, (dim,))]
        ks += [(p + "sa_layer_norm.weight", (dim,)), (p + "sa_layer_norm.bias", (dim,)),
               (p + "ffn.lin1.weight", (hidden_dim, dim)), (p + "ffn.lin1.bias", (hidden_dim,)),
               (p + "ffn.lin2.weight", (dim, hidden_dim)), (p + "ffn.lin2.bias", (dim,)),
               (p + "output_layer_norm.weight", (dim,)), (p + "output_layer_norm.bias", (dim,))]
    return ks


def bert_state_dict(init, prefix=True, mlm_head=True, **cfg):
    sd = collections.OrderedDict()
    pre = "distilbert." if prefix else ""
    for k, shape in bert_keys(**cfg):
        if "LayerNorm.weight" in k or "layer_norm.weight" in k:
            v = init.ln_w(shape[0])
        elif len(shape) == 1:
            v = init.bias(shape[0])
        else:
            v = init.mat(*shape)
        sd[pre + k] = v
    if mlm_head:
        d = cfg["dim"]
        sd["vocab_transform.weight"] = init.mat(d, d)
        sd["vocab_transform.bias"] = init.bias(d)
        sd["vocab_layer_norm.weight"] = init.ln_w(d)
        sd["vocab_layer_norm.bias"] = init.bias(d)
        sd["vocab_projector.weight"] = sd[pre + "embeddings.word_embeddings.weight"]  # tied, one storage
        sd["vocab_projector.bias"] = init.bias(cfg["vocab_size"])
    return sd


def write_safetensors(path, tensors, metadata=None):
    """Minimal safetensors writer (docs/container.md §8.1): sorted names, contiguous little-endian data."""
    dtypes = {np.dtype(np.float32): "F32", np.dtype(np.float16): "F16", np.dtype(np.float64): "F64",
              np.dtype(np.int64): "I64", np.dtype(np.int32): "I32"}
    header = {}
    if metadata:
        header["__metadata__"] = metadata
    blobs, off = [], 0
    for name in sorted(tensors):
        a = np.ascontiguousarray(tensors[name])
        b = a.astype(a.dtype.newbyteorder("<")).tobytes()
        header[name] = {"dtype": dtypes[a.dtype], "shape": list(a.shape), "data_offsets": [off, off + len(b)]}
        blobs.append(b)
        off += len(b)
    h = json.dumps(header, separators=(",", ":")).encode("utf-8")
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def write_hf_config(out_dir, dim, hidden_dim, max_pos, n_heads, n_layers, vocab_size, dropout, model_max_length):
    """config.json and tokenizer_config.json of a Hugging Face distilbert-base-uncased folder."""
    config = {"activation": "gelu", "architectures": ["DistilBertForMaskedLM"], "attention_dropout": dropout,
              "dim": dim, "dropout": dropout, "hidden_dim": hidden_dim, "initializer_range": 0.02,
              "max_position_embeddings": max_pos, "model_type": "distilbert", "n_heads": n_heads,
              "n_layers": n_layers, "pad_token_id": 0, "qa_dropout": 0.1, "seq_classif_dropout": 0.2,
              "sinusoidal_pos_embds": False, "tie_weights_": True, "vocab_size": vocab_size}
    with open(os.path.join(out_dir, "config.json"), "w") as f:
        json.dump(config, f, indent=2, sort_keys=True)
    with open(os.path.join(out_dir, "tokenizer_config.json"), "w") as f:
        json.dump({"do_lower_case": True, "model_max_length": model_max_length}, f)


def write_bert(out_dir, size="small", seed=0, fmt="bin", prefix=True, vocab_path=None):
    """fmt: 'bin' (torch legacy pickle, as the 2019 hub file), 'safetensors', or 'both'."""
    cfg = SIZES[size]["bert"]
    os.makedirs(out_dir, exist_ok=True)
    sd = bert_state_dict(_Init(seed + 1000), prefix=prefix, **cfg)
    write_hf_config(out_dir, cfg["dim"], cfg["hidden_dim"], cfg["max_pos"], cfg["n_heads"], cfg["n_layers"],
                    cfg["vocab_size"], dropout=0.1, model_max_length=512)
    vocab_src = vocab_path or REAL_VOCAB
    if os.path.exists(vocab_src):
        with open(vocab_src, "rb") as f:
            data = f.read()
    else:  # placeholder until the real vocabulary is committed
        toks = ["[PAD]"] + ["[unused%d]" % i for i in range(99)] + ["[UNK]", "[CLS]", "[SEP]", "[MASK]"]
        toks += ["tok%d" % i for i in range(cfg["vocab_size"] - len(toks))]
        data = ("\n".join(toks) + "\n").encode("utf-8")
    with open(os.path.join(out_dir, "vocab.txt"), "wb") as f:
        f.write(data)
    if fmt in ("bin", "both"):
        torch.save(sd, os.path.join(out_dir, "pytorch_model.bin"), _use_new_zipfile_serialization=False)
    if fmt in ("safetensors", "both"):
        st = {k: v.numpy() for k, v in sd.items() if k != "vocab_projector.weight"}  # deduplicated, as HF does
        write_safetensors(os.path.join(out_dir, "model.safetensors"), st, {"format": "pt"})
    return out_dir


# ---------------------------------------------------------------- HumanML3D statistics
def write_stats(out_dir, seed=0, n_feat=263):
    rng = np.random.default_rng(seed + 2000)
    os.makedirs(out_dir, exist_ok=True)
    mean = (rng.standard_normal(n_feat) * 0.3).astype(np.float32)
    per_feature = rng.uniform(0.01, 0.5, n_feat)
    std = np.empty(n_feat, np.float32)
    for a, b in FEATURE_GROUPS:
        std[a:b] = per_feature[a:b].mean()
    np.save(os.path.join(out_dir, "Mean.npy"), mean)
    np.save(os.path.join(out_dir, "Std.npy"), std)
    return mean, std


# ---------------------------------------------------------------- T2M evaluator
T2M_POS = ["VERB", "NOUN", "DET", "ADP", "NUM", "AUX", "PRON", "ADJ", "ADV", "Loc_VIP", "Body_VIP", "Obj_VIP",
           "Act_VIP", "Desc_VIP", "OTHER"]
_WORDS = ("sos eos unk a man kick something or someone with his left leg squat person walks forward the and "
          "right hand arm up down walk run jump turn around in circle then back backward straight curve clockwise "
          "counterclockwise anticlockwise chin foot face mouth waist eye knee shoulder thigh stair dumbbell chair "
          "window floor car ball handrail baseball basketball swing pick bring put throw hop dance stumble stop sit "
          "lift lower raise wash stand kneel stroll rub bend balance flap jog shuffle lean rotate spin spread climb "
          "slowly carefully fast careful slow quickly happy angry sad happily angrily sadly waving wave while "
          "her she is on to of their both hands over head side step steps from one other position body")


def t2m_keys(dim_word, dim_pos, text_hidden, motion_hidden, coemb, movement_hidden, movement_latent, dim_pose, **_):
    Ht, Hm = text_hidden, motion_hidden
    gru = lambda H, I: [("gru.weight_ih_l0", (3 * H, I)), ("gru.weight_hh_l0", (3 * H, H)),  # noqa: E731
                        ("gru.bias_ih_l0", (3 * H,)), ("gru.bias_hh_l0", (3 * H,)),
                        ("gru.weight_ih_l0_reverse", (3 * H, I)), ("gru.weight_hh_l0_reverse", (3 * H, H)),
                        ("gru.bias_ih_l0_reverse", (3 * H,)), ("gru.bias_hh_l0_reverse", (3 * H,))]
    movement = [("main.0.weight", (movement_hidden, dim_pose - 4, 4)), ("main.0.bias", (movement_hidden,)),
                ("main.3.weight", (movement_latent, movement_hidden, 4)), ("main.3.bias", (movement_latent,)),
                ("out_net.weight", (movement_latent, movement_latent)), ("out_net.bias", (movement_latent,))]
    text = ([("hidden", (2, 1, Ht)), ("pos_emb.weight", (dim_word, dim_pos)), ("pos_emb.bias", (dim_word,)),
             ("input_emb.weight", (Ht, dim_word)), ("input_emb.bias", (Ht,))] + gru(Ht, Ht) +
            [("output_net.0.weight", (coemb, 2 * Ht)), ("output_net.0.bias", (coemb,)),
             ("output_net.1.weight", (coemb,)), ("output_net.1.bias", (coemb,)),
             ("output_net.3.weight", (coemb, coemb)), ("output_net.3.bias", (coemb,))])
    motion = ([("hidden", (2, 1, Hm)), ("input_emb.weight", (Hm, movement_latent)), ("input_emb.bias", (Hm,))] +
              gru(Hm, Hm) +
              [("output_net.0.weight", (Hm, 2 * Hm)), ("output_net.0.bias", (Hm,)),
               ("output_net.1.weight", (Hm,)), ("output_net.1.bias", (Hm,)),
               ("output_net.3.weight", (coemb, Hm)), ("output_net.3.bias", (coemb,))])
    return {"movement_encoder": movement, "text_encoder": text, "motion_encoder": motion}


def _t2m_words(n):
    words = []
    for w in _WORDS.split():
        if w not in words:
            words.append(w)
    i = 0
    while len(words) < n:  # filler: lowercase ASCII letters only, like the real list
        s, k = "", i
        while True:
            s = chr(97 + k % 26) + s
            k //= 26
            if k == 0:
                break
        i += 1
        if "q" + s not in words:
            words.append("q" + s)
    return words[:n]


def write_t2m(out_dir, size="small", seed=0):
    cfg = SIZES[size]["t2m"]
    init = _Init(seed + 3000)
    obj = {}
    for sub, ks in t2m_keys(**cfg).items():
        sd = collections.OrderedDict()
        for k, shape in ks:
            if k == "hidden":
                sd[k] = init.normal(shape, 0.1)
            elif k.startswith("gru."):
                sd[k] = init.uniform(shape, 1.0 / math.sqrt(shape[0] // 3))  # PyTorch's GRU init, H = rows / 3
            elif k == "output_net.1.weight":
                sd[k] = init.ln_w(shape[0])
            elif len(shape) == 1:
                sd[k] = init.bias(shape[0])
            else:
                sd[k] = init.mat(*shape)
        obj[sub] = sd
    adam = lambda n: {"state": {}, "param_groups": [{"lr": 1e-4, "betas": (0.9, 0.999), "eps": 1e-8,  # noqa: E731
                                                     "weight_decay": 0, "amsgrad": False, "params": list(range(n))}]}
    obj["opt_text_encoder"] = adam(len(obj["text_encoder"]))
    obj["opt_motion_encoder"] = adam(len(obj["motion_encoder"]))
    obj["epoch"] = 97
    obj["iter"] = 123456
    mdir = os.path.join(out_dir, "t2m", "text_mot_match", "model")
    os.makedirs(mdir, exist_ok=True)
    torch.save(obj, os.path.join(mdir, "finest.tar"))
    gdir = os.path.join(out_dir, "glove")
    os.makedirs(gdir, exist_ok=True)
    words = _t2m_words(cfg["n_words"])
    rng = np.random.default_rng(seed + 4000)
    np.save(os.path.join(gdir, "our_vab_data.npy"), (rng.standard_normal((len(words), cfg["dim_word"])) * 0.4)
            .astype(np.float32))
    with open(os.path.join(gdir, "our_vab_words.pkl"), "wb") as f:
        pickle.dump(words, f, protocol=3)
    with open(os.path.join(gdir, "our_vab_idx.pkl"), "wb") as f:
        pickle.dump({w: i for i, w in enumerate(words)}, f, protocol=3)
    ddir = os.path.join(out_dir, "dataset")
    os.makedirs(ddir, exist_ok=True)
    n = cfg["dim_pose"]
    std = np.empty(n, np.float64)
    per = rng.uniform(0.01, 0.5, n)
    for a, b in FEATURE_GROUPS:
        std[a:b] = per[a:b].mean()
    np.save(os.path.join(ddir, "t2m_mean.npy"), rng.standard_normal(n) * 0.3)
    np.save(os.path.join(ddir, "t2m_std.npy"), std)
    return os.path.join(mdir, "finest.tar")


def write_all(out, size="small", seed=0, bert_format="both", prefix=True, what=("mdm", "bert", "stats", "t2m")):
    paths = {}
    if "mdm" in what:
        paths["mdm"] = write_mdm(os.path.join(out, "mdm"), size, seed)
    if "bert" in what:
        paths["bert"] = write_bert(os.path.join(out, "distilbert-base-uncased"), size, seed, bert_format, prefix)
    if "stats" in what:
        write_stats(os.path.join(out, "HumanML3D"), seed)
        paths["mean"] = os.path.join(out, "HumanML3D", "Mean.npy")
        paths["std"] = os.path.join(out, "HumanML3D", "Std.npy")
    if "t2m" in what:
        paths["t2m"] = write_t2m(out, size, seed)
    return paths


def main():
    ap = argparse.ArgumentParser(description="Write layout twins of the MDM / DistilBERT / T2M releases.")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--size", choices=sorted(SIZES), default="small")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bert-format", choices=["bin", "safetensors", "both"], default="both")
    ap.add_argument("--no-prefix", action="store_true", help='DistilBERT keys without "distilbert."')
    ap.add_argument("--what", default="mdm,bert,stats,t2m", help="comma list of mdm,bert,stats,t2m")
    a = ap.parse_args()
    what = [w.strip() for w in a.what.split(",") if w.strip()]
    bad = set(what) - {"mdm", "bert", "stats", "t2m"}
    if bad:
        ap.error("unknown --what entries: %s" % ", ".join(sorted(bad)))
    for k, v in write_all(a.out, a.size, a.seed, a.bert_format, not a.no_prefix, what).items():
        print("%-5s %s" % (k, v))


if __name__ == "__main__":
    main()
