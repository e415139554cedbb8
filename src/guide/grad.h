// grad.h — the library's reverse-mode autograd, for exactly the path the
// MultiAct loss needs (docs/method.md §2): input projection → positional encoding
// → decoder layers 0…ℓ → softmax of layer ℓ's cross-attention. Gradients flow
// to activations only: weights and the text memory are constants, so they get
// no gradient buffers. Every node and buffer comes from one arena, sized up
// front by the caller; a tape is rebuilt for each guidance iteration after
// rewinding that arena, so nothing touches the heap.
//
// Shapes are row-major [rows, cols] with a row stride `ld` (paper notation:
// N frames as rows, 263 / 512 / 1536 features as columns).
#pragma once

#include "core/arena.h"
#include "core/common.h"
#include "core/pool.h"

namespace multiact {

struct gnode;

// A value on the tape: rows × cols f32 with row stride ld, and its gradient
// (same layout) when requires_grad.
struct gvar {
    float*  val = nullptr;
    float*  grad = nullptr;
    int64_t rows = 0, cols = 0, ld = 0;
    bool    requires_grad = false;
    bool    own_grad = false;    // grad came from the tape (not the caller): recycled once spent
    bool    own_val = false;     // val came from the tape
    bool    val_needed = false;  // a node's backward reads val (layer norm, GELU, attention inputs)
};

enum gop : uint32_t {
    GOP_LINEAR = 0,      // y = x Wᵀ + b
    GOP_ADD = 1,         // y = a + b
    GOP_ADD_CONST = 2,   // y = x + C            (C constant, e.g. positional encoding)
    GOP_LAYER_NORM = 3,  // y = LN(x) γ + β
    GOP_GELU = 4,        // y = x Φ(x)
    GOP_ATTENTION = 5,   // y = concat_h softmax(s Q_h K_hᵀ, mask) V_h
    GOP_ATTN_PROBS = 6,  // P_h = softmax(s Q_h K_hᵀ, mask), the captured map
    GOP_COUNT
};

// Attention operands: Q (and optionally K/V) as column blocks of tape values,
// or K/V as constants (the cross-attention memory). n_seq sequences of equal
// length share a node: the tape value's rows are n_seq blocks of rows / n_seq,
// each attending only to its own keys (its own rows of kv, or the constant
// memory k_seq floats on, with its own key mask mask_seq bytes on).
struct attn_args {
    int32_t n_heads = 0, head_dim = 0;
    float   scale = 1.0f;
    const uint8_t* key_mask = nullptr;  // [n_keys], non-zero = padded key (excluded)
    int64_t q_col = 0;                  // Q = q->val[:, q_col : q_col + n_heads*head_dim]
    gvar*   kv = nullptr;               // if set, K and V are columns of kv (self-attention)
    int64_t k_col = 0, v_col = 0;
    const float* k_const = nullptr;     // else constant K/V [n_keys, ld_const]
    const float* v_const = nullptr;
    int64_t ld_const = 0;
    int64_t n_keys = 0;                 // keys per sequence
    int32_t n_seq = 1;
    int64_t k_seq = 0;                  // constant K/V: floats from one sequence's memory to the next
    int64_t mask_seq = 0;               // key_mask: bytes from one sequence's mask to the next
};

class tape {
public:
    // All nodes, values and gradients come from `a`; the caller rewinds it.
    void reset(arena* a, pool* p);
    bool ok() const { return !oom_; }  // false once the arena ran out (results invalid)

