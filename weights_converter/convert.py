"""Converts the public checkpoints into .mact containers (names: README.md).

    convert.py mdm --mdm model000600000.pt --bert distilbert-base-uncased/ \
                   --mean Mean.npy --std Std.npy --type q8_0 -o model.mact
    convert.py t2m --ckpt t2m/text_mot_match/model/finest.tar --glove glove/ \
                   --mean dataset/t2m_mean.npy --std dataset/t2m_std.npy --type f32 -o eval.mact

Pickled inputs (.pt, .bin, .tar, .pkl) are read with a restricted unpickler that
only rebuilds tensors and plain containers; --unsafe-pickle lifts that for
checkpoints you trust that pickle other objects.
"""
import argparse
import json
import os
import pickle
import struct
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mact  # noqa: E402
import twins  # noqa: E402  (key tables and the positional table formula)


class ConvertError(Exception):
    pass


# ---------------------------------------------------------------- safe loading
_ALLOWED = {
    ("collections", "OrderedDict"), ("torch._utils", "_rebuild_tensor_v2"), ("torch._utils", "_rebuild_tensor"),
    ("torch._utils", "_rebuild_parameter"), ("torch._utils", "_rebuild_parameter_with_state"),
    ("torch", "Size"), ("numpy.core.multiarray", "scalar"), ("numpy", "dtype"),
    ("builtins", "set"), ("builtins", "frozenset"), ("builtins", "slice"),
}


class _RestrictedUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if (module, name) in _ALLOWED or (module == "torch" and name.endswith("Storage")):
            return super().find_class(module, name)
        raise pickle.UnpicklingError("refusing to load %s.%s (rerun with --unsafe-pickle if you trust the file)"
                                     % (module, name))


class _RestrictedPickleModule:
    Unpickler = _RestrictedUnpickler
    UnpicklingError = pickle.UnpicklingError

    @staticmethod
    def load(f, **kw):
        return _RestrictedUnpickler(f, **kw).load()


def _restricted_torch_load(path):
    """torch.load with our unpickler. torch 1.13's torch.load replaces any pickle_module by
    plain pickle unless weights_only=True, and its weights_only unpickler cannot read floats
    (optimizer states in finest.tar), so the two format readers are called directly here."""
    import torch
    S = torch.serialization
    if all(hasattr(S, n) for n in ("_open_file_like", "_is_zipfile", "_open_zipfile_reader", "_load",
                                       "_legacy_load")):
        with S._open_file_like(path, "rb") as f:
            if S._is_zipfile(f):
                with S._open_zipfile_reader(f) as z:
                    return S._load(z, "cpu", _RestrictedPickleModule, encoding="utf-8")
            return S._legacy_load(f, "cpu", _RestrictedPickleModule, encoding="utf-8")
    return torch.load(path, map_location="cpu", weights_only=True)  # newer torch: its own safe loader


def torch_load(path, unsafe=False):
    import torch
    if not os.path.isfile(path):
        raise ConvertError("no such file: %s" % path)
    try:
        if unsafe:
            return torch.load(path, map_location="cpu")
        return _restricted_torch_load(path)
    except pickle.UnpicklingError as e:
        raise ConvertError("%s: %s" % (path, e))
    except Exception as e:  # torch raises RuntimeError/EOFError/zip errors on damaged files
        raise ConvertError("%s: cannot be read by torch.load (%s: %s)" % (path, type(e).__name__, e))


def pickle_load(path, unsafe=False):
    with open(path, "rb") as f:
        try:
            return pickle.load(f) if unsafe else _RestrictedUnpickler(f).load()
        except Exception as e:
            raise ConvertError("%s: %s" % (path, e))


_ST_DTYPES = {"F32": "<f4", "F16": "<f2", "F64": "<f8", "I64": "<i8", "I32": "<i4", "I16": "<i2", "I8": "i1",
              "U8": "u1", "BOOL": "?", "BF16": "bf16"}


