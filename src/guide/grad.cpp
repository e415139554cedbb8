// grad.cpp — forward recording and backward rules of the guidance tape.
// Backward rules (row-major, per row unless noted):
//   linear      dx += dy W
//   layer norm  dx += rstd (γ⊙dy − mean(γ⊙dy) − x̂ mean(γ⊙dy⊙x̂))
//   gelu        dx += dy (Φ(x) + x φ(x))
//   softmax     dS  = P ⊙ (dP − Σ_k dP⊙P)
//   attention   dV += Pᵀ dO, dP = dO Vᵀ, dQ += s dS K, dK += s dSᵀ Q
#include "guide/grad.h"

#include <cmath>
#include <initializer_list>

#include "core/mathf.h"
#include "cpu/kernels.h"
#include "cpu/ops.h"
#include "model/attention.h"

namespace multiact {

namespace {

// fn(r0, r1) over chunks of rows taken in turn by the pool's threads; every
// row's arithmetic is the same whichever thread runs it.
template <class Fn> void for_rows(pool* p, int64_t rows, Fn fn) {
    auto run = [&](int64_t b, int64_t e, int) { fn(b, e); };
    pool_for_chunks(p, rows, 16, run);
}

// y[r, :n] += x[r, :n] for rows r < rows.
void add_rows(float* y, int64_t ldy, const float* x, int64_t ldx, int64_t rows, int64_t n) {
    for (int64_t r = 0; r < rows; r++) add_inplace(y + r * ldy, x + r * ldx, n);
}

}  // namespace

struct gnode {
    gop   op = GOP_COUNT;
    gvar* out = nullptr;
    gvar* in0 = nullptr;
    gvar* in1 = nullptr;
    weight W;                       // linear
    weight Wt;                      // its transposed copy (data null: none)
    bool Wt_dot = false;            // Wt.data is bf16 dot panels
    const float* p0 = nullptr;      // linear bias / LN gamma / add_const table
    const float* p1 = nullptr;      // LN beta
    float eps = 0.0f;
    int64_t ldc = 0;
    attn_args at;                   // attention
    float* saved = nullptr;         // attention probabilities [n_seq][H][rows / n_seq][n_keys]
    gvar* probs = nullptr;          // the same, exposed as a tape value (attention only)
};

size_t tape_bytes(size_t max_nodes, size_t value_floats) {
    arena_size s;
    s.add_n<gnode>(max_nodes);
    s.add_n<float>(2 * value_floats);
    s.add(64 * max_nodes * 4);  // alignment slack of vars and buffers
    return (size_t)s.bytes;
}

void tape::reset(arena* a, pool* p) {
    a_ = a;
    p_ = p;
    n_ = 0;
    oom_ = false;
    cap_ = 0;
    nodes_ = nullptr;
    n_free_ = 0;
}

gvar* tape::new_var(int64_t rows, int64_t cols, bool requires_grad) {
    float* val = take((size_t)(rows * cols));
    if (!val) return nullptr;
    gvar* v = input(val, rows, cols, cols, requires_grad);
    if (v) v->own_val = true;
    return v;
}

float* tape::take(size_t len) {
    int best = -1;
    for (int i = 0; i < n_free_; i++)
        if (free_len_[i] >= len && (best < 0 || free_len_[i] < free_len_[best])) best = i;
    if (best < 0) {
        float* b = a_->alloc_n<float>(len);
        if (!b) oom_ = true;
        return b;
    }
    float* b = free_buf_[best];
    n_free_--;
    free_buf_[best] = free_buf_[n_free_];
    free_len_[best] = free_len_[n_free_];
    return b;
}

void tape::give(float* buf, size_t len) {
    if (n_free_ < kFreeSlots) {
        free_buf_[n_free_] = buf;
        free_len_[n_free_] = len;
        n_free_++;
    }
}

void tape::drop(gvar* v) {
    if (!v || !v->val || !v->own_val || v->val_needed) return;
    give(v->val, (size_t)(v->rows * v->ld));
    v->val = nullptr;
    v->own_val = false;
}

// Nodes are arena records reached through a pointer array that grows in
// chunks of 64 (the old chunk stays in the arena until the caller rewinds).
gnode* tape::push(gop op, gvar* out, gvar* in0, gvar* in1) {
    gnode* slot = a_->alloc_n<gnode>(1);
    if (!slot) { oom_ = true; return nullptr; }
    if (n_ == cap_) {
        gnode** arr = a_->alloc_n<gnode*>(cap_ + 64);
        if (!arr) { oom_ = true; return nullptr; }
        for (size_t i = 0; i < n_; i++) arr[i] = nodes_[i];
        nodes_ = arr;
        cap_ += 64;
    }
    nodes_[n_++] = slot;
    *slot = gnode{};
    slot->op = op;
    slot->out = out;
    slot->in0 = in0;
    slot->in1 = in1;
    return slot;
}

float* tape::grad_of(gvar* v) {
    if (!v->grad) {
        const size_t len = (size_t)(v->rows * v->ld);
        v->grad = take(len);
        if (!v->grad) return nullptr;
        v->own_grad = true;
        std::memset(v->grad, 0, sizeof(float) * len);
    }
    return v->grad;
}

// Every consumer of a node's output runs its backward before the node itself
// (reverse tape order), so after the node the output's gradient is dead.
void tape::release_grad(gvar* v) {
    if (!v || !v->grad || !v->own_grad) return;
    give(v->grad, (size_t)(v->rows * v->ld));
    v->grad = nullptr;
    v->own_grad = false;
}

gvar* tape::input(float* val, int64_t rows, int64_t cols, int64_t ld, bool requires_grad) {
    gvar* v = a_->alloc_n<gvar>(1);
    if (!v) { oom_ = true; return nullptr; }
    *v = gvar{};
    v->val = val;
    v->rows = rows;
    v->cols = cols;
    v->ld = ld;
    v->requires_grad = requires_grad;
    return v;
}

gvar* tape::linear(gvar* x, const weight& W, const float* bias, const weight* Wt, const void* packed, bool wt_dot) {
    if (oom_ || !live(x)) return nullptr;
    gvar* y = new_var(x->rows, W.rows, x->requires_grad);
    if (!y) return nullptr;
    const size_t m = a_->mark();
    void* scratch = nullptr;
    const size_t sb = linear_scratch_bytes(W, x->rows);
    if (sb) {
        scratch = a_->alloc(sb);
        if (!scratch) { oom_ = true; return nullptr; }
    }
    multiact::linear_packed(p_, W, packed, bias, x->val, x->ld, x->rows, y->val, y->ld, scratch);
    a_->rewind(m);
    gnode* n = push(GOP_LINEAR, y, x);
    if (!n) return nullptr;
    n->W = W;
    if (Wt && Wt->data) {
        n->Wt = *Wt;
        n->Wt_dot = wt_dot;
    }
    n->p0 = bias;
    return y;
}

gvar* tape::add(gvar* a, gvar* b) {
    if (oom_ || !live(a) || !live(b)) return nullptr;
    gvar* y = new_var(a->rows, a->cols, a->requires_grad || b->requires_grad);
    if (!y) return nullptr;
    for_rows(p_, a->rows, [&](int64_t r0, int64_t r1) {
        for (int64_t r = r0; r < r1; r++) {
            float* yr = y->val + r * y->ld;
            const float* ar = a->val + r * a->ld;
            const float* br = b->val + r * b->ld;
            for (int64_t c = 0; c < a->cols; c++) yr[c] = ar[c] + br[c];
        }
    });
    gnode* n = push(GOP_ADD, y, a, b);
    if (!n) return nullptr;
    return y;
}

gvar* tape::add_const(gvar* x, const float* c, int64_t ldc, int64_t period) {
    if (oom_ || !live(x)) return nullptr;
    gvar* y = new_var(x->rows, x->cols, x->requires_grad);
    if (!y) return nullptr;
    if (period <= 0) period = x->rows;
    for_rows(p_, x->rows, [&](int64_t r0, int64_t r1) {
        for (int64_t r = r0; r < r1; r++) {
            float* yr = y->val + r * y->ld;
            const float* xr = x->val + r * x->ld;
            const float* cr = c + (r % period) * ldc;
            for (int64_t k = 0; k < x->cols; k++) yr[k] = xr[k] + cr[k];
        }
    });
    gnode* n = push(GOP_ADD_CONST, y, x);
    if (!n) return nullptr;
    n->p0 = c;
    n->ldc = ldc;
    return y;
}

gvar* tape::layer_norm(gvar* x, const float* gamma, const float* beta, float eps) {
    if (oom_ || !live(x)) return nullptr;
    x->val_needed = true;
    gvar* y = new_var(x->rows, x->cols, x->requires_grad);
    if (!y) return nullptr;
    if (x->ld == x->cols) {
        multiact::layer_norm(p_, x->val, x->rows, x->cols, gamma, beta, eps, y->val);
    } else {
        for (int64_t r = 0; r < x->rows; r++)
            multiact::layer_norm(nullptr, x->val + r * x->ld, 1, x->cols, gamma, beta, eps, y->val + r * y->ld);
    }
    gnode* n = push(GOP_LAYER_NORM, y, x);
    if (!n) return nullptr;
    n->p0 = gamma;
    n->p1 = beta;
    n->eps = eps;
    return y;
}

gvar* tape::gelu(gvar* x) {
    if (oom_ || !live(x)) return nullptr;
    x->val_needed = true;
    gvar* y = new_var(x->rows, x->cols, x->requires_grad);
    if (!y) return nullptr;
    for_rows(p_, x->rows, [&](int64_t r0, int64_t r1) {
        for (int64_t r = r0; r < r1; r++) {
            std::memcpy(y->val + r * y->ld, x->val + r * x->ld, sizeof(float) * (size_t)x->cols);
            multiact::gelu(y->val + r * y->ld, x->cols);
        }
    });
    return push(GOP_GELU, y, x) ? y : nullptr;
}

// Floats from one sequence's keys (and values) to the next.
static inline int64_t kv_seq(const attn_args& a) { return a.kv ? a.kv->rows / a.n_seq * a.kv->ld : a.k_seq; }

// Column blocks of head h of sequence s.
static inline const float* k_ptr(const attn_args& a, int64_t s, int h, int64_t* ld) {
    if (a.kv) { *ld = a.kv->ld; return a.kv->val + s * kv_seq(a) + a.k_col + (int64_t)h * a.head_dim; }
    *ld = a.ld_const;
    return a.k_const + s * a.k_seq + (int64_t)h * a.head_dim;
}
static inline const float* v_ptr(const attn_args& a, int64_t s, int h, int64_t* ld) {
    if (a.kv) { *ld = a.kv->ld; return a.kv->val + s * kv_seq(a) + a.v_col + (int64_t)h * a.head_dim; }
    *ld = a.ld_const;
    return a.v_const + s * a.k_seq + (int64_t)h * a.head_dim;
}

// The forward of both attention nodes: every head's probabilities kept in
// probs [n_seq][H][rows / n_seq][n_keys] for the backward, and the output y if asked for.
static void attention_fwd(pool* p, const gvar* q, const attn_args& a, float* probs, gvar* y) {
    attention_args f;
    const int64_t Tq = q->rows / a.n_seq;
    f.n_seq = a.n_seq;
    f.heads = a.n_heads;
    f.head_dim = a.head_dim;
    f.Tq = Tq;
    f.Tk = a.n_keys;
    f.q = q->val + a.q_col;
    f.ldq = q->ld;
    f.q_seq = Tq * q->ld;
    f.k = k_ptr(a, 0, 0, &f.ldk);
    f.k_seq = kv_seq(a);
    if (y) {
        f.v = v_ptr(a, 0, 0, &f.ldv);
        f.v_seq = f.k_seq;
        f.o = y->val;
        f.ldo = y->ld;
        f.o_seq = Tq * y->ld;
    }
    f.mask = a.key_mask;
    f.mask_seq = a.key_mask ? a.mask_seq : 0;
    f.scale = a.scale;
    f.scores = probs;
    f.keep = true;
    attention(p, f);
}

// Sequences must split the rows evenly (a caller's contract; the tape reports
// a broken one as a failed tape rather than read past a block).
static bool seqs_ok(const gvar* q, const attn_args& a) { return a.n_seq >= 1 && q->rows % a.n_seq == 0; }

gvar* tape::attention(gvar* q, const attn_args& args, gvar** probs_out) {
    if (oom_ || !live(q) || (args.kv && !live(args.kv))) return nullptr;
    if (!seqs_ok(q, args)) { oom_ = true; return nullptr; }
    q->val_needed = true;
    if (args.kv) args.kv->val_needed = true;
    const bool rg = q->requires_grad || (args.kv && args.kv->requires_grad);
    const int64_t N = q->rows, S = args.n_keys, D = (int64_t)args.n_heads * args.head_dim;
    gvar* y = new_var(N, D, rg);
    float* probs = a_->alloc_n<float>((size_t)(args.n_heads * N * S));
    if (!y || !probs) { oom_ = true; return nullptr; }
    attention_fwd(p_, q, args, probs, y);
    gnode* n = push(GOP_ATTENTION, y, q, args.kv);
    if (!n) return nullptr;
    n->at = args;
    n->saved = probs;
    if (probs_out) {
        gvar* pv = input(probs, (int64_t)args.n_heads * N, S, S, rg);
        if (!pv) return nullptr;
        n->probs = pv;
        *probs_out = pv;
    }
    return y;
}

gvar* tape::attn_probs(gvar* q, const attn_args& args) {
    if (oom_ || !live(q) || (args.kv && !live(args.kv))) return nullptr;
    if (!seqs_ok(q, args)) { oom_ = true; return nullptr; }
    q->val_needed = true;
    if (args.kv) args.kv->val_needed = true;
    const bool rg = q->requires_grad || (args.kv && args.kv->requires_grad);
    const int64_t N = q->rows, S = args.n_keys;
    gvar* y = new_var((int64_t)args.n_heads * N, S, rg);
    if (!y) return nullptr;
    attention_fwd(p_, q, args, y->val, nullptr);
    gnode* n = push(GOP_ATTN_PROBS, y, q, args.kv);
    if (!n) return nullptr;
    n->at = args;
    n->saved = y->val;
    return y;
}

void linear_backward_input(pool* p, const weight& W, const float* dy, int64_t lddy, int64_t M, float* dx,
                           int64_t lddx, bool accumulate, float* scratch) {
    if (W.typ == TYPE_F32) {
        gemm_nn_f32(p, M, W.cols, W.rows, dy, lddy, static_cast<const float*>(W.data), W.cols, dx, lddx, accumulate);
        return;
    }
    const int64_t rb = row_bytes(W.typ, W.cols);
    const uint8_t* base = static_cast<const uint8_t*>(W.data);
    for (int64_t r0 = 0; r0 < W.rows; r0 += LINBW_TILE) {
        const int64_t nr = W.rows - r0 < LINBW_TILE ? W.rows - r0 : LINBW_TILE;
        for (int64_t r = 0; r < nr; r++) dequantize_row(W.typ, base + (r0 + r) * rb, scratch + r * W.cols, W.cols);
        gemm_nn_f32(p, M, W.cols, nr, dy + r0, lddy, scratch, W.cols, dx, lddx, accumulate || r0 > 0);
    }
}

void linear_backward_input_t(pool* p, const weight& Wt, const float* dy, int64_t lddy, int64_t M, float* dx,
                             int64_t lddx, bool accumulate, float* tmp, void* scratch, bool dot) {
    const int64_t K = Wt.rows;
    if (dot) linear_bf16(p, Wt, Wt.data, nullptr, dy, lddy, M, accumulate ? tmp : dx, accumulate ? K : lddx, scratch);
    else multiact::linear(p, Wt, nullptr, dy, lddy, M, accumulate ? tmp : dx, accumulate ? K : lddx, scratch);
    if (accumulate) add_rows(dx, lddx, tmp, K, M, K);
}

void tape::backward(gvar* out, const float* dout) {
    if (oom_ || !out) return;
    float* g = grad_of(out);
    if (!g) return;
    for (int64_t r = 0; r < out->rows; r++)
        for (int64_t c = 0; c < out->cols; c++) g[r * out->ld + c] += dout[r * out->cols + c];
    for (size_t i = n_; i-- > 0;) {
        gnode& n = *nodes_[i];
        const bool has_grad = n.out->grad || (n.probs && n.probs->grad);
        if (!has_grad || !n.out->requires_grad) continue;  // nothing flows through
        backward_node(n);
        if (oom_) return;
        release_grad(n.out);
        release_grad(n.probs);
    }
}

// dS = P ⊙ (dP − rowsum(dP ⊙ P)), in place over dP.
static void softmax_backward_rows(const float* P, float* dP, int64_t rows, int64_t n) {
    for (int64_t i = 0; i < rows; i++) {
        const float* pr = P + i * n;
        float* dr = dP + i * n;
        float dot = 0.0f;
        for (int64_t k = 0; k < n; k++) dot += pr[k] * dr[k];
        for (int64_t k = 0; k < n; k++) dr[k] = pr[k] * (dr[k] - dot);
    }
}

// For head h of sequence sq: dQ_h += s dS K_h, and if K is on the tape
// dK_h += s dSᵀ Q_h (dS [N, S], N the sequence's rows; dSt [S, N] scratch).
static void attn_backward_scores(const gvar* q, float* dq, const attn_args& at, int64_t sq, int h, float* dS, float* dkv,
                                 float* dSt) {
    const int64_t N = q->rows / at.n_seq, S = at.n_keys, d = at.head_dim;
    const int64_t q_off = sq * N * q->ld + at.q_col + (int64_t)h * d;
    int64_t ldk;
    const float* K = k_ptr(at, sq, h, &ldk);
    for (int64_t i = 0; i < N * S; i++) dS[i] *= at.scale;
    if (dq) gemm_nn_f32(nullptr, N, d, S, dS, S, K, ldk, dq + q_off, q->ld, true);
    if (dkv) {
        for (int64_t i = 0; i < N; i++)
            for (int64_t j = 0; j < S; j++) dSt[j * N + i] = dS[i * S + j];
        gemm_nn_f32(nullptr, S, d, N, dSt, N, q->val + q_off, q->ld, dkv + sq * kv_seq(at) + at.k_col + (int64_t)h * d,
                    at.kv->ld, true);
    }
}

void tape::backward_node(gnode& n) {
    const float* gy = n.out->grad;  // may be null for attention whose probabilities alone carry a gradient
    gvar* x = n.in0;
    switch (n.op) {
        case GOP_LINEAR: {
            if (!x->requires_grad) break;
            float* dx = grad_of(x);
            if (!dx) return;
            const size_t m = a_->mark();
            if (n.Wt.data) {
                float* tmp = a_->alloc_n<float>((size_t)(x->rows * n.Wt.rows));
                const size_t sb = n.Wt_dot ? linear_bf16_scratch_bytes(x->rows, n.Wt.cols) : linear_scratch_bytes(n.Wt, x->rows);
                void* qs = sb ? a_->alloc(sb) : nullptr;
                if (!tmp || (sb && !qs)) { oom_ = true; return; }
                linear_backward_input_t(p_, n.Wt, gy, n.out->ld, x->rows, dx, x->ld, true, tmp, qs, n.Wt_dot);
                a_->rewind(m);
                break;
            }
            float* scratch = nullptr;
            if (n.W.typ != TYPE_F32) {
                scratch = a_->alloc_n<float>((size_t)(LINBW_TILE * n.W.cols));
                if (!scratch) { oom_ = true; return; }
            }
            linear_backward_input(p_, n.W, gy, n.out->ld, x->rows, dx, x->ld, true, scratch);
            a_->rewind(m);
            break;
        }
        case GOP_ADD:
        case GOP_ADD_CONST: {
            for (gvar* in : {n.in0, n.op == GOP_ADD ? n.in1 : nullptr}) {
                if (!in || !in->requires_grad) continue;
                float* d = grad_of(in);
                if (!d) return;
                add_rows(d, in->ld, gy, n.out->ld, in->rows, in->cols);
            }
            break;
        }
        case GOP_LAYER_NORM: {
            if (!x->requires_grad) break;
            float* dx = grad_of(x);
            if (!dx) return;
            for_rows(p_, x->rows, [&](int64_t r0, int64_t r1) {
                for (int64_t r = r0; r < r1; r++)
                    multiact::layer_norm_backward(x->val + r * x->ld, gy + r * n.out->ld, x->cols, n.p0, n.eps,
                                                  dx + r * x->ld);
            });
            break;
        }
        case GOP_GELU: {
            if (!x->requires_grad) break;
            float* dx = grad_of(x);
            if (!dx) return;
            for_rows(p_, x->rows, [&](int64_t r0, int64_t r1) {
                for (int64_t r = r0; r < r1; r++)
                    multiact::gelu_backward(x->val + r * x->ld, gy + r * n.out->ld, dx + r * x->ld, x->cols);
            });
            break;
        }
        case GOP_ATTENTION:
        case GOP_ATTN_PROBS: {
            const attn_args& at = n.at;
            const int64_t N = x->rows / at.n_seq, S = at.n_keys, d = at.head_dim;  // N: one sequence's rows
            float* dq = x->requires_grad ? grad_of(x) : nullptr;
            float* dkv = (at.kv && at.kv->requires_grad) ? grad_of(at.kv) : nullptr;
            if (oom_) return;
            // One job per (sequence, head), run whole on one thread: each writes
            // only its own rows and columns of dq and dkv, so the bits are the
            // same for any thread count. Per worker: dP [N, S] and one [S, N]
            // buffer for the transposes, Pᵀ (for dV) and then dSᵀ (for dK).
            const int64_t jobs = (int64_t)at.n_seq * at.n_heads;
            const int nth = pool_threads(p_);
            const int nw = (int64_t)nth < jobs ? nth : (int)jobs;
            const int64_t per = N * S + (dkv ? S * N : 0);
            const size_t m = a_->mark();
            float* slots = a_->alloc_n<float>((size_t)(nw * per));
            if (!slots) { oom_ = true; return; }
            std::atomic<int64_t> next{0};
            auto job = [&](int ith, int) {
                if (ith >= nw) return;
                float* dP = slots + ith * per;
                float* Pt = dkv ? dP + N * S : nullptr;  // Pᵀ, then dSᵀ
                // (sequence, head) blocks of the probabilities, taken in turn (pool.h pool_for_chunks)
                for (int64_t blk = next.fetch_add(1, std::memory_order_relaxed); blk < jobs;
                     blk = next.fetch_add(1, std::memory_order_relaxed)) {
                    const int64_t sq = blk / at.n_heads;
                    const int h = (int)(blk % at.n_heads);
                    const float* P = n.saved + blk * N * S;
                    if (n.op == GOP_ATTENTION && !gy) {
                        std::memset(dP, 0, sizeof(float) * (size_t)(N * S));
                    } else if (n.op == GOP_ATTENTION) {
                        int64_t ldv;
                        const float* V = v_ptr(at, sq, h, &ldv);
                        const float* dO = gy + sq * N * n.out->ld + (int64_t)h * d;
                        gemm_nt_f32(nullptr, N, S, d, 1.0f, dO, n.out->ld, V, ldv, dP, S);
                        if (dkv) {  // dV_h += P_hᵀ dO_h
                            for (int64_t i = 0; i < N; i++)
                                for (int64_t j = 0; j < S; j++) Pt[j * N + i] = P[i * S + j];
                            gemm_nn_f32(nullptr, S, d, N, Pt, N, dO, n.out->ld,
                                        dkv + sq * kv_seq(at) + at.v_col + (int64_t)h * d, at.kv->ld, true);
                        }
                    } else {
                        for (int64_t i = 0; i < N; i++)
                            std::memcpy(dP + i * S, gy + (blk * N + i) * n.out->ld, sizeof(float) * (size_t)S);
                    }
                    if (n.probs && n.probs->grad)
                        for (int64_t i = 0; i < N * S; i++) dP[i] += n.probs->grad[blk * N * S + i];
                    softmax_backward_rows(P, dP, N, S);
                    attn_backward_scores(x, dq, at, sq, h, dP, dkv, Pt);
                }
            };
            pool_for(p_, job);
            a_->rewind(m);
            break;
        }
        case GOP_COUNT: break;
    }
}

}  // namespace multiact
