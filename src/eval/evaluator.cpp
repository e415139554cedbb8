// evaluator.cpp — loading and forward passes of the T2M evaluator networks
// (docs/evaluator.md §2, MDM networks/modules.py). Single-threaded; all scratch
// comes from the evaluator's arena, reserved at load.
#include "eval/evaluator.h"

#include <cmath>
#include <string>

#include "cpu/kernels.h"
#include "cpu/ops.h"
#include "io/tensor_table.h"

namespace multiact {

namespace {

// The tensors of one bidirectional GRU ("<pre>gru.*_l0[_reverse]", "<pre>hidden").
void gru_table(int64_t in, int64_t H, gru_weights* g, tensor_entry* t) {
    g->in = in;
    g->H = H;
    *t++ = tensor_weight("gru.weight_ih_l0", 3 * H, in, &g->w_ih[0]);
    *t++ = tensor_weight("gru.weight_hh_l0", 3 * H, H, &g->w_hh[0]);
    *t++ = tensor_f32("gru.bias_ih_l0", {3 * H}, &g->b_ih[0]);
    *t++ = tensor_f32("gru.bias_hh_l0", {3 * H}, &g->b_hh[0]);
    *t++ = tensor_weight("gru.weight_ih_l0_reverse", 3 * H, in, &g->w_ih[1]);
    *t++ = tensor_weight("gru.weight_hh_l0_reverse", 3 * H, H, &g->w_hh[1]);
    *t++ = tensor_f32("gru.bias_ih_l0_reverse", {3 * H}, &g->b_ih[1]);
    *t++ = tensor_f32("gru.bias_hh_l0_reverse", {3 * H}, &g->b_hh[1]);
    *t = tensor_f32("hidden", {2, 1, H}, &g->h0);
}
constexpr size_t GRU_TENSORS = 9;

// output_net: Linear(in, mid) -> LayerNorm(mid) -> LeakyReLU -> Linear(mid, out).
void head_table(int64_t in, int64_t mid, int64_t out, head_weights* h, tensor_entry* t) {
    *t++ = tensor_weight("output_net.0.weight", mid, in, &h->w0);
    *t++ = tensor_f32("output_net.0.bias", {mid}, &h->b0);
    *t++ = tensor_f32("output_net.1.weight", {mid}, &h->ln_g);
    *t++ = tensor_f32("output_net.1.bias", {mid}, &h->ln_b);
    *t++ = tensor_weight("output_net.3.weight", out, mid, &h->w3);
    *t = tensor_f32("output_net.3.bias", {out}, &h->b3);
}
constexpr size_t HEAD_TENSORS = 6;

// Every network tensor of the three encoders, once the sizes are known.
multiact_status load_networks(evaluator* ev, multiact_error* err) {
    const mact_file& f = ev->file;
    const int64_t Pin = ev->dim_pose - 4;
    const tensor_entry movement[] = {
        tensor_f32("main.0.weight", {ev->mov_hidden, Pin, 4}, &ev->conv0_w),
        tensor_f32("main.0.bias", {ev->mov_hidden}, &ev->conv0_b),
        tensor_f32("main.3.weight", {ev->mov_latent, ev->mov_hidden, 4}, &ev->conv1_w),
        tensor_f32("main.3.bias", {ev->mov_latent}, &ev->conv1_b),
        tensor_weight("out_net.weight", ev->mov_latent, ev->mov_latent, &ev->mov_out),
        tensor_f32("out_net.bias", {ev->mov_latent}, &ev->mov_out_b),
    };
    multiact_status st = load_tensors(f, "t2m.movement_encoder.", movement, err);
    if (st != MULTIACT_OK) return st;
    tensor_entry text[4 + GRU_TENSORS + HEAD_TENSORS] = {
        tensor_weight("pos_emb.weight", ev->dim_word, ev->dim_pos, &ev->pos_emb),
        tensor_f32("pos_emb.bias", {ev->dim_word}, &ev->pos_emb_b),
        tensor_weight("input_emb.weight", ev->text_hidden, ev->dim_word, &ev->text_in),
        tensor_f32("input_emb.bias", {ev->text_hidden}, &ev->text_in_b),
    };
    gru_table(ev->text_hidden, ev->text_hidden, &ev->text_gru, text + 4);
    head_table(2 * ev->text_hidden, ev->coemb, ev->coemb, &ev->text_head, text + 4 + GRU_TENSORS);
    if ((st = load_tensors(f, "t2m.text_encoder.", text, err)) != MULTIACT_OK) return st;
    tensor_entry motion[2 + GRU_TENSORS + HEAD_TENSORS] = {
        tensor_weight("input_emb.weight", ev->motion_hidden, ev->mov_latent, &ev->motion_in),
        tensor_f32("input_emb.bias", {ev->motion_hidden}, &ev->motion_in_b),
    };
    gru_table(ev->motion_hidden, ev->motion_hidden, &ev->motion_gru, motion + 2);
    head_table(2 * ev->motion_hidden, ev->motion_hidden, ev->coemb, &ev->motion_head, motion + 2 + GRU_TENSORS);
    return load_tensors(f, "t2m.motion_encoder.", motion, err);
}

size_t lin_scratch(const weight& W, int64_t M) { return linear_scratch_bytes(W, M); }

// Runs both directions over x [S][in] and writes [h_fwd, h_bwd] (2H) to out.
multiact_status bigru(evaluator* ev, const gru_weights& g, const float* x, int64_t S, float* out, multiact_error* err) {
    arena& a = ev->scratch;
    const size_t mark = a.mark();
    const int64_t H = g.H;
    float* gi = a.alloc_n<float>((size_t)(S * 3 * H));
    float* gh = a.alloc_n<float>((size_t)(3 * H));
    float* h = a.alloc_n<float>((size_t)H);
    size_t sb = lin_scratch(g.w_ih[0], S);
    if (lin_scratch(g.w_hh[0], 1) > sb) sb = lin_scratch(g.w_hh[0], 1);
    void* scr = sb ? a.alloc(sb) : nullptr;
    if (!gi || !gh || !h || (sb && !scr)) { a.rewind(mark); return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "evaluator scratch exhausted (GRU)"); }
    for (int d = 0; d < 2; d++) {
        linear(nullptr, g.w_ih[d], g.b_ih[d], x, g.in, S, gi, 3 * H, scr);
        std::memcpy(h, g.h0 + d * H, (size_t)H * sizeof(float));
        for (int64_t k = 0; k < S; k++) {
            const int64_t t = d ? S - 1 - k : k;
            linear(nullptr, g.w_hh[d], g.b_hh[d], h, H, 1, gh, 3 * H, scr);
            gru_combine(gi + t * 3 * H, gh, h, H, h);
        }
        std::memcpy(out + d * H, h, (size_t)H * sizeof(float));
    }
    a.rewind(mark);
    return MULTIACT_OK;
}

multiact_status head(evaluator* ev, const head_weights& hw, const float* x, float* emb, multiact_error* err) {
    arena& a = ev->scratch;
    const size_t mark = a.mark();
    const int64_t mid = hw.w0.rows;
    float* y = a.alloc_n<float>((size_t)mid);
    size_t sb = lin_scratch(hw.w0, 1);
    if (lin_scratch(hw.w3, 1) > sb) sb = lin_scratch(hw.w3, 1);
    void* scr = sb ? a.alloc(sb) : nullptr;
    if (!y || (sb && !scr)) { a.rewind(mark); return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "evaluator scratch exhausted (head)"); }
    linear(nullptr, hw.w0, hw.b0, x, hw.w0.cols, 1, y, mid, scr);
    layer_norm(nullptr, y, 1, mid, hw.ln_g, hw.ln_b, ev->ln_eps, y);
    leaky_relu(y, mid, ev->slope);
    linear(nullptr, hw.w3, hw.b3, y, mid, 1, emb, hw.w3.rows, scr);
    a.rewind(mark);
    return MULTIACT_OK;
}

}  // namespace

