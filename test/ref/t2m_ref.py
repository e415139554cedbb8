"""PyTorch reference of the T2M evaluator networks, written from the layer
descriptions of MDM's networks/modules.py (docs/evaluator.md §2) with torch.nn.GRU,
nn.Conv1d, nn.Linear, nn.LayerNorm, nn.LeakyReLU; the motion/text input of
get_co_embeddings (docs/evaluator.md §3-5); the WordVectorizer lookup; and the
numpy metrics of utils/metrics.py (docs/evaluator.md §7)."""
import numpy as np
import torch
import torch.nn as nn
from torch.nn.utils.rnn import pack_padded_sequence

POS = ["VERB", "NOUN", "DET", "ADP", "NUM", "AUX", "PRON", "ADJ", "ADV", "Loc_VIP", "Body_VIP", "Obj_VIP",
       "Act_VIP", "Desc_VIP", "OTHER"]
VIP = {
    "Loc_VIP": "left right clockwise counterclockwise anticlockwise forward back backward up down straight curve",
    "Body_VIP": "arm chin foot feet face hand mouth leg waist eye knee shoulder thigh",
    "Obj_VIP": "stair dumbbell chair window floor car ball handrail baseball basketball",
    "Act_VIP": "walk run swing pick bring kick put squat throw hop dance jump turn stumble dance stop sit lift lower "
               "raise wash stand kneel stroll rub bend balance flap jog shuffle lean rotate spin spread climb",
    "Desc_VIP": "slowly carefully fast careful slow quickly happy angry sad happily angrily sadly",
}


class MovementConvEncoder(nn.Module):
    def __init__(self, input_size, hidden_size, output_size):
        super().__init__()
        self.main = nn.Sequential(nn.Conv1d(input_size, hidden_size, 4, 2, 1), nn.Dropout(0.2, inplace=True),
                                  nn.LeakyReLU(0.2, inplace=True), nn.Conv1d(hidden_size, output_size, 4, 2, 1),
                                  nn.Dropout(0.2, inplace=True), nn.LeakyReLU(0.2, inplace=True))
        self.out_net = nn.Linear(output_size, output_size)

    def forward(self, x):
        return self.out_net(self.main(x.permute(0, 2, 1)).permute(0, 2, 1))


class _BiGRUCo(nn.Module):
    def _run(self, x, lens):
        B = x.shape[0]
        hidden = self.hidden.repeat(1, B, 1)
        packed = pack_padded_sequence(x, torch.as_tensor(lens).cpu(), batch_first=True)
        _, h = self.gru(packed, hidden)
        return self.output_net(torch.cat([h[0], h[1]], dim=-1))


def _head(i, m, o):
    return nn.Sequential(nn.Linear(i, m), nn.LayerNorm(m), nn.LeakyReLU(0.2, inplace=True), nn.Linear(m, o))


class MotionEncoderBiGRUCo(_BiGRUCo):
    def __init__(self, input_size, hidden_size, output_size):
        super().__init__()
        self.input_emb = nn.Linear(input_size, hidden_size)
        self.gru = nn.GRU(hidden_size, hidden_size, batch_first=True, bidirectional=True)
        self.output_net = _head(hidden_size * 2, hidden_size, output_size)
        self.hidden = nn.Parameter(torch.randn((2, 1, hidden_size)))

    def forward(self, inputs, m_lens):
        return self._run(self.input_emb(inputs), m_lens)


class TextEncoderBiGRUCo(_BiGRUCo):
    def __init__(self, word_size, pos_size, hidden_size, output_size):
        super().__init__()
        self.pos_emb = nn.Linear(pos_size, word_size)
        self.input_emb = nn.Linear(word_size, hidden_size)
        self.gru = nn.GRU(hidden_size, hidden_size, batch_first=True, bidirectional=True)
        self.output_net = _head(hidden_size * 2, hidden_size, output_size)
        self.hidden = nn.Parameter(torch.randn((2, 1, hidden_size)))

    def forward(self, word_embs, pos_onehot, cap_lens):
        return self._run(self.input_emb(word_embs + self.pos_emb(pos_onehot)), cap_lens)


