"""Training of the demo MDM (trans_dec, 8 decoder layers) on the world's normalized features.

Same model family as humanml_trans_dec_512_bert-50steps (test/ref/mdm_ref.py's modules): x0
prediction, cosine schedule with 50 steps, timesteps uniform, masked MSE over valid frames, text =
the frozen world DistilBERT's last_hidden_state (all tokens, pad mask), each sample's text zeroed
with probability cond_mask_prob = 0.1 (classifier-free guidance), frames past a clip's length
masked as padding (mask_frames). EMA of the weights (decay 0.995) is saved as model_avg.
Resumable from OUT/ckpt.pt (every 100 steps).

Demo world v2 (issue 15) continues from the v1 model with `--init` (its EMA weights, a fresh AdamW
state and a new schedule) and two auxiliary losses on the x0 prediction, MDM's geometric losses
(Tevet et al. 2023, §4: L_vel and L_foot) written on the 263 features:
  * `--lambda-vel`: the frame-to-frame difference of the prediction against that of the target;
  * `--lambda-foot`: the local velocity of the four foot joints where the target's contact label
    is set, in units of that velocity's Std (a foot in contact should not move).

    /usr/bin/python3 world/train_mdm.py --data build/world --text build/world/text/distilbert \
        --out build/world/mdm --steps 2000
writes OUT/model.pt ({'model', 'model_avg'}, MDM state-dict keys) and OUT/args.json.
"""
import argparse
import copy
import json
import math
import os
import sys
import time

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "test", "ref"))
sys.path.insert(0, os.path.join(ROOT, "weights_converter"))
import captions as C  # noqa: E402
import dataset  # noqa: E402
import train_text  # noqa: E402
import twins  # noqa: E402
from mact import read_mact  # noqa: E402
from mdm_ref import MDMRef, cosine_schedule  # noqa: E402

HP = dict(latent_dim=128, layers=8, heads=4, ff_size=256, diffusion_steps=50, cond_mask_prob=0.1)
MAXLEN = 120


def to_mdm_keys(model, pe_len=5000):
    """MDMRef parameters under MDM's state-dict names (docs/backbone.md §2.4), with both pe buffers."""
    D = model.D
    sd = {}
    for k, v in model.state_dict().items():
        v = v.detach().clone()
        if k == "pe":
            continue
        if k.startswith("poseEmbedding."):
            sd["input_process." + k] = v
        elif k.startswith("time_embed."):
            sd["embed_timestep." + k] = v
        elif k.startswith("poseFinal."):
            sd["output_process." + k] = v
        else:
            sd[k] = v
    pe = twins.positional_table(pe_len, D)
    sd["sequence_pos_encoder.pe"] = pe.clone()
    sd["embed_timestep.sequence_pos_encoder.pe"] = pe.clone()
    return sd


def text_states(enc, caps, wp, batch=256):
    """{caption: (H [n, dim] float32)} for every caption (frozen encoder)."""
    seqs = [wp.encode(c) for c in caps]
    n = max(len(s) for s in seqs)
    H = torch.zeros(len(caps), n, enc.hp["dim"])
    pad = torch.ones(len(caps), n, dtype=torch.bool)
    with torch.no_grad():
        for i in range(0, len(caps), batch):
            ids, mask = train_text.pad_batch(seqs[i:i + batch], wp.pad)
            out = enc(ids, mask)
            H[i:i + batch, :ids.shape[1]] = out
            pad[i:i + batch, :ids.shape[1]] = mask == 0
    return H, pad


def forward_train(model, x, t, H, text_pad, frames_pad, drop):
    """MDMRef forward with per-sample condition dropping and the frames padding mask."""
    B, T, _ = x.shape
    te = model.time_embed(model.pe[t]).permute(1, 0, 2)          # [1,B,D]
    enc = H.permute(1, 0, 2) * (1.0 - drop.float())[None, :, None]
    mem = model.embed_text(enc) + te
    xs = model.poseEmbedding(x.permute(1, 0, 2)) + model.pe[:T]
    h = model.seqTransDecoder(tgt=xs, memory=mem, memory_key_padding_mask=text_pad,
                              tgt_key_padding_mask=frames_pad)
    return model.poseFinal(h).permute(1, 0, 2)


