"""gen_bert.py — fixtures for test/test_bert.cpp: DistilBERT twins as .mact
containers in every storage type, a padded batch of prompt ids with its
attention mask, and PyTorch's last_hidden_state (test/ref/distilbert_ref.py)
for each container, computed on the weights read back from the container.

  /usr/bin/python3 test/ref/gen_bert.py --out build/fixtures/bert/

Files (all in --out):
  ids.npy, mask.npy             int32 [B, n], right-padded batch (mask 1 = real token)
  hf_ids.npy, hf_mask.npy       the input of HF's DistilBERT integration test (key 0 masked)
  <twin>_<storage>.mact         twin = small | full | odd, storage = f32 | f16 | bf16 | q8_0
  ref_<twin>_<storage>.npy      PyTorch on the weights stored in that container
  ref_<twin>_src.npy            PyTorch on the float32 source weights
  ref_<twin>_q8_0_actq.npy      PyTorch on the q8_0 weights with Q8_0-rounded linear inputs
  ref_full_f32_hf.npy           PyTorch on hf_ids/hf_mask, full twin
  bad_*.mact                    the odd twin with one defect each (bert_load errors)
"""
import argparse
import os
import sys
import tempfile
import time

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

import distilbert_ref  # noqa: E402
from weights_converter import convert, twins  # noqa: E402
from weights_converter.mact import write_mact  # noqa: E402

STORAGES = ("f32", "f16", "bf16", "q8_0")
PREFIX = "bert."

# "a person walks forward and then turns around to the left", "a man jumps",
# "someone is dancing slowly while waving both hands", "sit down" (bert-base-uncased ids)
PROMPTS = [
    [101, 1037, 2711, 7365, 2830, 1998, 2059, 4332, 2105, 2000, 1996, 2187, 102],
    [101, 1037, 2158, 14523, 102],
    [101, 2619, 2003, 5613, 3254, 2096, 12015, 2119, 2398, 102],
    [101, 4133, 2091, 102],
]
HF_IDS = [[0, 345, 232, 328, 740, 140, 1695, 69, 6078, 1588, 2]]
HF_MASK = [[0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]]


def padded_batch():
    n = max(len(p) for p in PROMPTS)
    ids = np.zeros((len(PROMPTS), n), dtype=np.int32)
    mask = np.zeros((len(PROMPTS), n), dtype=np.int32)
    for i, p in enumerate(PROMPTS):
        ids[i, :len(p)] = p
        mask[i, :len(p)] = 1
    return ids, mask


def random_distilbert(hp, seed):
    """Seeded weights in HF DistilBertModel layout (for the odd-head-dim model)."""
    rng = np.random.default_rng(seed)
    D, Hd = hp["dim"], hp["hidden_dim"]

    def mat(*shape, std=0.05):
        return (rng.standard_normal(shape, dtype=np.float32) * np.float32(std)).astype(np.float32)

    a = {
        "embeddings.word_embeddings.weight": mat(hp["vocab_size"], D, std=0.5),
        "embeddings.position_embeddings.weight": mat(hp["max_positions"], D, std=0.2),
        "embeddings.LayerNorm.weight": 1 + mat(D, std=0.1),
        "embeddings.LayerNorm.bias": mat(D, std=0.1),
    }
    for i in range(hp["n_layers"]):
        p = "transformer.layer.%d." % i
        for lin, (o, n_in) in {"attention.q_lin": (D, D), "attention.k_lin": (D, D), "attention.v_lin": (D, D),
                               "attention.out_lin": (D, D), "ffn.lin1": (Hd, D), "ffn.lin2": (D, Hd)}.items():
            a[p + lin + ".weight"] = mat(o, n_in, std=1.0 / np.sqrt(n_in))
            a[p + lin + ".bias"] = mat(o, std=0.1)
        for ln in ("sa_layer_norm", "output_layer_norm"):
            a[p + ln + ".weight"] = 1 + mat(D, std=0.1)
            a[p + ln + ".bias"] = mat(D, std=0.1)
    return a


def metadata(hp, eps=1e-12):
    m = {"general.architecture": "distilbert", "general.name": "gen_bert twin"}
    for k in distilbert_ref.HP_KEYS:
        m[PREFIX + k] = int(hp[k])
    m[PREFIX + "ln_eps"] = float(eps)
    return m


def tensor_list(arrays, storage):
    """Storage per tensor by the converter's rule: linear matrices and the word table
    take `storage`; positions, biases and norms stay f32."""
    keep = {PREFIX + "embeddings.position_embeddings.weight"}
    return [(PREFIX + k, v, convert.storage_for(PREFIX + k, v, storage, keep)) for k, v in arrays.items()]


