"""distilbert_ref.py — DistilBERT encoder written with torch.nn, following the
math of Hugging Face's modeling_distilbert (v4.2x/4.3x, eval mode): learned
positions, LayerNorm(eps=1e-12), post-norm blocks, q / sqrt(head_dim) before
q·kᵀ, masked keys filled with finfo(float32).min, exact GELU, no pooler
(docs/backbone.md §5.2). The reference the C++ encoder is tested against.

Weights come either from a .mact container (read back with
weights_converter.mact.read_mact, i.e. the storage-rounded values the C++ side
sees) or from a plain dict of float32 arrays keyed like the HF state dict.
"""
import math
import os
import sys

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

HP_KEYS = ("dim", "n_layers", "n_heads", "hidden_dim", "max_positions", "vocab_size")


class Embeddings(nn.Module):
    def __init__(self, hp):
        super().__init__()
        self.word_embeddings = nn.Embedding(hp["vocab_size"], hp["dim"], padding_idx=0)
        self.position_embeddings = nn.Embedding(hp["max_positions"], hp["dim"])
        self.LayerNorm = nn.LayerNorm(hp["dim"], eps=1e-12)
        self.register_buffer("position_ids", torch.arange(hp["max_positions"]).expand((1, -1)), persistent=False)

    def forward(self, input_ids):
        n = input_ids.size(1)
        pos = self.position_ids[:, :n]
        e = self.word_embeddings(input_ids) + self.position_embeddings(pos)
        return self.LayerNorm(e)


class MultiHeadSelfAttention(nn.Module):
    def __init__(self, hp):
        super().__init__()
        self.n_heads = hp["n_heads"]
        self.dim = hp["dim"]
        self.q_lin = nn.Linear(self.dim, self.dim)
        self.k_lin = nn.Linear(self.dim, self.dim)
        self.v_lin = nn.Linear(self.dim, self.dim)
        self.out_lin = nn.Linear(self.dim, self.dim)

    def forward(self, x, mask):
        bs, n, _ = x.size()
        dph = self.dim // self.n_heads

        def shape(t):  # [bs, n, dim] -> [bs, heads, n, dph]
            return t.view(bs, -1, self.n_heads, dph).transpose(1, 2)

        def unshape(t):
            return t.transpose(1, 2).contiguous().view(bs, -1, self.n_heads * dph)

        q = shape(self.q_lin(x))
        k = shape(self.k_lin(x))
        v = shape(self.v_lin(x))
        q = q / math.sqrt(dph)
        scores = torch.matmul(q, k.transpose(2, 3))
        excluded = (mask == 0).view(bs, 1, 1, n).expand_as(scores)
        scores = scores.masked_fill(excluded, torch.tensor(torch.finfo(scores.dtype).min))
        weights = F.softmax(scores, dim=-1)
        ctx = unshape(torch.matmul(weights, v))
        return self.out_lin(ctx)


class FFN(nn.Module):
    def __init__(self, hp):
        super().__init__()
        self.lin1 = nn.Linear(hp["dim"], hp["hidden_dim"])
        self.lin2 = nn.Linear(hp["hidden_dim"], hp["dim"])

    def forward(self, x):
        return self.lin2(F.gelu(self.lin1(x)))


class TransformerBlock(nn.Module):
    def __init__(self, hp):
        super().__init__()
        self.attention = MultiHeadSelfAttention(hp)
        self.sa_layer_norm = nn.LayerNorm(hp["dim"], eps=1e-12)
        self.ffn = FFN(hp)
        self.output_layer_norm = nn.LayerNorm(hp["dim"], eps=1e-12)

    def forward(self, x, mask):
        sa = self.sa_layer_norm(self.attention(x, mask) + x)
        return self.output_layer_norm(self.ffn(sa) + sa)


class Transformer(nn.Module):
    def __init__(self, hp):
        super().__init__()
        self.layer = nn.ModuleList([TransformerBlock(hp) for _ in range(hp["n_layers"])])

    def forward(self, x, mask):
        for blk in self.layer:
            x = blk(x, mask)
        return x


class DistilBertRef(nn.Module):
    """State-dict keys are HF DistilBertModel's (embeddings.*, transformer.layer.i.*)."""

    def __init__(self, hp):
        super().__init__()
        self.hp = dict(hp)
        self.embeddings = Embeddings(hp)
        self.transformer = Transformer(hp)

    def forward(self, input_ids, attention_mask=None):
        if attention_mask is None:
            attention_mask = torch.ones_like(input_ids)
        return self.transformer(self.embeddings(input_ids), attention_mask)


def from_arrays(hp, arrays):
    """Model with weights from {HF key: float32 array}; every key must be used."""
    model = DistilBertRef(hp)
    sd = {k: torch.from_numpy(np.require(v, np.float32, ["C", "W"])) for k, v in arrays.items()}
    missing, unexpected = model.load_state_dict(sd, strict=False)
    if missing or unexpected:
        raise ValueError("state dict mismatch: missing %s, unexpected %s" % (missing, unexpected))
    return model.eval()


def from_mact(path, prefix="bert."):
    """Model with exactly the (dequantized) weights stored in a .mact container."""
    from weights_converter.mact import read_mact

    meta, tensors, _ = read_mact(path)
    hp = {k: int(meta[prefix + k]) for k in HP_KEYS}
    arrays = {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}
    return from_arrays(hp, arrays)


def encode(model, ids, mask):
    """last_hidden_state as float32 numpy [B, n, dim] for int arrays ids/mask [B, n]."""
    with torch.inference_mode():
        out = model(torch.as_tensor(np.asarray(ids), dtype=torch.long),
                    torch.as_tensor(np.asarray(mask), dtype=torch.long))
    return out.numpy().astype(np.float32)


def quantize_linear_inputs(model):
    """Rounds the input of every nn.Linear to Q8_0 (per row, blocks of 32), as the
    C++ linear does for Q8_0 weights (kernels.h). Used only for the q8_0 parity check."""
    from weights_converter.mact import storage_roundtrip

    def hook(_mod, args):
        x = args[0]
        return (torch.from_numpy(storage_roundtrip(x.detach().numpy(), "q8_0")),)

    for mod in model.modules():
        if isinstance(mod, nn.Linear):
            mod.register_forward_pre_hook(hook)
    return model