void evaluator_release(evaluator* ev) {
    arena_free(&ev->scratch);
    ev->file.close();
}

multiact_status evaluator_load(evaluator* ev, const char* path, bool use_mmap, bool verify, multiact_error* err) {
    if (!path) return fail(err, MULTIACT_ERR_INVALID_ARG, "evaluator path is null");
    mact_file& f = ev->file;
    multiact_status st = f.open(path, use_mmap, verify, err);
    if (st != MULTIACT_OK) return st;
    std::string arch;
    if (f.get_str("general.architecture", &arch, nullptr) != MULTIACT_OK || arch != "t2m_evaluator")
        return fail(err, MULTIACT_ERR_MODEL, "%s is not a T2M evaluator container (general.architecture \"%s\", expected "
                    "\"t2m_evaluator\"; write one with weights_converter/convert.py t2m)", path, arch.c_str());
    const meta_entry dims[] = {
        {"dim_word", 1, 1u << 20, nullptr, &ev->dim_word}, {"dim_pos_ohot", 1, 1u << 20, nullptr, &ev->dim_pos},
        {"dim_text_hidden", 1, 1u << 20, nullptr, &ev->text_hidden},
        {"dim_motion_hidden", 1, 1u << 20, nullptr, &ev->motion_hidden},
        {"dim_coemb_hidden", 1, 1u << 20, nullptr, &ev->coemb},
        {"dim_movement_enc_hidden", 1, 1u << 20, nullptr, &ev->mov_hidden},
        {"dim_movement_latent", 1, 1u << 20, nullptr, &ev->mov_latent},
        {"dim_pose", 1, 1u << 20, nullptr, &ev->dim_pose}, {"max_text_len", 1, 1u << 20, nullptr, &ev->max_text_len},
        {"max_motion_length", 1, 1u << 20, nullptr, &ev->max_frames}, {"unit_length", 1, 1u << 20, nullptr, &ev->unit},
    };
    if ((st = load_meta(f, "t2m.", dims, err)) != MULTIACT_OK) return st;
    if (ev->dim_pos != SLOT_COUNT) return fail(err, MULTIACT_ERR_MODEL, "t2m.dim_pos_ohot is %lld, expected %d", (long long)ev->dim_pos, SLOT_COUNT);
    if (ev->dim_pose != MULTIACT_N_FEATURES) return fail(err, MULTIACT_ERR_MODEL, "t2m.dim_pose is %lld, expected %d", (long long)ev->dim_pose, MULTIACT_N_FEATURES);
    if (ev->max_text_len != 20 || ev->max_frames != MULTIACT_MAX_FRAMES || ev->unit != 4)
        return fail(err, MULTIACT_ERR_MODEL, "evaluator expects max_text_len 20, max_motion_length 196, unit_length 4");
    if (ev->coemb > MULTIACT_EMBED_DIM) return fail(err, MULTIACT_ERR_MODEL, "t2m.dim_coemb_hidden %lld exceeds MULTIACT_EMBED_DIM", (long long)ev->coemb);
    f.get_f32("t2m.ln_eps", &ev->ln_eps, nullptr);
    f.get_f32("t2m.leaky_relu_slope", &ev->slope, nullptr);
    if ((st = load_networks(ev, err)) != MULTIACT_OK) return st;
    const int64_t P = ev->dim_pose;
    // GloVe table and vocabulary.
    std::vector<std::string> words;
    if ((st = f.get_str_array("t2m.glove.words", &words, err)) != MULTIACT_OK) return st;
    ev->n_words = (int64_t)words.size();
    if ((st = f.expect_f32("t2m.glove.vectors", {ev->n_words, ev->dim_word}, &ev->glove, err)) != MULTIACT_OK) return st;
    ev->vocab.index.clear();
    for (size_t i = 0; i < words.size(); i++) ev->vocab.index.emplace(words[i], (int32_t)i);
    const auto id = [&](const char* w) { auto it = ev->vocab.index.find(w); return it == ev->vocab.index.end() ? -1 : it->second; };
    ev->vocab.sos = id("sos"); ev->vocab.eos = id("eos"); ev->vocab.unk = id("unk");
    if (ev->vocab.sos < 0 || ev->vocab.eos < 0 || ev->vocab.unk < 0)
        return fail(err, MULTIACT_ERR_MODEL, "t2m.glove.words lacks one of sos, eos, unk");
    // Statistics: the exact float64 ones when stored.
    ev->mean.assign((size_t)P, 0.0);
    ev->std.assign((size_t)P, 1.0);
    const mact_kv* m64 = f.find_kv("t2m.mean_f64");
    const mact_kv* s64 = f.find_kv("t2m.std_f64");
    if (m64 && s64 && m64->typ == KV_ARR && s64->typ == KV_ARR && m64->elem == KV_F64 && s64->elem == KV_F64 &&
        m64->count == (uint64_t)P && s64->count == (uint64_t)P) {
        std::memcpy(ev->mean.data(), m64->value, (size_t)P * 8);
        std::memcpy(ev->std.data(), s64->value, (size_t)P * 8);
    } else {
        const float *m32, *s32;
        if ((st = f.get_f32_array("t2m.mean", (uint64_t)P, &m32, err)) != MULTIACT_OK) return st;
        if ((st = f.get_f32_array("t2m.std", (uint64_t)P, &s32, err)) != MULTIACT_OK) return st;
        for (int64_t i = 0; i < P; i++) { ev->mean[(size_t)i] = m32[i]; ev->std[(size_t)i] = s32[i]; }
    }
    for (int64_t i = 0; i < P; i++)
        if (!(ev->std[(size_t)i] > 0) || !std::isfinite(ev->mean[(size_t)i]))
            return fail(err, MULTIACT_ERR_MODEL, "evaluator statistics: dim %lld has std %g / mean %g", (long long)i,
                        ev->std[(size_t)i], ev->mean[(size_t)i]);
    ev->lex.reset(new lexicon());
    // Scratch: the motion path's worst case (196 frames) dominates the text path.
    const int64_t T = ev->max_frames, S = T / 4, Hm = ev->motion_hidden, Ht = ev->text_hidden;
    arena_size sz;
    sz.add_n<float>((uint64_t)(T * P));                 // normalized motion
    sz.add_n<float>((uint64_t)(T / 2 * ev->mov_hidden));  // conv 0
    sz.add_n<float>((uint64_t)(S + 1) * ev->mov_latent * 2);  // conv 1, out_net
    sz.add_n<float>((uint64_t)(S * Hm));               // input_emb
    sz.add_n<float>((uint64_t)(2 * Hm));               // final states
    sz.add_n<float>((uint64_t)(S * 3 * Hm + 3 * Hm + Hm));  // GRU
    sz.add(lin_scratch(ev->motion_gru.w_ih[0], S) + lin_scratch(ev->motion_gru.w_hh[0], 1));
    sz.add(lin_scratch(ev->mov_out, S) + lin_scratch(ev->motion_in, S));
    sz.add_n<float>((uint64_t)Hm);
    sz.add(lin_scratch(ev->motion_head.w0, 1) + lin_scratch(ev->motion_head.w3, 1));
    sz.add_n<float>((uint64_t)(22 * (ev->dim_word + ev->dim_pos + 3 * Ht + Ht + 2)));  // text path
    sz.add(lin_scratch(ev->text_in, 22) + lin_scratch(ev->text_gru.w_ih[0], 22) + lin_scratch(ev->pos_emb, 22));
    sz.add(lin_scratch(ev->text_head.w0, 1) + lin_scratch(ev->text_head.w3, 1));
    sz.add(4096);
    if (sz.overflow) return fail(err, MULTIACT_ERR_MODEL, "evaluator scratch size overflows");
    return arena_init(&ev->scratch, (size_t)sz.bytes, err);
}