# HumanML3D layout (docs/motion.md): local joint velocities at 193 + 3j, contacts at 259..262 for
# the left ankle and toe (joints 7, 10) and the right ankle and toe (8, 11).
FOOT_VEL = [193 + 3 * j + k for j in (7, 10, 8, 11) for k in range(3)]
CONTACT = [259, 260, 261, 262]


def aux_losses(out, x0, valid, mean, std, lam_vel, lam_foot):
    """MDM's L_vel and L_foot on normalized features; out, x0 [B,T,263], valid [B,T,1]."""
    loss = out.new_zeros(())
    if lam_vel > 0:
        both = valid[:, 1:] * valid[:, :-1]
        d = (out[:, 1:] - out[:, :-1]) - (x0[:, 1:] - x0[:, :-1])
        loss = loss + lam_vel * ((d ** 2) * both).sum() / (both.sum() * 263).clamp(min=1)
    if lam_foot > 0:
        fv = out[:, :, FOOT_VEL] + mean[FOOT_VEL] / std[FOOT_VEL]       # velocity / its Std
        contact = (x0[:, :, CONTACT] * std[CONTACT] + mean[CONTACT]) > 0.5
        c = contact.float().repeat_interleave(3, dim=2) * valid
        loss = loss + lam_foot * ((fv ** 2) * c).sum() / c.sum().clamp(min=1)
    return loss


