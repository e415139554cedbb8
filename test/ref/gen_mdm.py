"""Fixtures for the MDM denoiser, the CFG sampler and the generation API.

Writes layout twins of the MDM + DistilBERT container (seeded random weights
with the real shapes; metadata/tensor names of weights_converter/README.md),
reads them back with weights_converter.mact.read_mact, and runs the PyTorch
reference (test/ref/mdm_ref.py; DistilBERT: test/ref/distilbert_ref.py;
recover_from_ric: test/ref/gen_motion.py) on exactly the stored weights.

  full_<type>.mact   latent 512, 8 layers, 4 heads, FFN 1024, DistilBERT-base size
                     (f32 and q8_0 hold BERT too; f16/bf16 hold only the MDM part)
  small_f32.mact     latent 64, 8 layers, 4 heads, FFN 128, BERT dim 128 / 2 layers
  conv_small.mact    weights_converter/twins.py --size small (a .pt checkpoint and a HF
                     DistilBERT folder) converted by weights_converter/convert.py mdm:
                     proves the loader reads what the real converter writes

Per model M: M_fwd_{cond,uncond}.npy (one forward at t = 37 of fwd_x.npy with
fwd_H_<text>.npy), M_x0.npy (50-step CFG sample from samp_noise.npy with
samp_H_<text>.npy). End to end (tokens -> BERT -> sampler -> features -> joints):
e2e_<M>_{features,joints}.npy from e2e_ids.npy and e2e_noise.npy.
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

from weights_converter.mact import read_mact, write_mact  # noqa: E402
import mdm_ref  # noqa: E402
import distilbert_ref  # noqa: E402
import gen_motion  # noqa: E402

F = 263
STEPS = 50
PE_ROWS = 256


def sinusoid_pe(rows, D):
    """model/mdm.py PositionalEncoding, float32 as torch builds it."""
    pe = torch.zeros(rows, D)
    position = torch.arange(0, rows, dtype=torch.float).unsqueeze(1)
    div_term = torch.exp(torch.arange(0, D, 2).float() * (-np.log(10000.0) / D))
    pe[:, 0::2] = torch.sin(position * div_term)
    pe[:, 1::2] = torch.cos(position * div_term)
    return pe.unsqueeze(1).numpy()


def mdm_tensors(D, L, H, FF, TD, seed):
    torch.manual_seed(seed)
    m = mdm_ref.MDMRef(D, L, H, FF, F, TD, PE_ROWS)
    g = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():  # non-trivial LayerNorm parameters and biases
        for name, p in m.named_parameters():
            if "norm" in name and name.endswith("weight"):
                p.copy_(1.0 + 0.2 * torch.randn(p.shape, generator=g))
            elif name.endswith("bias"):
                p.copy_(0.1 * torch.randn(p.shape, generator=g))
    sd = {k: v.numpy().copy() for k, v in m.state_dict().items()}
    out = []
    ren = {"poseEmbedding": "input_process.poseEmbedding", "time_embed": "embed_timestep.time_embed",
           "poseFinal": "output_process.poseFinal"}
    for k, v in sd.items():
        if k == "pe":
            continue
        head = k.split(".")[0]
        name = ren.get(head, head) + k[len(head):]
        out.append(("mdm." + name, v))
    out.append(("mdm.sequence_pos_encoder.pe", sinusoid_pe(PE_ROWS, D)))
    return out


def bert_tensors(hp, seed):
    rng = np.random.default_rng(seed)
    D, Hd, V, P = hp["dim"], hp["hidden_dim"], hp["vocab_size"], hp["max_positions"]
    t = [("bert.embeddings.word_embeddings.weight", rng.normal(0, 0.5, (V, D))),
         ("bert.embeddings.position_embeddings.weight", rng.normal(0, 0.1, (P, D))),
         ("bert.embeddings.LayerNorm.weight", 1 + 0.1 * rng.normal(size=D)),
         ("bert.embeddings.LayerNorm.bias", 0.1 * rng.normal(size=D))]
    for i in range(hp["n_layers"]):
        p = "bert.transformer.layer.%d." % i
        for n, o, k in (("attention.q_lin", D, D), ("attention.k_lin", D, D), ("attention.v_lin", D, D),
                        ("attention.out_lin", D, D), ("ffn.lin1", Hd, D), ("ffn.lin2", D, Hd)):
            t.append((p + n + ".weight", rng.uniform(-1, 1, (o, k)) / math.sqrt(k)))
            t.append((p + n + ".bias", 0.05 * rng.normal(size=o)))
        for n in ("sa_layer_norm", "output_layer_norm"):
            t.append((p + n + ".weight", 1 + 0.1 * rng.normal(size=D)))
            t.append((p + n + ".bias", 0.1 * rng.normal(size=D)))
    return [(n, np.asarray(a, dtype=np.float32)) for n, a in t]


def vocab():
    with open(os.path.join(ROOT, "models", "vocab", "bert-base-uncased-vocab.txt"), encoding="utf-8") as f:
        return [line.rstrip("\n") for line in f]


def write_twin(path, D, L, H, FF, bert_hp, storage, seed, with_bert):
    rng = np.random.default_rng(seed + 7)
    meta = {
        "general.architecture": "mdm_trans_dec",
        "general.name": "mdm layout twin (random weights) D%d L%d" % (D, L),
        "general.source": "test/ref/gen_mdm.py seed %d" % seed,
        "mdm.latent_dim": D, "mdm.layers": L, "mdm.heads": H, "mdm.ff_size": FF, "mdm.n_features": F,
        "mdm.text_dim": bert_hp["dim"], "mdm.diffusion_steps": STEPS, "mdm.ln_eps": 1e-5,
        "mdm.noise_schedule": "cosine", "mdm.sigma_small": True, "mdm.guidance_scale": 2.5,
        "motion.mean": rng.normal(0, 0.5, F).astype(np.float32),
        "motion.std": rng.uniform(0.05, 1.0, F).astype(np.float32),
    }
    tensors = []
    for name, a in mdm_tensors(D, L, H, FF, bert_hp["dim"], seed):
        # matrices take the storage type; q8_0 needs rows of whole blocks (poseEmbedding's 263 stays f32)
        st = storage if a.ndim == 2 and (storage != "q8_0" or a.shape[-1] % 32 == 0) else "f32"
        tensors.append((name, a, st))
    if with_bert:
        meta.update({"bert." + k: v for k, v in bert_hp.items() if k != "ln_eps"})
        meta["bert.ln_eps"] = bert_hp["ln_eps"]
        meta["tokenizer.vocab"] = vocab()
        meta["tokenizer.do_lower_case"] = True
        for name, a in bert_tensors(bert_hp, seed + 3):
            # linear matrices and the word-embedding table take the storage type; positions stay f32
            tensors.append((name, a, storage if a.ndim == 2 and "position_embeddings" not in name else "f32"))
    write_mact(path, meta, tensors)


BERT_FULL = dict(dim=768, n_layers=6, n_heads=12, hidden_dim=3072, max_positions=512, vocab_size=30522, ln_eps=1e-12)
BERT_SMALL = dict(dim=128, n_layers=2, n_heads=2, hidden_dim=256, max_positions=512, vocab_size=30522, ln_eps=1e-12)
MODELS = {  # name: (D, L, H, FF, bert hp, storage, with_bert)
    "small_f32": (64, 8, 4, 128, BERT_SMALL, "f32", True),
    "full_f32": (512, 8, 4, 1024, BERT_FULL, "f32", True),
    "full_f16": (512, 8, 4, 1024, BERT_FULL, "f16", False),
    "full_bf16": (512, 8, 4, 1024, BERT_FULL, "bf16", False),
    "full_q8_0": (512, 8, 4, 1024, BERT_FULL, "q8_0", True),
    "conv_small": None,  # written by the project's converter, see write_converted
}

E2E_PROMPTS = ["a person walks forward", "a man jumps up and down while he waves his right hand"]


def write_converted(path):
    """twins.py small layout twin -> convert.py mdm -> container at path (f32)."""
    wc = os.path.join(ROOT, "weights_converter")
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([sys.executable, os.path.join(wc, "twins.py"), "--out", d, "--size", "small", "--seed", "3",
                        "--what", "mdm,bert,stats"], check=True, stdout=subprocess.DEVNULL)
        subprocess.run([sys.executable, os.path.join(wc, "convert.py"), "mdm",
                        "--mdm", os.path.join(d, "mdm", "model000600000.pt"),
                        "--bert", os.path.join(d, "distilbert-base-uncased"),
                        "--mean", os.path.join(d, "HumanML3D", "Mean.npy"),
                        "--std", os.path.join(d, "HumanML3D", "Std.npy"),
                        "--type", "f32", "-o", path], check=True, stdout=subprocess.DEVNULL)


def load_ref(path):
    meta, tensors, _ = read_mact(path)
    m = mdm_ref.MDMRef(int(meta["mdm.latent_dim"]), int(meta["mdm.layers"]), int(meta["mdm.heads"]),
                       int(meta["mdm.ff_size"]), F, int(meta["mdm.text_dim"]),
                       tensors["mdm.sequence_pos_encoder.pe"].shape[0])
    return meta, tensors, m.load_mact_tensors(tensors)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--only", default="", help="comma-separated model names")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    torch.set_num_threads(max(1, min(2, os.cpu_count() or 1)))
    sv = lambda name, a: np.save(os.path.join(args.out, name), np.ascontiguousarray(a))  # noqa: E731

    rng = np.random.default_rng(20240605)
    # One forward: 2 samples, 37 frames, texts of 7 and 5 tokens (second padded), t = 37.
    fwd_x = rng.normal(size=(2, 37, F)).astype(np.float32)
    fwd_pad = np.zeros((2, 7), dtype=bool)
    fwd_pad[1, 5:] = True
    sv("fwd_x.npy", fwd_x)
    sv("fwd_pad.npy", fwd_pad.astype(np.uint8))
    # Sampler: 2 samples, 60 frames, texts of 9 and 6 tokens.
    samp_noise = rng.normal(size=(2, 1 + STEPS, 60, F)).astype(np.float32)
    samp_pad = np.zeros((2, 9), dtype=bool)
    samp_pad[1, 6:] = True
    sv("samp_noise.npy", samp_noise)
    sv("samp_pad.npy", samp_pad.astype(np.uint8))
    # End to end: the prompts' words are whole vocabulary entries, so ids are a lookup.
    voc = {w: i for i, w in enumerate(vocab())}
    ids = [[101] + [voc[w] for w in p.split()] + [102] for p in E2E_PROMPTS]
    N = max(len(r) for r in ids)
    e2e_ids = np.zeros((2, N), dtype=np.int32)
    e2e_mask = np.zeros((2, N), dtype=np.int32)
    for b, r in enumerate(ids):
        e2e_ids[b, :len(r)] = r
        e2e_mask[b, :len(r)] = 1
    e2e_T = 45
    e2e_noise = rng.normal(size=(2, 1 + STEPS, e2e_T, F)).astype(np.float32)
    sv("e2e_ids.npy", e2e_ids)
    sv("e2e_mask.npy", e2e_mask.astype(np.uint8))
    sv("e2e_noise.npy", e2e_noise)
    with open(os.path.join(args.out, "e2e_prompts.txt"), "w") as f:
        f.write("\n".join(E2E_PROMPTS) + "\n")

    text_states = {}
    only = [s for s in args.only.split(",") if s]
    for name, spec in MODELS.items():
        if only and name not in only:
            continue
        path = os.path.join(args.out, name + ".mact")
        if spec is None:
            write_converted(path)
            with_bert = True
        else:
            D, L, H, FF, bhp, storage, with_bert = spec
            write_twin(path, D, L, H, FF, bhp, storage, seed=1234 if name.startswith("full") else 99,
                       with_bert=with_bert)
        meta, tensors, model = load_ref(path)
        TD = int(meta["mdm.text_dim"])
        if TD not in text_states:
            g = np.random.default_rng(TD)
            text_states[TD] = (g.normal(size=(2, 7, TD)).astype(np.float32), g.normal(size=(2, 9, TD)).astype(np.float32))
            sv("fwd_H_%d.npy" % TD, text_states[TD][0])
            sv("samp_H_%d.npy" % TD, text_states[TD][1])
        fH, sH = text_states[TD]
        with torch.inference_mode():
            x = torch.from_numpy(fwd_x)
            Ht = torch.from_numpy(fH)
            pad = torch.from_numpy(fwd_pad)
            sv(name + "_fwd_cond.npy", model(x, 37, Ht, pad, uncond=False).numpy())
            sv(name + "_fwd_uncond.npy", model(x, 37, Ht, pad, uncond=True).numpy())
            x0 = mdm_ref.sample(model, torch.from_numpy(sH), torch.from_numpy(samp_pad), torch.from_numpy(samp_noise),
                                2.5, STEPS)
            sv(name + "_x0.npy", x0.numpy())
            if with_bert:
                bert = distilbert_ref.from_mact(path)
                Hb = torch.from_numpy(distilbert_ref.encode(bert, e2e_ids, e2e_mask))
                x = mdm_ref.sample(model, Hb, torch.from_numpy(e2e_mask == 0), torch.from_numpy(e2e_noise), 2.5, STEPS)
                mean = torch.from_numpy(np.asarray(meta["motion.mean"], dtype=np.float32))
                std = torch.from_numpy(np.asarray(meta["motion.std"], dtype=np.float32))
                feats = x * std + mean
                joints = gen_motion.recover_from_ric(feats, 22)
                sv("e2e_%s_features.npy" % name, feats.numpy())
                sv("e2e_%s_joints.npy" % name, joints.numpy())
        print("gen_mdm: %s done" % name, flush=True)

    sch = mdm_ref.cosine_schedule(STEPS)
    sv("schedule.npy", np.stack([sch["betas"], sch["alphas_cumprod"], sch["posterior_variance"],
                                 sch["posterior_log_variance_clipped"], sch["coef1"], sch["coef2"]]))


if __name__ == "__main__":
    main()