def read_safetensors(path):
    """Own reader of the safetensors layout (docs/container.md §8.1), with its validation rules."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        head = f.read(8)
        if len(head) != 8:
            raise ConvertError("%s: truncated safetensors header" % path)
        (n,) = struct.unpack("<Q", head)
        if n > 100_000_000 or 8 + n > size:
            raise ConvertError("%s: header length %d is invalid for a %d-byte file" % (path, n, size))
        raw = f.read(n)
        if not raw.startswith(b"{"):
            raise ConvertError("%s: header is not a JSON object" % path)
        try:
            header = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ConvertError("%s: bad JSON header (%s)" % (path, e))
        buf = f.read()
    header.pop("__metadata__", None)
    spans = []
    out = {}
    for name, info in header.items():
        try:
            dt, shape, (b, e) = info["dtype"], [int(s) for s in info["shape"]], info["data_offsets"]
        except (KeyError, TypeError, ValueError):
            raise ConvertError("%s: tensor '%s' has a malformed entry" % (path, name))
        if dt not in _ST_DTYPES:
            raise ConvertError("%s: tensor '%s' has unsupported dtype %s" % (path, name, dt))
        width = 2 if dt == "BF16" else np.dtype(_ST_DTYPES[dt]).itemsize
        numel = int(np.prod(shape, dtype=np.int64)) if shape else 1
        if not (0 <= b <= e <= len(buf)) or e - b != numel * width:
            raise ConvertError("%s: tensor '%s' offsets [%d, %d) do not fit %s %s" % (path, name, b, e, dt, shape))
        spans.append((b, e, name))
        chunk = buf[b:e]
        if dt == "BF16":
            a = mact.bf16_bits_to_f32(np.frombuffer(chunk, dtype="<u2"))
        else:
            a = np.frombuffer(chunk, dtype=_ST_DTYPES[dt])
        out[name] = a.reshape(shape)
    spans.sort()
    pos = 0
    for b, e, name in spans:
        if b != pos:
            raise ConvertError("%s: tensor '%s' starts at %d, expected %d (hole or overlap)" % (path, name, b, pos))
        pos = e
    if pos != len(buf):
        raise ConvertError("%s: %d bytes after the last tensor" % (path, len(buf) - pos))
    return out


def to_numpy(v, where):
    import torch
    if isinstance(v, torch.Tensor):
        return v.detach().cpu().float().numpy() if v.is_floating_point() else v.detach().cpu().numpy()
    if isinstance(v, np.ndarray):
        return v
    raise ConvertError("%s is a %s, not a tensor" % (where, type(v).__name__))


def _short(keys, n=6):
    keys = sorted(keys)
    s = ", ".join(keys[:n])
    return s + (" (and %d more)" % (len(keys) - n) if len(keys) > n else "")


def check_keys(sd, expected, where, optional=(), ignore=lambda k: False):
    """expected: list of (key, shape). Raises on missing / unexpected keys and wrong shapes."""
    exp = dict(expected)
    have = {k for k in sd if not ignore(k)}
    missing = [k for k in exp if k not in have and k not in optional]
    unexpected = [k for k in have if k not in exp]
    if missing:
        raise ConvertError("%s: missing keys: %s" % (where, _short(missing)))
    if unexpected:
        raise ConvertError("%s: unexpected keys: %s" % (where, _short(unexpected)))
    for k, shape in expected:
        if k in sd and tuple(sd[k].shape) != tuple(shape):
            raise ConvertError("%s: '%s' has shape %s but %s is expected" % (where, k, list(sd[k].shape), list(shape)))


def load_array(path, what):
    if not os.path.isfile(path):
        raise ConvertError("%s: no such file: %s" % (what, path))
    try:
        return np.load(path, allow_pickle=False)
    except Exception as e:
        raise ConvertError("%s: %s is not a plain .npy array (%s)" % (what, path, e))


def load_stats(mean_path, std_path, n):
    mean, std = load_array(mean_path, "--mean"), load_array(std_path, "--std")
    for a, p in ((mean, mean_path), (std, std_path)):
        if a.shape != (n,) or a.dtype.kind != "f":
            raise ConvertError("%s: expected float ({},) but got %s %s".format(n) % (p, a.dtype, a.shape))
        if not np.isfinite(a).all():
            raise ConvertError("%s: has NaN or Inf values" % p)
    if (std <= 0).any():
        raise ConvertError("%s: std must be positive (entry %d is %g)" % (std_path, int(np.argmin(std)), std.min()))
    return mean, std


# ---------------------------------------------------------------- DistilBERT
def read_vocab(path):
    """vocab.txt lines as the Rust tokenizer reads them: split on \\n, strip \\r and trailing whitespace."""
    with open(path, "rb") as f:
        data = f.read()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConvertError("%s is not UTF-8 (%s)" % (path, e))
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [line.rstrip() for line in lines]


def load_bert(folder, which="auto", unsafe=False):
    cfg_path = os.path.join(folder, "config.json")
    if not os.path.isfile(cfg_path):
        raise ConvertError("--bert %s: no config.json (expected a Hugging Face DistilBERT folder)" % folder)
    with open(cfg_path) as f:
        cfg = json.load(f)
    for k in ("dim", "n_layers", "n_heads", "hidden_dim", "vocab_size", "max_position_embeddings"):
        if not isinstance(cfg.get(k), int):
            raise ConvertError("%s: '%s' missing or not an integer" % (cfg_path, k))
    if cfg.get("activation", "gelu") != "gelu":
        raise ConvertError("%s: activation '%s' is not supported (only exact 'gelu')" % (cfg_path, cfg["activation"]))
    if cfg["dim"] % cfg["n_heads"]:
        raise ConvertError("%s: dim %d is not a multiple of n_heads %d" % (cfg_path, cfg["dim"], cfg["n_heads"]))
    st_path, bin_path = os.path.join(folder, "model.safetensors"), os.path.join(folder, "pytorch_model.bin")
    if which == "auto":
        which = "safetensors" if os.path.isfile(st_path) else "bin"
    if which == "safetensors":
        if not os.path.isfile(st_path):
            raise ConvertError("--bert %s: no model.safetensors" % folder)
        raw, src = read_safetensors(st_path), st_path
    else:
        if not os.path.isfile(bin_path):
            raise ConvertError("--bert %s: neither model.safetensors nor pytorch_model.bin" % folder)
        obj, src = torch_load(bin_path, unsafe), bin_path
        if not isinstance(obj, dict):
            raise ConvertError("%s: expected a state dict, got %s" % (bin_path, type(obj).__name__))
        raw = obj
    sd = {}
    for k, v in raw.items():
        if k.startswith("vocab_") or k.endswith("embeddings.position_ids"):
            continue  # MLM head and a non-persistent buffer: AutoModel ignores them
        name = k[len("distilbert."):] if k.startswith("distilbert.") else k
        if name in sd:
            raise ConvertError("%s: '%s' appears with and without the distilbert. prefix" % (src, name))
        sd[name] = to_numpy(v, "%s['%s']" % (src, k))
    keys = twins.bert_keys(cfg["dim"], cfg["n_layers"], cfg["hidden_dim"], cfg["vocab_size"],
                           cfg["max_position_embeddings"])
    check_keys(sd, keys, src)
    vocab_path = os.path.join(folder, "vocab.txt")
    if not os.path.isfile(vocab_path):
        raise ConvertError("--bert %s: no vocab.txt" % folder)
    vocab = read_vocab(vocab_path)
    if len(vocab) != cfg["vocab_size"]:
        raise ConvertError("%s has %d tokens but config.json says vocab_size %d" % (vocab_path, len(vocab),
                                                                                    cfg["vocab_size"]))
    lower = True
    tc = os.path.join(folder, "tokenizer_config.json")
    if os.path.isfile(tc):
        with open(tc) as f:
            lower = bool(json.load(f).get("do_lower_case", True))
    return cfg, sd, vocab, lower, src


# ---------------------------------------------------------------- MDM
def load_mdm(path, which="auto", unsafe=False):
    obj = torch_load(path, unsafe)
    args = {}
    args_path = os.path.join(os.path.dirname(os.path.abspath(path)), "args.json")
    if os.path.isfile(args_path):
        with open(args_path) as f:
            args = json.load(f)
    if not isinstance(obj, dict):
        raise ConvertError("%s: expected a dict, got %s" % (path, type(obj).__name__))
    if "model" in obj or "model_avg" in obj:
        use_avg = which == "avg" or (which == "auto" and args.get("use_ema", True))
        if use_avg and "model_avg" in obj:
            key = "model_avg"
        elif which == "avg":
            raise ConvertError("%s: --weights avg but the file has no 'model_avg'" % path)
        elif "model" in obj:
            key = "model"
        else:
            key = "model_avg"
        sd, where = obj[key], "%s ['%s']" % (path, key)
    else:
        if which in ("avg", "model"):
            raise ConvertError("%s: --weights %s but the file is a bare state dict" % (path, which))
        sd, key, where = obj, "state_dict", path
    if not isinstance(sd, dict):
        raise ConvertError("%s is a %s, not a state dict" % (where, type(sd).__name__))
    sd = {k: to_numpy(v, "%s['%s']" % (where, k)) for k, v in sd.items() if not k.startswith("clip_model.")}
    for k in ("input_process.poseEmbedding.weight", "seqTransDecoder.layers.0.linear1.weight", "embed_text.weight"):
        if k not in sd:
            raise ConvertError("%s: missing key '%s'" % (where, k))
    D, n_feat = sd["input_process.poseEmbedding.weight"].shape
    ff = sd["seqTransDecoder.layers.0.linear1.weight"].shape[0]
    text_dim = sd["embed_text.weight"].shape[1]
    layer_ids = {int(k.split(".")[2]) for k in sd if k.startswith("seqTransDecoder.layers.") and
                 k.split(".")[2].isdigit()}
    layers = max(layer_ids) + 1
    pe_len = sd["sequence_pos_encoder.pe"].shape[0] if "sequence_pos_encoder.pe" in sd else 5000
    expected = twins.mdm_keys(D, layers, ff, n_feat, text_dim, pe_len)
    # The loader rebuilds both positional tables, so a file may lack them (docs/backbone.md §2.3).
    check_keys(sd, expected, where, optional=("sequence_pos_encoder.pe", "embed_timestep.sequence_pos_encoder.pe"))
    hp = {"latent_dim": int(D), "layers": int(layers), "ff_size": int(ff), "n_features": int(n_feat),
          "text_dim": int(text_dim)}
    for a, h in (("latent_dim", "latent_dim"), ("layers", "layers")):
        if a in args and int(args[a]) != hp[h]:
            raise ConvertError("%s says %s = %s but the checkpoint shapes give %d" % (args_path, a, args[a], hp[h]))
    if args.get("arch", "trans_dec") != "trans_dec":
        raise ConvertError("%s: arch '%s' is not supported (only trans_dec)" % (args_path, args["arch"]))
    if args.get("text_encoder_type", "bert") != "bert":
        raise ConvertError("%s: text_encoder_type '%s' is not supported (only bert)" % (args_path,
                                                                                      args["text_encoder_type"]))
    if args.get("emb_trans_dec", False):
        raise ConvertError("%s: emb_trans_dec = true is not supported" % args_path)
    hp["heads"] = int(args.get("num_heads", args.get("heads", 4)))
    if D % hp["heads"]:
        raise ConvertError("latent_dim %d is not a multiple of heads %d" % (D, hp["heads"]))
    hp["diffusion_steps"] = int(args.get("diffusion_steps", 50))
    hp["noise_schedule"] = str(args.get("noise_schedule", "cosine"))
    hp["sigma_small"] = bool(args.get("sigma_small", True))
    hp["mask_frames"] = bool(args.get("mask_frames", True))
    hp["cond_mask_prob"] = float(args.get("cond_mask_prob", 0.1))
    hp["pos_embed_max_len"] = int(args.get("pos_embed_max_len", pe_len))
    return sd, key, hp, args_path if args else None


def storage_for(name, a, storage, keep_f32=()):
    """Matrices take the chosen type; vectors, 3-D/4-D tensors and tables listed in keep_f32 stay f32.
    Q8_0 needs rows of whole blocks: other matrices fall back to f32."""
    if a.ndim != 2 or name in keep_f32:
        return "f32"
    if storage == "q8_0" and a.shape[-1] % mact.QK8_0:
        return "f32"
    return storage


def report_errors(tensors):
    """Prints the worst per-tensor rounding error of the stored types; returns (worst_abs, worst_rel)."""
    rows = []
    for name, a, st in tensors:
        if st == "f32":
            continue
        err = np.abs(mact.storage_roundtrip(a, st) - a)
        amax = float(np.abs(a).max())
        rows.append((float(err.max()), float(err.max()) / amax if amax else 0.0, name, st))
    if not rows:
        print("all tensors stored as f32: no rounding error")
        return 0.0, 0.0
    wa, wr = max(rows), max(rows, key=lambda r: r[1])
    print("worst max-abs error : %.3e  (%s, %s)" % (wa[0], wa[2], wa[3]))
    print("worst relative error: %.3e  (%s, %s; max|err| / max|x|)" % (wr[1], wr[2], wr[3]))
    return wa[0], wr[1]


def write_container(out, meta, tensors, t0):
    info = mact.write_mact(out, meta, tensors)
    counts = {}
    for _, (st, _) in info["tensors"].items():
        counts[st] = counts.get(st, 0) + 1
    print("wrote %s: %d tensors (%s), %d metadata keys, %.1f MB in %.1f s" % (
        out, len(tensors), ", ".join("%d %s" % (v, k) for k, v in sorted(counts.items())), len(meta),
        info["file_size"] / 1e6, time.time() - t0))
    return info


def convert_mdm(a):
    t0 = time.time()
    cfg, bsd, vocab, lower, bert_src = load_bert(a.bert, a.bert_weights, a.unsafe_pickle)
    sd, which, hp, args_path = load_mdm(a.mdm, a.weights, a.unsafe_pickle)
    if hp["text_dim"] != cfg["dim"]:
        raise ConvertError("embed_text takes %d features but the DistilBERT dim is %d" % (hp["text_dim"], cfg["dim"]))
    mean, std = load_stats(a.mean, a.std, hp["n_features"])
    rows = max(a.pe_rows, 196, hp["diffusion_steps"])
    pe = twins.positional_table(max(hp["pos_embed_max_len"], rows), hp["latent_dim"]).numpy()[:rows]
    if "sequence_pos_encoder.pe" in sd:
        d = float(np.abs(sd["sequence_pos_encoder.pe"][:rows] - pe).max())
        print("positional table: rebuilt as MDM's loader does; max |diff| to the checkpoint copy %.3g" % d)
    guidance = a.guidance if hp["cond_mask_prob"] > 0 else 1.0  # docs/backbone.md §2.1: no CFG without condition dropout
    meta = {
        "general.architecture": "mdm_trans_dec",
        "general.name": a.name or os.path.basename(os.path.dirname(os.path.abspath(a.mdm))),
        "general.source": "%s ['%s'] + %s" % (os.path.basename(a.mdm), which, os.path.basename(bert_src)),
        "general.storage": a.type,
        "bert.dim": cfg["dim"], "bert.n_layers": cfg["n_layers"], "bert.n_heads": cfg["n_heads"],
        "bert.hidden_dim": cfg["hidden_dim"], "bert.max_positions": cfg["max_position_embeddings"],
        "bert.vocab_size": cfg["vocab_size"], "bert.ln_eps": 1e-12,
        "tokenizer.vocab": vocab, "tokenizer.do_lower_case": lower,
        "mdm.latent_dim": hp["latent_dim"], "mdm.layers": hp["layers"], "mdm.heads": hp["heads"],
        "mdm.ff_size": hp["ff_size"], "mdm.n_features": hp["n_features"], "mdm.text_dim": hp["text_dim"],
        "mdm.diffusion_steps": hp["diffusion_steps"], "mdm.ln_eps": 1e-5, "mdm.noise_schedule": hp["noise_schedule"],
        "mdm.sigma_small": hp["sigma_small"], "mdm.guidance_scale": float(guidance),
        "mdm.mask_frames": hp["mask_frames"], "mdm.cond_mask_prob": hp["cond_mask_prob"],
        "motion.mean": mean.astype(np.float32), "motion.std": std.astype(np.float32),
    }
    if mean.dtype == np.float64:
        meta["motion.mean_f64"], meta["motion.std_f64"] = mean, std
    keep = {"bert.embeddings.position_embeddings.weight"}
    tensors = []
    for k, _ in twins.bert_keys(cfg["dim"], cfg["n_layers"], cfg["hidden_dim"], cfg["vocab_size"],
                                cfg["max_position_embeddings"]):
        n = "bert." + k
        tensors.append((n, bsd[k].astype(np.float32), storage_for(n, bsd[k], a.type, keep)))
    for k, _ in twins.mdm_keys(hp["latent_dim"], hp["layers"], hp["ff_size"], hp["n_features"], hp["text_dim"], 1):
        if k == "embed_timestep.sequence_pos_encoder.pe":
            continue
        n = "mdm." + k
        v = pe if k == "sequence_pos_encoder.pe" else sd[k].astype(np.float32)
        tensors.append((n, v, storage_for(n, v, a.type)))
    print("MDM %s: latent %d, %d layers, %d heads, ff %d, text %d, %d steps; weights '%s'%s" % (
        a.mdm, hp["latent_dim"], hp["layers"], hp["heads"], hp["ff_size"], hp["text_dim"], hp["diffusion_steps"],
        which, "" if args_path else " (no args.json: defaults)"))
    print("DistilBERT %s: dim %d, %d layers, %d heads, hidden %d, vocab %d" % (
        bert_src, cfg["dim"], cfg["n_layers"], cfg["n_heads"], cfg["hidden_dim"], cfg["vocab_size"]))
    report_errors(tensors)
    return write_container(a.output, meta, tensors, t0)


def convert_t2m(a):
    t0 = time.time()
    obj = torch_load(a.ckpt, a.unsafe_pickle)
    if not isinstance(obj, dict):
        raise ConvertError("%s: expected a dict, got %s" % (a.ckpt, type(obj).__name__))
    subs = ("text_encoder", "motion_encoder", "movement_encoder")
    for s in subs:
        if s not in obj or not isinstance(obj[s], dict):
            raise ConvertError("%s: missing state dict '%s' (keys: %s)" % (a.ckpt, s, _short(map(str, obj))))
    sds = {s: {k: to_numpy(v, "%s['%s']['%s']" % (a.ckpt, s, k)) for k, v in obj[s].items()} for s in subs}
    try:
        dims = dict(dim_word=sds["text_encoder"]["pos_emb.weight"].shape[0],
                    dim_pos=sds["text_encoder"]["pos_emb.weight"].shape[1],
                    text_hidden=sds["text_encoder"]["hidden"].shape[2],
                    motion_hidden=sds["motion_encoder"]["hidden"].shape[2],
                    coemb=sds["text_encoder"]["output_net.3.weight"].shape[0],
                    movement_hidden=sds["movement_encoder"]["main.0.weight"].shape[0],
                    movement_latent=sds["movement_encoder"]["out_net.weight"].shape[0],
                    dim_pose=sds["movement_encoder"]["main.0.weight"].shape[1] + 4)
    except (KeyError, IndexError) as e:
        raise ConvertError("%s: cannot read the network sizes (%s missing or malformed)" % (a.ckpt, e))
    dims = {k: int(v) for k, v in dims.items()}
    table = twins.t2m_keys(**dims)
    for s in subs:
        check_keys(sds[s], table[s], "%s ['%s']" % (a.ckpt, s))
    vec = load_array(os.path.join(a.glove, "our_vab_data.npy"), "--glove")
    words = pickle_load(os.path.join(a.glove, "our_vab_words.pkl"), a.unsafe_pickle)
    idx = pickle_load(os.path.join(a.glove, "our_vab_idx.pkl"), a.unsafe_pickle)
    if not isinstance(words, list) or not all(isinstance(w, str) for w in words):
        raise ConvertError("our_vab_words.pkl: expected a list of str")
    if not isinstance(idx, dict) or len(idx) != len(words) or any(idx.get(w) != i for i, w in enumerate(words)):
        raise ConvertError("our_vab_idx.pkl does not map each word of our_vab_words.pkl to its position")
    if vec.shape != (len(words), dims["dim_word"]):
        raise ConvertError("our_vab_data.npy has shape %s, expected (%d, %d)" % (vec.shape, len(words), dims["dim_word"]))
    mean, std = load_stats(a.mean, a.std, dims["dim_pose"])
    meta = {
        "general.architecture": "t2m_evaluator",
        "general.name": a.name or "t2m_text_mot_match",
        "general.source": os.path.basename(a.ckpt),
        "general.storage": a.type,
        "t2m.dim_word": dims["dim_word"], "t2m.dim_pos_ohot": dims["dim_pos"],
        "t2m.dim_text_hidden": dims["text_hidden"], "t2m.dim_motion_hidden": dims["motion_hidden"],
        "t2m.dim_coemb_hidden": dims["coemb"], "t2m.dim_movement_enc_hidden": dims["movement_hidden"],
        "t2m.dim_movement_latent": dims["movement_latent"], "t2m.dim_pose": dims["dim_pose"],
        "t2m.max_text_len": 20, "t2m.max_motion_length": 196, "t2m.unit_length": 4,
        "t2m.ln_eps": 1e-5, "t2m.leaky_relu_slope": 0.2,
        "t2m.pos_enumerator": list(twins.T2M_POS),
        "t2m.glove.words": words,
        "t2m.mean": mean.astype(np.float32), "t2m.std": std.astype(np.float32),
        "t2m.mean_f64": mean.astype(np.float64), "t2m.std_f64": std.astype(np.float64),
    }
    if isinstance(obj.get("epoch"), int):
        meta["t2m.epoch"] = obj["epoch"]
    tensors = []
    for s in subs:
        for k, _ in table[s]:
            n = "t2m.%s.%s" % (s, k)
            v = sds[s][k].astype(np.float32)
            tensors.append((n, v, storage_for(n, v, a.type)))
    tensors.append(("t2m.glove.vectors", vec.astype(np.float32), "f32"))
    print("T2M %s: word %d, pos %d, text hidden %d, motion hidden %d, co-embedding %d, movement %d/%d, pose %d; "
          "%d GloVe words" % (a.ckpt, dims["dim_word"], dims["dim_pos"], dims["text_hidden"], dims["motion_hidden"],
                              dims["coemb"], dims["movement_hidden"], dims["movement_latent"], dims["dim_pose"],
                              len(words)))
    report_errors(tensors)
    return write_container(a.output, meta, tensors, t0)


def build_parser():
    ap = argparse.ArgumentParser(description="Convert MDM+DistilBERT or the T2M evaluator into a .mact container.")
    sub = ap.add_subparsers(dest="cmd", required=True)

    def common(p):
        p.add_argument("--mean", required=True, help="mean .npy")
        p.add_argument("--std", required=True, help="std .npy")
        p.add_argument("--type", choices=mact.STORAGES, default="f32", help="storage type of weight matrices")
        p.add_argument("-o", "--output", required=True, help="output .mact")
        p.add_argument("--name", help="general.name (default: derived from the input)")
        p.add_argument("--unsafe-pickle", action="store_true",
                       help="use plain torch.load/pickle.load (runs code from the file: trusted files only)")

    m = sub.add_parser("mdm", help="MDM checkpoint + Hugging Face DistilBERT folder")
    m.add_argument("--mdm", required=True, help="MDM checkpoint .pt (args.json beside it is read if present)")
    m.add_argument("--bert", required=True, help="DistilBERT folder (config.json, vocab.txt, weights)")
    m.add_argument("--weights", choices=["auto", "avg", "model"], default="auto",
                   help="auto: 'model_avg' when present (unless args.json has use_ema false), else 'model', else bare")
    m.add_argument("--bert-weights", choices=["auto", "safetensors", "bin"], default="auto",
                   help="auto: model.safetensors if present, else pytorch_model.bin")
    m.add_argument("--guidance", type=float, default=2.5, help="classifier-free guidance scale (default 2.5)")
    m.add_argument("--pe-rows", type=int, default=256, help="rows of the positional table to store")
    common(m)
    t = sub.add_parser("t2m", help="T2M text-motion evaluator finest.tar + GloVe files")
    t.add_argument("--ckpt", required=True, help="t2m/text_mot_match/model/finest.tar")
    t.add_argument("--glove", required=True, help="folder with our_vab_data.npy, our_vab_words.pkl, our_vab_idx.pkl")
    common(t)
    return ap


def main(argv=None):
    ap = build_parser()
    a = ap.parse_args(argv)
    try:
        return convert_mdm(a) if a.cmd == "mdm" else convert_t2m(a)
    except (ConvertError, mact.MactError) as e:
        print("convert.py: error: %s" % e, file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