def twin_arrays(name, tmp):
    """The layout twin of a HF distilbert-base-uncased folder (weights_converter/twins.py),
    read back through the converter's own reader, as {HF key without prefix: float32}."""
    folder = twins.write_bert(os.path.join(tmp, name), size=name, seed=0, fmt="safetensors")
    cfg, sd, _, _, _ = convert.load_bert(folder, "safetensors")
    hp = {"dim": cfg["dim"], "n_layers": cfg["n_layers"], "n_heads": cfg["n_heads"], "hidden_dim": cfg["hidden_dim"],
          "max_positions": cfg["max_position_embeddings"], "vocab_size": cfg["vocab_size"]}
    keys = [k for k, _ in twins.bert_keys(hp["dim"], hp["n_layers"], hp["hidden_dim"], hp["vocab_size"],
                                          hp["max_positions"])]
    return hp, {k: np.ascontiguousarray(sd[k], dtype=np.float32) for k in keys}


def write_twin(out, name, hp, arrays, storages, ids, mask, log):
    src = distilbert_ref.from_arrays(hp, arrays)
    np.save(os.path.join(out, "ref_%s_src.npy" % name), distilbert_ref.encode(src, ids, mask))
    for s in storages:
        path = os.path.join(out, "%s_%s.mact" % (name, s))
        write_mact(path, metadata(hp), tensor_list(arrays, s))
        model = distilbert_ref.from_mact(path, PREFIX)  # exactly the values the C++ side reads
        np.save(os.path.join(out, "ref_%s_%s.npy" % (name, s)), distilbert_ref.encode(model, ids, mask))
        if s == "q8_0":
            distilbert_ref.quantize_linear_inputs(model)
            np.save(os.path.join(out, "ref_%s_q8_0_actq.npy" % name), distilbert_ref.encode(model, ids, mask))
        log("%s_%s" % (name, s))
    return src


def write_bad(out, hp, arrays):
    """Containers bert_load must reject, each naming the defect."""
    def save(name, meta, tl):
        write_mact(os.path.join(out, "bad_%s.mact" % name), meta, tl)

    meta = metadata(hp)
    base = tensor_list(arrays, "f32")
    save("missing_tensor", meta, [t for t in base if t[0] != PREFIX + "transformer.layer.1.ffn.lin2.bias"])
    k = PREFIX + "transformer.layer.0.attention.k_lin.weight"
    save("shape", meta, [(n, a[:, :-32] if n == k else a, s) for n, a, s in base])
    ln = PREFIX + "transformer.layer.1.sa_layer_norm.weight"
    save("norm_type", meta, [(n, a, "f16" if n == ln else s) for n, a, s in base])
    pe = PREFIX + "embeddings.position_embeddings.weight"
    save("pos_type", meta, [(n, a, "bf16" if n == pe else s) for n, a, s in base])
    save("missing_key", {k2: v for k2, v in meta.items() if k2 != PREFIX + "n_heads"}, base)
    bad_heads = dict(meta)
    bad_heads[PREFIX + "n_heads"] = 5  # 96 is not a multiple of 5
    save("heads", bad_heads, base)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    torch.manual_seed(0)
    t0 = time.time()

    def log(what):
        print("gen_bert: %-12s %.1f s" % (what, time.time() - t0), flush=True)

    ids, mask = padded_batch()
    np.save(os.path.join(args.out, "ids.npy"), ids)
    np.save(os.path.join(args.out, "mask.npy"), mask)
    np.save(os.path.join(args.out, "hf_ids.npy"), np.array(HF_IDS, dtype=np.int32))
    np.save(os.path.join(args.out, "hf_mask.npy"), np.array(HF_MASK, dtype=np.int32))

    # A model of our own with head_dim 24, so 1/sqrt(head_dim) is not a power of two.
    odd_hp = {"dim": 96, "n_layers": 2, "n_heads": 4, "hidden_dim": 160, "max_positions": 64,
              "vocab_size": 30522}
    odd = random_distilbert(odd_hp, seed=7)
    write_twin(args.out, "odd", odd_hp, odd, ("f32",), ids, mask, log)
    write_bad(args.out, odd_hp, odd)

    for name in ("small", "full"):
        with tempfile.TemporaryDirectory(dir=args.out) as tmp:
            hp, arrays = twin_arrays(name, tmp)
        src = write_twin(args.out, name, hp, arrays, STORAGES, ids, mask, log)
        if name == "full":
            hf = distilbert_ref.encode(src, np.array(HF_IDS), np.array(HF_MASK))
            np.save(os.path.join(args.out, "ref_full_f32_hf.npy"), hf)
        # how much the padding mask matters on this twin (a masking bug must exceed the 1e-4 bound)
        nomask = distilbert_ref.encode(src, ids, np.ones_like(mask))
        real = mask.astype(bool)
        print("gen_bert: %s: ignoring the mask moves real tokens by up to %.3g" % (
            name, float(np.abs(nomask - distilbert_ref.encode(src, ids, mask))[real].max())))
        del arrays, src
    log("done")


if __name__ == "__main__":
    main()
