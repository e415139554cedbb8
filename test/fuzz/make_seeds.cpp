// make_seeds.cpp — writes the small .mact seeds of the fuzz corpora into DIR:
// valid twins of a model (DistilBERT + MDM, docs/backbone.md), an evaluator
// (docs/evaluator.md) and ParamGate rules (docs/paramgate_format.md), each a
// few KB, so that libFuzzer mutates files whose every table is right instead
// of megabyte fixtures. Usage: make_seeds DIR (DIR/model, DIR/eval, DIR/paramgate).
// test/test_fuzz_regress.cpp includes this file (MULTIACT_FUZZ_NO_MAIN) to check the seeds load.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/common.h"
#include "io/mact_write.h"
#include "io/npy.h"
#include "paramgate/paramgate.h"

using namespace multiact;

namespace {

uint32_t g_state = 12345;
float next_value() {  // deterministic small values in [-0.05, 0.05)
    g_state = g_state * 1664525u + 1013904223u;
    return ((float)(g_state >> 8) / 16777216.0f - 0.5f) * 0.1f;
}

std::vector<uint8_t> f32_bytes(int64_t n, float base = 0.0f) {
    std::vector<uint8_t> b((size_t)n * 4);
    for (int64_t i = 0; i < n; i++) {
        const float v = base + next_value();
        std::memcpy(&b[(size_t)i * 4], &v, 4);
    }
    return b;
}

// A matrix in storage type t (cols % 32 == 0 for Q8_0).
std::vector<uint8_t> matrix_bytes(type t, int64_t rows, int64_t cols) {
    std::vector<float> x((size_t)(rows * cols));
    for (auto& v : x) v = next_value();
    std::vector<uint8_t> b;
    if (t == TYPE_F32) {
        b.resize(x.size() * 4);
        std::memcpy(b.data(), x.data(), b.size());
    } else if (t == TYPE_F16 || t == TYPE_BF16) {
        for (float v : x) {
            const uint16_t h = t == TYPE_F16 ? f32_to_f16(v) : f32_to_bf16(v);
            b.push_back((uint8_t)(h & 0xff));
            b.push_back((uint8_t)(h >> 8));
        }
    } else {
        b.resize((size_t)(rows * cols / 32) * sizeof(block_q8_0));
        for (int64_t r = 0; r < rows; r++)
            quantize_row_q8_0_ref(x.data() + r * cols, reinterpret_cast<block_q8_0*>(b.data()) + r * cols / 32, cols);
    }
    return b;
}

void add_matrix(mact_writer* w, const std::string& name, type t, int64_t rows, int64_t cols) {
    if (t == TYPE_Q8_0 && cols % 32 != 0) t = TYPE_F16;
    const auto b = matrix_bytes(t, rows, cols);
    w->add_tensor(name.c_str(), t, {rows, cols}, b.data(), b.size());
}

void add_f32(mact_writer* w, const std::string& name, std::initializer_list<int64_t> shape, float base = 0.0f) {
    int64_t n = 1;
    for (int64_t s : shape) n *= s;
    const auto b = f32_bytes(n, base);
    w->add_tensor(name.c_str(), TYPE_F32, std::vector<int64_t>(shape), b.data(), b.size());
}

// A Linear layer: prefix + "weight" [rows, cols] of type t and prefix + "bias" [rows].
void add_linear(mact_writer* w, const std::string& prefix, type t, int64_t rows, int64_t cols) {
    add_matrix(w, prefix + "weight", t, rows, cols);
    add_f32(w, prefix + "bias", {rows});
}

bool save(const mact_writer& w, const std::string& path) {
    multiact_error err{};
    if (w.write_file(path.c_str(), &err) != MULTIACT_OK) {
        std::fprintf(stderr, "make_seeds: %s: %s\n", path.c_str(), err.message);
        return false;
    }
    return true;
}

// DistilBERT (dim D, one layer) + MDM (latent 8, one layer); matrices in `t`.
bool write_model(const std::string& path, type t, int64_t D) {
    const std::vector<std::string> vocab = {"[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", "a", "person", "walks",
                                            "forward", "and", "waves", "his", "left", "hand", "##s", "##ing",
                                            "jump", "turn", "around", ",", "."};
    const int64_t V = (int64_t)vocab.size(), H = D, L = 8, FF = 8, F = MULTIACT_N_FEATURES, P = MULTIACT_MAX_FRAMES;
    mact_writer w;
    w.add_str("general.architecture", "mdm_trans_dec");
    w.add_u32("mdm.latent_dim", (uint32_t)L);
    w.add_u32("mdm.layers", 1);
    w.add_u32("mdm.heads", 2);
    w.add_u32("mdm.ff_size", (uint32_t)FF);
    w.add_u32("mdm.n_features", (uint32_t)F);
    w.add_u32("mdm.text_dim", (uint32_t)D);
    w.add_u32("mdm.diffusion_steps", 4);
    w.add_f32("mdm.ln_eps", 1e-5f);
    w.add_str("mdm.noise_schedule", "cosine");
    w.add_f32("mdm.guidance_scale", 2.5f);
    std::vector<float> mean((size_t)F), stdv((size_t)F);
    for (int64_t i = 0; i < F; i++) mean[(size_t)i] = next_value(), stdv[(size_t)i] = 1.0f + next_value();
    w.add_f32_array("motion.mean", mean);
    w.add_f32_array("motion.std", stdv);
    w.add_u32("bert.dim", (uint32_t)D);
    w.add_u32("bert.n_layers", 1);
    w.add_u32("bert.n_heads", 2);
    w.add_u32("bert.hidden_dim", (uint32_t)H);
    w.add_u32("bert.max_positions", 16);
    w.add_u32("bert.vocab_size", (uint32_t)V);
    w.add_f32("bert.ln_eps", 1e-12f);
    w.add_str_array("tokenizer.vocab", vocab);
    w.add_bool("tokenizer.do_lower_case", true);
    const std::string m = "mdm.", l0 = "mdm.seqTransDecoder.layers.0.";
    add_linear(&w, m + "input_process.poseEmbedding.", t, L, F);
    add_linear(&w, l0 + "self_attn.in_proj_", t, 3 * L, L);
    add_linear(&w, l0 + "self_attn.out_proj.", t, L, L);
    add_linear(&w, l0 + "multihead_attn.in_proj_", t, 3 * L, L);
    add_linear(&w, l0 + "multihead_attn.out_proj.", t, L, L);
    add_linear(&w, l0 + "linear1.", t, FF, L);
    add_linear(&w, l0 + "linear2.", t, L, FF);
    for (const char* n : {"norm1", "norm2", "norm3"}) {
        add_f32(&w, l0 + n + ".weight", {L}, 1.0f);
        add_f32(&w, l0 + n + ".bias", {L});
    }
    add_linear(&w, m + "embed_timestep.time_embed.0.", t, L, L);
    add_linear(&w, m + "embed_timestep.time_embed.2.", t, L, L);
    add_linear(&w, m + "embed_text.", t, L, D);
    add_linear(&w, m + "output_process.poseFinal.", t, F, L);
    add_f32(&w, m + "sequence_pos_encoder.pe", {P, 1, L});
    const std::string b = "bert.", bl = "bert.transformer.layer.0.";
    add_matrix(&w, b + "embeddings.word_embeddings.weight", t, V, D);
    add_f32(&w, b + "embeddings.position_embeddings.weight", {16, D});
    add_f32(&w, b + "embeddings.LayerNorm.weight", {D}, 1.0f);
    add_f32(&w, b + "embeddings.LayerNorm.bias", {D});
    for (const char* n : {"q_lin", "k_lin", "v_lin", "out_lin"}) {
        add_linear(&w, bl + "attention." + n + ".", t, D, D);
    }
    add_linear(&w, bl + "ffn.lin1.", t, H, D);
    add_linear(&w, bl + "ffn.lin2.", t, D, H);
    for (const char* n : {"sa_layer_norm", "output_layer_norm"}) {
        add_f32(&w, bl + n + ".weight", {D}, 1.0f);
        add_f32(&w, bl + n + ".bias", {D});
    }
    return save(w, path);
}

// T2M evaluator with hidden sizes 2..4 and a 6-word GloVe table of width 4.
bool write_evaluator(const std::string& path) {
    const int64_t W = 4, POS = 15, TH = 2, MH = 2, CO = 4, MVH = 1, MVL = 2, PO = MULTIACT_N_FEATURES;
    mact_writer w;
    w.add_str("general.architecture", "t2m_evaluator");
    const std::pair<const char*, int64_t> dims[] = {
        {"t2m.dim_word", W},          {"t2m.dim_pos_ohot", POS},       {"t2m.dim_text_hidden", TH},
        {"t2m.dim_motion_hidden", MH}, {"t2m.dim_coemb_hidden", CO},   {"t2m.dim_movement_enc_hidden", MVH},
        {"t2m.dim_movement_latent", MVL}, {"t2m.dim_pose", PO},        {"t2m.max_text_len", 20},
        {"t2m.max_motion_length", MULTIACT_MAX_FRAMES}, {"t2m.unit_length", 4}};
    for (const auto& d : dims) w.add_u32(d.first, (uint32_t)d.second);
    w.add_f32("t2m.ln_eps", 1e-5f);
    w.add_f32("t2m.leaky_relu_slope", 0.2f);
    const std::vector<std::string> words = {"sos", "eos", "unk", "person", "walk", "forward"};
    w.add_str_array("t2m.glove.words", words);
    std::vector<float> mean((size_t)PO), stdv((size_t)PO);
    for (int64_t i = 0; i < PO; i++) mean[(size_t)i] = next_value(), stdv[(size_t)i] = 1.0f + next_value();
    w.add_f32_array("t2m.mean", mean);
    w.add_f32_array("t2m.std", stdv);
    const std::string mv = "t2m.movement_encoder.", te = "t2m.text_encoder.", me = "t2m.motion_encoder.";
    add_f32(&w, mv + "main.0.weight", {MVH, PO - 4, 4});
    add_f32(&w, mv + "main.0.bias", {MVH});
    add_f32(&w, mv + "main.3.weight", {MVL, MVH, 4});
    add_f32(&w, mv + "main.3.bias", {MVL});
    add_linear(&w, mv + "out_net.", TYPE_F32, MVL, MVL);
    auto gru = [&](const std::string& p, int64_t in, int64_t H) {
        for (const char* sfx : {"", "_reverse"}) {
            add_matrix(&w, p + "gru.weight_ih_l0" + sfx, TYPE_F16, 3 * H, in);
            add_matrix(&w, p + "gru.weight_hh_l0" + sfx, TYPE_F32, 3 * H, H);
            add_f32(&w, p + "gru.bias_ih_l0" + sfx, {3 * H});
            add_f32(&w, p + "gru.bias_hh_l0" + sfx, {3 * H});
        }
        add_f32(&w, p + "hidden", {2, 1, H});
    };
    auto head = [&](const std::string& p, int64_t in, int64_t mid, int64_t out) {
        add_linear(&w, p + "output_net.0.", TYPE_F32, mid, in);
        add_f32(&w, p + "output_net.1.weight", {mid}, 1.0f);
        add_f32(&w, p + "output_net.1.bias", {mid});
        add_linear(&w, p + "output_net.3.", TYPE_BF16, out, mid);
    };
    add_linear(&w, te + "pos_emb.", TYPE_F32, W, POS);
    add_linear(&w, te + "input_emb.", TYPE_F32, TH, W);
    gru(te, TH, TH);
    head(te, 2 * TH, CO, CO);
    add_linear(&w, me + "input_emb.", TYPE_F32, MH, MVL);
    gru(me, MH, MH);
    head(me, 2 * MH, MH, CO);
    add_f32(&w, "t2m.glove.vectors", {(int64_t)words.size(), W});
    return save(w, path);
}

bool write_rules(const std::string& path, int32_t n_refs, uint32_t mode) {
    paramgate_rules g;
    g.model_hash = 0x0123456789abcdefull;
    g.token_mode = mode;
    g.keep_backbone = mode == 1;
    g.layers = {1, 5};
    g.steps = {49, 47, 45};
    g.kappa = {0.5f, 1.5f};
    g.dim = 4;
    for (int32_t r = 0; r < n_refs; r++) {
        const float emb[4] = {next_value(), next_value(), 1.0f, -1.0f};
        g.add_reference(r ? "a person jumps" : "a person walks forward", r % 2 ? 5 : 1, emb);
    }
    std::vector<uint8_t> bytes;
    multiact_error err{};
    if (paramgate_serialize(g, &bytes, &err) != MULTIACT_OK ||
        write_file_atomic(path.c_str(), bytes.data(), bytes.size(), &err) != MULTIACT_OK) {
        std::fprintf(stderr, "make_seeds: %s: %s\n", path.c_str(), err.message);
        return false;
    }
    return true;
}

}  // namespace

#ifndef MULTIACT_FUZZ_NO_MAIN
int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_seeds DIR   (writes DIR/model, DIR/eval, DIR/paramgate; the folders must exist)\n");
        return 2;
    }
    const std::string d = argv[1];
    const bool ok = write_model(d + "/model/tiny_f32.mact", TYPE_F32, 4) &&
                    write_model(d + "/model/tiny_f16.mact", TYPE_F16, 4) &&
                    write_model(d + "/model/tiny_q8_0.mact", TYPE_Q8_0, 32) &&
                    write_evaluator(d + "/eval/tiny.mact") && write_rules(d + "/paramgate/refs0.mact", 0, 0) &&
                    write_rules(d + "/paramgate/refs2.mact", 2, 1);
    return ok ? 0 : 1;
}
#endif