class Evaluator:
    """The three networks on a container's tensors, plus its GloVe table and statistics."""

    def __init__(self, meta, tensors):
        g = lambda k: int(meta["t2m." + k])  # noqa: E731
        self.mov = MovementConvEncoder(g("dim_pose") - 4, g("dim_movement_enc_hidden"), g("dim_movement_latent"))
        self.mot = MotionEncoderBiGRUCo(g("dim_movement_latent"), g("dim_motion_hidden"), g("dim_coemb_hidden"))
        self.txt = TextEncoderBiGRUCo(g("dim_word"), g("dim_pos_ohot"), g("dim_text_hidden"), g("dim_coemb_hidden"))
        for name, mod in (("movement_encoder", self.mov), ("motion_encoder", self.mot), ("text_encoder", self.txt)):
            sd = {k: torch.from_numpy(np.asarray(tensors["t2m.%s.%s" % (name, k)], np.float32).copy())
                  for k in mod.state_dict()}
            mod.load_state_dict(sd, strict=True)
            mod.eval()
        self.words = list(meta["t2m.glove.words"])
        self.idx = {w: i for i, w in enumerate(self.words)}
        self.glove = np.asarray(tensors["t2m.glove.vectors"], np.float32)
        self.mean = np.asarray(meta["t2m.mean_f64"], np.float64)
        self.std = np.asarray(meta["t2m.std_f64"], np.float64)

    # ---- WordVectorizer + Text2MotionDatasetV2 text handling
    def token(self, item):
        word, pos = item.split("/")
        oh = np.zeros(len(POS))
        if word in self.idx:
            vec = self.glove[self.idx[word]]
            slot = POS.index(pos) if pos in POS else POS.index("OTHER")
            for k, v in VIP.items():
                if word in v.split():
                    slot = POS.index(k)
                    break
            oh[slot] = 1
            return vec, oh, self.idx[word], slot
        oh[POS.index("OTHER")] = 1
        return self.glove[self.idx["unk"]], oh, self.idx["unk"], POS.index("OTHER")

    def text_input(self, tokens):
        tokens = list(tokens)
        if len(tokens) < 20:
            tokens = ["sos/OTHER"] + tokens + ["eos/OTHER"]
            n = len(tokens)
            tokens = tokens + ["unk/OTHER"] * (22 - n)
        else:
            tokens = ["sos/OTHER"] + tokens[:20] + ["eos/OTHER"]
            n = len(tokens)
        rows = [self.token(t) for t in tokens]
        return (np.stack([r[0] for r in rows]), np.stack([r[1] for r in rows]), n,
                np.array([r[2] for r in rows]), np.array([r[3] for r in rows]))

    # ---- get_co_embeddings
    def motion_input(self, feats):
        """Un-normalized [T][263] -> normalized, zero-padded [196][263] (float64), m_length."""
        T = feats.shape[0]
        m = (feats.astype(np.float64) - self.mean) / self.std
        m_len = T // 4 * 4
        if T < 196:
            m = np.concatenate([m, np.zeros((196 - T, m.shape[1]))], axis=0)
        return m, m_len

    @torch.no_grad()
    def embeddings(self, word_embs, pos_ohot, cap_lens, motions, m_lens):
        word_embs = torch.as_tensor(word_embs).float()
        pos_ohot = torch.as_tensor(pos_ohot).float()
        motions = torch.as_tensor(motions).float()
        m_lens = np.asarray(m_lens)
        align_idx = np.argsort(m_lens)[::-1].copy()
        motions = motions[align_idx]
        ml = torch.as_tensor(m_lens[align_idx].copy())
        movements = self.mov(motions[..., :-4]).detach()
        ml = ml // 4
        mot = self.mot(movements, ml)
        # the text side in cap_lens order (the collate sorts it), then permuted like the motions
        order = np.argsort(-np.asarray(cap_lens), kind="stable")
        txt = torch.empty(len(cap_lens), mot.shape[1])
        txt[torch.as_tensor(order.copy())] = self.txt(word_embs[order], pos_ohot[order],
                                                      torch.as_tensor(np.asarray(cap_lens)[order].copy()))
        inv = np.empty_like(align_idx)
        inv[align_idx] = np.arange(len(align_idx))
        # return both in the input order (undo align_idx) for comparison
        return txt.numpy(), mot.numpy()[inv]


# ---- utils/metrics.py, as MDM defines them
def euclidean_distance_matrix(m1, m2):
    d1 = -2 * np.dot(m1, m2.T)
    d2 = np.sum(np.square(m1), axis=1, keepdims=True)
    d3 = np.sum(np.square(m2), axis=1)
    return np.sqrt(d1 + d2 + d3)


def calculate_top_k(mat, top_k):
    size = mat.shape[0]
    gt = np.expand_dims(np.arange(size), 1).repeat(size, 1)
    bool_mat = (mat == gt)
    correct_vec = False
    top_k_list = []
    for i in range(top_k):
        correct_vec = (correct_vec | bool_mat[:, i])
        top_k_list.append(correct_vec[:, None])
    return np.concatenate(top_k_list, axis=1)


def matching(text, motion, bs=32):
    """evaluate_matching_score: R-precision top-3 and MM-dist over batches of bs."""
    top, trace, n = 0, 0.0, 0
    for b in range(len(text) // bs):
        t, m = text[b * bs:(b + 1) * bs], motion[b * bs:(b + 1) * bs]
        dm = euclidean_distance_matrix(t, m)
        trace += dm.trace()
        argsmax = np.argsort(dm, axis=1)
        top = top + calculate_top_k(argsmax, top_k=3).sum(axis=0)
        n += bs
    return top / n, trace / n


def _sqrtm_psd_trace(s1, s2):
    w, v = np.linalg.eigh(s1)
    r = (v * np.sqrt(np.clip(w, 0, None))) @ v.T
    m = r @ s2 @ r
    return np.sqrt(np.clip(np.linalg.eigvalsh((m + m.T) / 2), 0, None)).sum()


def fid(a, b):
    """calculate_activation_statistics + calculate_frechet_distance. scipy's sqrtm is not
    installed here; Tr sqrtm(S1 S2) is computed as the trace of the PSD root (same value)."""
    mu1, s1 = np.mean(a, axis=0), np.cov(a, rowvar=False)
    mu2, s2 = np.mean(b, axis=0), np.cov(b, rowvar=False)
    diff = mu1 - mu2
    return diff.dot(diff) + np.trace(s1) + np.trace(s2) - 2 * _sqrtm_psd_trace(s1, s2)


def diversity(act, first, second):
    return np.linalg.norm(act[first] - act[second], axis=1).mean()
