// eval_metrics.h — the evaluation measures on evaluator embeddings
// (docs/evaluator.md §7, MDM utils/metrics.py + eval/eval_humanml.py) and the
// caption split of the dual MM-dist (docs/method.md §3).
#pragma once

#include "core/common.h"

namespace multiact {

// Euclidean distance of two rows of dim values, in double.
double l2_distance(const float* a, const float* b, int64_t dim);

// R-precision top-1/2/3 over consecutive batches of 32 (the last partial batch
// is dropped, as the loaders' drop_last) and the MM-dist (mean matched
// distance) over the same samples. *n_used receives the sample count.
multiact_status matching_metrics(const float* text, const float* motion, int64_t n, int64_t dim, double r_prec[3],
                           double* mm_dist, int64_t* n_used, multiact_error* err);

// Fréchet distance between the Gaussians fitted to two sets of rows (np.cov, N − 1).
multiact_status fid(const float* a, int64_t na, const float* b, int64_t nb, int64_t dim, double* out, multiact_error* err);

// Mean L2 distance of rows idx_a[i] and idx_b[i].
multiact_status diversity(const float* emb, int64_t n, int64_t dim, const int32_t* idx_a, const int32_t* idx_b, int64_t k,
                    double* out, multiact_error* err);

// Where "<prefix> while <suffix>" splits: the first " while ", else " as ",
// else " and " (ASCII case-insensitive). Returns false when none is found.
bool split_caption(const char* text, size_t* prefix_end, size_t* suffix_begin, const char** conj);

// Symmetric eigenvalues (Jacobi) of the n×n matrix A (destroyed); V (optional) gets the eigenvectors as columns.
void sym_eigen(double* A, int64_t n, double* evals, double* V);

}  // namespace multiact