multiact_status motion_embedding_normalized(evaluator* ev, const float* motion, int32_t m_len, float* emb, multiact_error* err) {
    const int64_t P = ev->dim_pose, Pin = P - 4, T = ev->max_frames;
    if (m_len < 4 || m_len > T || m_len % 4)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "motion length %d: expected a multiple of 4 in [4, %lld]", m_len, (long long)T);
    const int64_t S = m_len / 4;
    // Only the frames the last GRU step depends on (≤ 4S + 4) are convolved;
    // the conv sees zeros past them exactly where PyTorch's padding starts.
    const int64_t L0 = 4 * S + 4 < T ? 4 * S + 4 : T;
    arena& a = ev->scratch;
    a.reset();
    float* x = a.alloc_n<float>((size_t)(L0 * Pin));
    float* c0 = a.alloc_n<float>((size_t)(L0 / 2 * ev->mov_hidden));
    float* c1 = a.alloc_n<float>((size_t)((S + 1) * ev->mov_latent));
    float* mv = a.alloc_n<float>((size_t)((S + 1) * ev->mov_latent));
    float* xe = a.alloc_n<float>((size_t)(S * ev->motion_hidden));
    float* hcat = a.alloc_n<float>((size_t)(2 * ev->motion_hidden));
    size_t sb = lin_scratch(ev->mov_out, S);
    if (lin_scratch(ev->motion_in, S) > sb) sb = lin_scratch(ev->motion_in, S);
    void* scr = sb ? a.alloc(sb) : nullptr;
    if (!x || !c0 || !c1 || !mv || !xe || !hcat || (sb && !scr))
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "evaluator scratch exhausted (motion)");
    for (int64_t t = 0; t < L0; t++) std::memcpy(x + t * Pin, motion + t * P, (size_t)Pin * sizeof(float));  // drop the 4 foot contacts
    conv1d(nullptr, x, L0, Pin, ev->conv0_w, ev->conv0_b, ev->mov_hidden, 4, 2, 1, c0);
    leaky_relu(c0, L0 / 2 * ev->mov_hidden, ev->slope);
    const int64_t L1 = conv1d_out_len(L0 / 2, 4, 2, 1);
    conv1d(nullptr, c0, L0 / 2, ev->mov_hidden, ev->conv1_w, ev->conv1_b, ev->mov_latent, 4, 2, 1, c1);
    leaky_relu(c1, L1 * ev->mov_latent, ev->slope);
    linear(nullptr, ev->mov_out, ev->mov_out_b, c1, ev->mov_latent, S, mv, ev->mov_latent, scr);
    linear(nullptr, ev->motion_in, ev->motion_in_b, mv, ev->mov_latent, S, xe, ev->motion_hidden, scr);
    multiact_status st = bigru(ev, ev->motion_gru, xe, S, hcat, err);
    if (st != MULTIACT_OK) return st;
    return head(ev, ev->motion_head, hcat, emb, err);
}

