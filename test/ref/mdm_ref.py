"""PyTorch reference of MDM trans_dec + the 50-step CFG DDPM sampler (docs/backbone.md §3, §6, §7).

Built from torch.nn.TransformerDecoderLayer (post-norm, batch_first=False,
dropout 0, exact GELU) exactly as model/mdm.py wires it, with weights taken from
a .mact container (weights_converter.mact.read_mact, dequantized to float32).
Layouts at the interface: x [B, T, 263], text states H [B, N, 768], text pad
mask [B, N] (True = padding), noise [B, 1 + steps, T, 263].
"""
import math

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F


class MDMRef(nn.Module):
    def __init__(self, latent_dim=512, layers=8, heads=4, ff_size=1024, n_features=263, text_dim=768, pe_rows=256):
        super().__init__()
        D = latent_dim
        self.D, self.F = D, n_features
        self.poseEmbedding = nn.Linear(n_features, D)
        layer = nn.TransformerDecoderLayer(d_model=D, nhead=heads, dim_feedforward=ff_size, dropout=0.0,
                                           activation="gelu")
        self.seqTransDecoder = nn.TransformerDecoder(layer, num_layers=layers)  # norm=None: no final LayerNorm
        self.time_embed = nn.Sequential(nn.Linear(D, D), nn.SiLU(), nn.Linear(D, D))
        self.embed_text = nn.Linear(text_dim, D)
        self.poseFinal = nn.Linear(D, n_features)
        self.register_buffer("pe", torch.zeros(pe_rows, 1, D))
        self.eval()

    def load_mact_tensors(self, tensors, prefix="mdm."):
        """tensors: {name: float32 ndarray} as read_mact returns them."""
        def g(name):
            return torch.from_numpy(np.ascontiguousarray(tensors[prefix + name], dtype=np.float32))
        sd = {
            "poseEmbedding.weight": g("input_process.poseEmbedding.weight"),
            "poseEmbedding.bias": g("input_process.poseEmbedding.bias"),
            "time_embed.0.weight": g("embed_timestep.time_embed.0.weight"),
            "time_embed.0.bias": g("embed_timestep.time_embed.0.bias"),
            "time_embed.2.weight": g("embed_timestep.time_embed.2.weight"),
            "time_embed.2.bias": g("embed_timestep.time_embed.2.bias"),
            "embed_text.weight": g("embed_text.weight"),
            "embed_text.bias": g("embed_text.bias"),
            "poseFinal.weight": g("output_process.poseFinal.weight"),
            "poseFinal.bias": g("output_process.poseFinal.bias"),
            "pe": g("sequence_pos_encoder.pe"),
        }
        for k in self.seqTransDecoder.state_dict().keys():
            sd["seqTransDecoder." + k] = g("seqTransDecoder." + k)
        self.load_state_dict(sd, strict=True)
        return self

    def forward(self, x, t, H, text_pad, uncond):
        """x [B,T,F], t int, H [B,N,TD], text_pad [B,N] bool. Returns x0 prediction [B,T,F]."""
        B, T, _ = x.shape
        te = self.time_embed(self.pe[torch.full((B,), t, dtype=torch.long)])  # [B,1,D]
        te = te.permute(1, 0, 2)                                            # [1,B,D]
        enc = H.permute(1, 0, 2)                                            # [N,B,TD]
        if uncond:
            enc = torch.zeros_like(enc)                                     # mask_cond: zeroed text features
        mem = self.embed_text(enc) + te                                     # emb_policy 'add'
        xs = self.poseEmbedding(x.permute(1, 0, 2)) + self.pe[:T]           # [T,B,D]
        frames_mask = torch.zeros(B, T, dtype=torch.bool)                   # all frames valid (mask_frames)
        h = self.seqTransDecoder(tgt=xs, memory=mem, memory_key_padding_mask=text_pad,
                                 tgt_key_padding_mask=frames_mask)
        return self.poseFinal(h).permute(1, 0, 2)                           # [B,T,F]


def cosine_schedule(steps):
    """float64 tables of guided-diffusion (cosine betas, SpacedDiffusion re-derivation)."""
    def abar(t):
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2
    betas = np.array([min(1 - abar((i + 1) / steps) / abar(i / steps), 0.999) for i in range(steps)], dtype=np.float64)
    base_ac = np.cumprod(1.0 - betas, axis=0)
    last, nb = 1.0, []
    for ac in base_ac:
        nb.append(1 - ac / last)
        last = ac
    betas = np.array(nb, dtype=np.float64)
    alphas = 1.0 - betas
    ac = np.cumprod(alphas, axis=0)
    ac_prev = np.append(1.0, ac[:-1])
    post_var = betas * (1.0 - ac_prev) / (1.0 - ac)
    post_logvar = np.log(np.append(post_var[1], post_var[1:]))
    coef1 = betas * np.sqrt(ac_prev) / (1.0 - ac)
    coef2 = (1.0 - ac_prev) * np.sqrt(alphas) / (1.0 - ac)
    return dict(betas=betas, alphas_cumprod=ac, posterior_variance=post_var, posterior_log_variance_clipped=post_logvar,
                coef1=coef1, coef2=coef2)


def cfg_model(model, x, t, H, text_pad, scale):
    out = model(x, t, H, text_pad, uncond=False)
    out_uncond = model(x, t, H, text_pad, uncond=True)
    return out_uncond + (scale * (out - out_uncond))


def sample(model, H, text_pad, noise, scale=2.5, steps=50):
    """p_sample_loop with injected noise [B,1+steps,T,F]; START_X, FIXED_SMALL, no clamp."""
    sch = cosine_schedule(steps)

    def ext(arr, t):  # _extract_into_tensor: float64 table -> float32
        return torch.from_numpy(arr)[torch.tensor([t])].float()

    x = noise[:, 0].clone()
    for k in range(steps):
        t = steps - 1 - k
        x0 = cfg_model(model, x, t, H, text_pad, scale)
        mean = ext(sch["coef1"], t) * x0 + ext(sch["coef2"], t) * x
        logvar = ext(sch["posterior_log_variance_clipped"], t)
        nonzero = torch.tensor([1.0 if t != 0 else 0.0])
        x = mean + nonzero * torch.exp(0.5 * logvar) * noise[:, 1 + k]
    return x