def init_from(model, path):
    """Load MDM weights from a .mact (as the runtime reads them) or from model.pt's model_avg."""
    if path.endswith(".mact"):
        _, tensors, _ = read_mact(path)
        tensors = {k: v for k, v in tensors.items() if k.startswith("mdm.")}
    else:
        obj = torch.load(path, map_location="cpu")
        tensors = {"mdm." + k: v.numpy() for k, v in obj["model_avg"].items()}
    tensors["mdm.sequence_pos_encoder.pe"] = model.pe.detach().numpy()
    pe = model.pe.detach().clone()
    model.load_mact_tensors(tensors)
    model.pe.copy_(pe)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="build/world")
    ap.add_argument("--text", default="build/world/text/distilbert")
    ap.add_argument("--out", default="build/world/mdm")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=6e-4)
    ap.add_argument("--seed", type=int, default=8)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--init", default="", help="start from these MDM weights: a .mact or a model.pt (model_avg)")
    ap.add_argument("--lambda-vel", type=float, default=0.0)
    ap.add_argument("--lambda-foot", type=float, default=0.0)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    os.makedirs(a.out, exist_ok=True)
    d = dataset.load_split(os.path.join(a.data, "train.npz"))
    mean = np.load(os.path.join(a.data, "Mean.npy"))
    std = np.load(os.path.join(a.data, "Std.npy"))
    X = torch.from_numpy((d["features"] - mean) / std).float()
    off, lens = d["offsets"], d["lengths"]
    wp = C.WordPiece()
    caps = sorted({c for cs in d["captions"] for c in cs})
    cidx = {c: i for i, c in enumerate(caps)}
    clip_caps = [[cidx[c] for c in cs] for cs in d["captions"]]
    enc = train_text.load_encoder(a.text)
    H_all, pad_all = text_states(enc, caps, wp)
    mean_t, std_t = torch.from_numpy(mean).float(), torch.from_numpy(std).float()
    sch = cosine_schedule(HP["diffusion_steps"])
    ac = torch.from_numpy(sch["alphas_cumprod"]).float()
    model = MDMRef(latent_dim=HP["latent_dim"], layers=HP["layers"], heads=HP["heads"], ff_size=HP["ff_size"],
                   n_features=263, text_dim=enc.hp["dim"], pe_rows=256)
    model.pe.copy_(twins.positional_table(256, HP["latent_dim"]))
    if a.init:
        init_from(model, a.init)
        print("initialised from %s" % a.init)
    model.train()
    ema = copy.deepcopy(model)
    opt = torch.optim.AdamW([p for p in model.parameters()], lr=a.lr, weight_decay=0.0)
    ck = os.path.join(a.out, "ckpt.pt")
    step, log = 0, []
    if os.path.exists(ck):
        s = torch.load(ck)
        model.load_state_dict(s["model"])
        ema.load_state_dict(s["ema"])
        opt.load_state_dict(s["opt"])
        step, log = s["step"], s["log"]
        torch.set_rng_state(s["torch_rng"])
        print("resuming at step %d" % step)
    rng = np.random.default_rng(a.seed + step)
    t0 = time.time()
    n_clips = len(lens)
    while step < a.steps:
        lr = a.lr * min(1.0, (step + 1) / 100) * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * step / a.steps)))
        for g in opt.param_groups:
            g["lr"] = lr
        idx = rng.integers(n_clips, size=a.batch)
        L = np.minimum(lens[idx], MAXLEN)
        T = int(L.max())
        x0 = torch.zeros(a.batch, T, 263)
        fpad = torch.ones(a.batch, T, dtype=torch.bool)
        for b, i in enumerate(idx):
            s0 = off[i] + int(rng.integers(lens[i] - L[b] + 1))
            x0[b, :L[b]] = X[s0:s0 + L[b]]
            fpad[b, :L[b]] = False
        ci = torch.tensor([clip_caps[i][int(rng.integers(3))] for i in idx])
        H, tpad = H_all[ci], pad_all[ci]
        n_tok = int((~tpad).sum(1).max())
        H, tpad = H[:, :n_tok], tpad[:, :n_tok]
        t = torch.from_numpy(rng.integers(HP["diffusion_steps"], size=a.batch))
        drop = torch.from_numpy(rng.uniform(size=a.batch) < HP["cond_mask_prob"])
        noise = torch.randn_like(x0)
        xt = ac[t].sqrt()[:, None, None] * x0 + (1 - ac[t]).sqrt()[:, None, None] * noise
        out = forward_train(model, xt, t, H, tpad, fpad, drop)
        valid = (~fpad).float()[:, :, None]
        loss = (((out - x0) ** 2) * valid).sum() / (valid.sum() * 263)
        if a.lambda_vel > 0 or a.lambda_foot > 0:
            loss = loss + aux_losses(out, x0, valid, mean_t, std_t, a.lambda_vel, a.lambda_foot)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        with torch.no_grad():
            for pe_, p in zip(ema.parameters(), model.parameters()):
                pe_.mul_(0.995).add_(p, alpha=0.005)
        step += 1
        log.append(float(loss))
        if step % 50 == 0:
            print("step %d loss %.4f (last-50 mean %.4f) lr %.2e %.1f s" % (step, float(loss), np.mean(log[-50:]),
                                                                           lr, time.time() - t0), flush=True)
        if step % 100 == 0 or step == a.steps:
            torch.save({"model": model.state_dict(), "ema": ema.state_dict(), "opt": opt.state_dict(),
                        "step": step, "log": log, "torch_rng": torch.get_rng_state()}, ck + ".tmp")
            os.replace(ck + ".tmp", ck)
    torch.save({"model": to_mdm_keys(model), "model_avg": to_mdm_keys(ema)}, os.path.join(a.out, "model.pt"))
    args = {"arch": "trans_dec", "text_encoder_type": "bert", "latent_dim": HP["latent_dim"],
            "layers": HP["layers"], "num_heads": HP["heads"], "ff_size": HP["ff_size"],
            "diffusion_steps": HP["diffusion_steps"], "noise_schedule": "cosine", "sigma_small": True,
            "mask_frames": True, "cond_mask_prob": HP["cond_mask_prob"], "emb_trans_dec": False, "use_ema": True,
            "dataset": "multiact_world", "lr": a.lr, "init": a.init, "lambda_vel": a.lambda_vel,
            "lambda_foot": a.lambda_foot, "batch_size": a.batch, "num_steps": a.steps, "seed": a.seed}
    with open(os.path.join(a.out, "args.json"), "w") as f:
        json.dump(args, f, indent=2)
    with open(os.path.join(a.out, "log.json"), "w") as f:
        json.dump({"steps": step, "final_loss_mean100": float(np.mean(log[-100:])), "loss": log[::10]}, f)
    print("mdm: final loss (mean of last 100 steps) %.4f" % np.mean(log[-100:]))


if __name__ == "__main__":
    main()