multiact_status motion_embedding(evaluator* ev, const float* features, int32_t n_frames, float* emb, multiact_error* err) {
    if (!features || !emb) return fail(err, MULTIACT_ERR_INVALID_ARG, "motion features or output is null");
    const int64_t P = ev->dim_pose, T = ev->max_frames;
    if (n_frames < 4 || n_frames > T)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "motion has %d frames: the evaluator needs 4 to %lld", n_frames, (long long)T);
    // Normalized, zero-padded 196-frame tensor; lives in the caller-invisible part of the arena.
    arena& a = ev->scratch;
    a.reset();
    const size_t need = (size_t)(T * P) * sizeof(float);
    // Borrow the top of the arena for the input so the network's allocations (from the bottom) stay valid.
    if (a.cap < need + 64) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "evaluator scratch exhausted (input)");
    float* m = reinterpret_cast<float*>(a.base + ((a.cap - need) & ~(size_t)63));
    for (int64_t t = 0; t < T; t++) {
        for (int64_t d = 0; d < P; d++) {
            const float v = t < n_frames ? features[t * P + d] : 0.0f;
            if (t < n_frames && !std::isfinite(v))
                return fail(err, MULTIACT_ERR_INVALID_ARG, "motion feature [%lld][%lld] is not finite", (long long)t, (long long)d);
            m[t * P + d] = t < n_frames ? (float)(((double)v - ev->mean[(size_t)d]) / ev->std[(size_t)d]) : 0.0f;
        }
    }
    const size_t saved_cap = a.cap;
    a.cap = (size_t)(reinterpret_cast<uint8_t*>(m) - a.base);
    const multiact_status st = motion_embedding_normalized(ev, m, n_frames / 4 * 4, emb, err);
    a.cap = saved_cap;
    return st;
}