    gvar* input(float* val, int64_t rows, int64_t cols, int64_t ld, bool requires_grad);
    // Wt (optional): Wᵀ as its own weight (guide/tweights.h); the backward
    // then runs as a linear layer in Wt's storage type instead of through f32.
    // `packed`: W's pre-packed copy (kernels.h linear_packed, the same bits), or null.
    // wt_dot: Wt.data is bf16 dot panels (guide_tweights::dot): the backward is
    // linear_bf16, the gradient rows rounded to bf16.
    gvar* linear(gvar* x, const weight& W, const float* bias, const weight* Wt = nullptr, const void* packed = nullptr,
                 bool wt_dot = false);
    gvar* add(gvar* a, gvar* b);
    // Row r adds c row (r mod period) (period 0: rows; ldc 0: one row for all).
    gvar* add_const(gvar* x, const float* c, int64_t ldc, int64_t period = 0);
    gvar* layer_norm(gvar* x, const float* gamma, const float* beta, float eps);
    gvar* gelu(gvar* x);
    // probs_out (optional) exposes the probabilities [n_seq][n_heads][rows / n_seq]
    // rows of n_keys as a tape value: a gradient put on it flows back through this node.
    gvar* attention(gvar* q, const attn_args& args, gvar** probs_out = nullptr);
    // Probabilities in that layout ([n_seq][n_heads][rows / n_seq][n_keys]), as a tape value.
    gvar* attn_probs(gvar* q, const attn_args& args);
    // The forward is done with v: unless a backward needs its value, the
    // buffer is reused by later values and gradients (v->val becomes null,
    // and an op given v from then on fails the tape). Its gradient still flows.
    void drop(gvar* v);

    // Seeds out->grad with dout (same layout as out, ld = out->cols) and runs
    // the tape backwards. Gradients accumulate (+=) into each input's grad.
    // A node output's gradient is recycled once its node has run, so after
    // backward only input() values (and gradients the caller set) keep theirs.
    void backward(gvar* out, const float* dout);

    size_t n_nodes() const { return n_; }

private:
    gvar* new_var(int64_t rows, int64_t cols, bool requires_grad);
    gnode* push(gop op, gvar* out, gvar* in0, gvar* in1 = nullptr);
    float* grad_of(gvar* v);  // allocates (zeroed) on first use
    void release_grad(gvar* v);  // v's gradient is spent: its buffer goes back for reuse
    float* take(size_t len);     // a spent buffer of >= len floats, else the arena's
    void give(float* buf, size_t len);
    bool live(const gvar* v) { if (v && !v->val) oom_ = true; return v && v->val; }
    void backward_node(gnode& n);

    // Spent buffers, dropped values and released gradients (best fit by size;
    // new values and gradients take from here before the arena). Results never
    // depend on the reuse.
    static constexpr int kFreeSlots = 32;
    float* free_buf_[kFreeSlots] = {};
    size_t free_len_[kFreeSlots] = {};
    int    n_free_ = 0;

    arena* a_ = nullptr;
    pool*  p_ = nullptr;
    gnode** nodes_ = nullptr;
    size_t n_ = 0, cap_ = 0;
    bool   oom_ = false;
};

// Bytes a tape needs for one pass: `values` floats of activations (forward)
// doubled for gradients, plus node records. Callers add their own terms.
size_t tape_bytes(size_t max_nodes, size_t value_floats);

// dx[m, k] (+)= Σ_r dy[m, r] W[r, k]: the input gradient of y = x Wᵀ + b, for
// any storage type of W. Non-f32 weights are dequantized LINBW_TILE rows at a
// time into scratch (LINBW_TILE * W.cols floats) and fed to the f32 GEMM, so
// each element is summed in one fixed order whatever the thread count.
constexpr int64_t LINBW_TILE = 64;
void linear_backward_input(pool* p, const weight& W, const float* dy, int64_t lddy, int64_t M, float* dx,
                           int64_t lddx, bool accumulate, float* scratch);
// The same through Wt = Wᵀ in its own storage type: dx (+)= linear(Wt, dy).
// tmp holds M * Wt.rows floats, scratch linear_scratch_bytes(Wt, M) bytes
// (dot: Wt.data is linear_bf16's panels, scratch linear_bf16_scratch_bytes(M, Wt.cols)).
void linear_backward_input_t(pool* p, const weight& Wt, const float* dy, int64_t lddy, int64_t M, float* dx,
                             int64_t lddx, bool accumulate, float* tmp, void* scratch, bool dot = false);

}  // namespace multiact