multiact_status text_embedding(evaluator* ev, const text_input& in, float* emb, multiact_error* err) {
    const int64_t S = in.n_tokens, W = ev->dim_word, Ht = ev->text_hidden;
    if (S < 2 || S > 22) return fail(err, MULTIACT_ERR_INVALID_ARG, "text input has %lld tokens", (long long)S);
    arena& a = ev->scratch;
    a.reset();
    float* oh = a.alloc_n<float>((size_t)(S * ev->dim_pos));
    float* x = a.alloc_n<float>((size_t)(S * W));
    float* xe = a.alloc_n<float>((size_t)(S * Ht));
    float* hcat = a.alloc_n<float>((size_t)(2 * Ht));
    size_t sb = lin_scratch(ev->pos_emb, S);
    if (lin_scratch(ev->text_in, S) > sb) sb = lin_scratch(ev->text_in, S);
    void* scr = sb ? a.alloc(sb) : nullptr;
    if (!oh || !x || !xe || !hcat || (sb && !scr)) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "evaluator scratch exhausted (text)");
    std::memset(oh, 0, (size_t)(S * ev->dim_pos) * sizeof(float));
    for (int64_t i = 0; i < S; i++) {
        if (in.word_idx[i] < 0 || in.word_idx[i] >= ev->n_words || in.slot[i] < 0 || in.slot[i] >= ev->dim_pos)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "text token %lld out of range", (long long)i);
        oh[i * ev->dim_pos + in.slot[i]] = 1.0f;
    }
    linear(nullptr, ev->pos_emb, ev->pos_emb_b, oh, ev->dim_pos, S, x, W, scr);  // pos_emb(one-hot)
    for (int64_t i = 0; i < S; i++) add_inplace(x + i * W, ev->glove + (int64_t)in.word_idx[i] * W, W);
    linear(nullptr, ev->text_in, ev->text_in_b, x, W, S, xe, Ht, scr);
    multiact_status st = bigru(ev, ev->text_gru, xe, S, hcat, err);
    if (st != MULTIACT_OK) return st;
    return head(ev, ev->text_head, hcat, emb, err);
}

}  // namespace multiact
