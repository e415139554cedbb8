// eval_metrics.cpp — R-precision, MM-dist, FID, diversity (docs/evaluator.md §7).
#include "eval/eval_metrics.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace multiact {

double l2_distance(const float* a, const float* b, int64_t dim) {
    double s = 0;
    for (int64_t i = 0; i < dim; i++) { const double d = (double)a[i] - (double)b[i]; s += d * d; }
    return std::sqrt(s);
}

multiact_status matching_metrics(const float* text, const float* motion, int64_t n, int64_t dim, double r_prec[3],
                           double* mm_dist, int64_t* n_used, multiact_error* err) {
    if (!text || !motion || dim <= 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "matching: null embeddings or dim %lld", (long long)dim);
    const int64_t B = 32, nb = n / B;
    if (nb == 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "matching: %lld samples, R-precision needs batches of 32", (long long)n);
    int64_t hits[3] = {0, 0, 0};
    double trace = 0;
    double d[32];
    int idx[32];
    for (int64_t b = 0; b < nb; b++) {
        for (int64_t i = 0; i < B; i++) {
            const float* t = text + (b * B + i) * dim;
            for (int64_t j = 0; j < B; j++) d[j] = l2_distance(t, motion + (b * B + j) * dim, dim);
            trace += d[i];
            for (int j = 0; j < (int)B; j++) idx[j] = j;
            std::stable_sort(idx, idx + B, [&](int x, int y) { return d[x] < d[y]; });
            for (int k = 0; k < 3; k++)
                for (int q = 0; q <= k; q++) if (idx[q] == (int)i) { hits[k]++; break; }
        }
    }
    const int64_t used = nb * B;
    for (int k = 0; k < 3; k++) r_prec[k] = (double)hits[k] / (double)used;
    *mm_dist = trace / (double)used;
    if (n_used) *n_used = used;
    return MULTIACT_OK;
}

void sym_eigen(double* A, int64_t n, double* evals, double* V) {
    if (V) for (int64_t i = 0; i < n; i++) for (int64_t j = 0; j < n; j++) V[i * n + j] = i == j ? 1.0 : 0.0;
    for (int sweep = 0; sweep < 100; sweep++) {
        double off = 0, diag = 0;
        for (int64_t i = 0; i < n; i++) {
            diag += A[i * n + i] * A[i * n + i];
            for (int64_t j = i + 1; j < n; j++) off += A[i * n + j] * A[i * n + j];
        }
        if (off <= 1e-30 * (diag + 1e-300)) break;
        for (int64_t p = 0; p < n; p++) {
            for (int64_t q = p + 1; q < n; q++) {
                const double apq = A[p * n + q];
                if (std::fabs(apq) < 1e-300) continue;
                const double theta = (A[q * n + q] - A[p * n + p]) / (2 * apq);
                const double t = (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1));
                const double c = 1 / std::sqrt(t * t + 1), s = t * c;
                for (int64_t k = 0; k < n; k++) {  // columns p, q
                    const double akp = A[k * n + p], akq = A[k * n + q];
                    A[k * n + p] = c * akp - s * akq;
                    A[k * n + q] = s * akp + c * akq;
                }
                for (int64_t k = 0; k < n; k++) {  // rows p, q
                    const double apk = A[p * n + k], aqk = A[q * n + k];
                    A[p * n + k] = c * apk - s * aqk;
                    A[q * n + k] = s * apk + c * aqk;
                }
                if (V)
                    for (int64_t k = 0; k < n; k++) {
                        const double vkp = V[k * n + p], vkq = V[k * n + q];
                        V[k * n + p] = c * vkp - s * vkq;
                        V[k * n + q] = s * vkp + c * vkq;
                    }
            }
        }
    }
    for (int64_t i = 0; i < n; i++) evals[i] = A[i * n + i];
}

static void stats(const float* x, int64_t n, int64_t d, std::vector<double>* mu, std::vector<double>* cov) {
    mu->assign((size_t)d, 0.0);
    for (int64_t i = 0; i < n; i++) for (int64_t j = 0; j < d; j++) (*mu)[(size_t)j] += x[i * d + j];
    for (auto& v : *mu) v /= (double)n;
    cov->assign((size_t)(d * d), 0.0);
    std::vector<double> c((size_t)d);
    for (int64_t i = 0; i < n; i++) {
        for (int64_t j = 0; j < d; j++) c[(size_t)j] = x[i * d + j] - (*mu)[(size_t)j];
        for (int64_t j = 0; j < d; j++)
            for (int64_t k = j; k < d; k++) (*cov)[(size_t)(j * d + k)] += c[(size_t)j] * c[(size_t)k];
    }
    for (int64_t j = 0; j < d; j++)
        for (int64_t k = j; k < d; k++) {
            const double v = (*cov)[(size_t)(j * d + k)] / (double)(n - 1);
            (*cov)[(size_t)(j * d + k)] = v;
            (*cov)[(size_t)(k * d + j)] = v;
        }
}

multiact_status fid(const float* a, int64_t na, const float* b, int64_t nb, int64_t dim, double* out, multiact_error* err) {
    if (!a || !b || dim <= 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "FID: null embeddings or dim %lld", (long long)dim);
    if (na < 2 || nb < 2) return fail(err, MULTIACT_ERR_INVALID_ARG, "FID needs at least 2 rows per set (got %lld, %lld)", (long long)na, (long long)nb);
    std::vector<double> m1, c1, m2, c2;
    stats(a, na, dim, &m1, &c1);
    stats(b, nb, dim, &m2, &c2);
    const int64_t d = dim;
    double diff = 0, tr = 0;
    for (int64_t i = 0; i < d; i++) {
        diff += (m1[(size_t)i] - m2[(size_t)i]) * (m1[(size_t)i] - m2[(size_t)i]);
        tr += c1[(size_t)(i * d + i)] + c2[(size_t)(i * d + i)];
    }
    // Tr sqrtm(Σ1 Σ2) = Σ sqrt(eig(Σ1^½ Σ2 Σ1^½)), a symmetric PSD matrix.
    std::vector<double> A = c1, V((size_t)(d * d)), ev((size_t)d), R((size_t)(d * d)), T((size_t)(d * d));
    sym_eigen(A.data(), d, ev.data(), V.data());
    for (int64_t i = 0; i < d; i++)
        for (int64_t j = 0; j < d; j++) {
            double s = 0;
            for (int64_t k = 0; k < d; k++) s += V[(size_t)(i * d + k)] * std::sqrt(std::max(ev[(size_t)k], 0.0)) * V[(size_t)(j * d + k)];
            R[(size_t)(i * d + j)] = s;
        }
    for (int64_t i = 0; i < d; i++)  // T = R Σ2
        for (int64_t j = 0; j < d; j++) {
            double s = 0;
            for (int64_t k = 0; k < d; k++) s += R[(size_t)(i * d + k)] * c2[(size_t)(k * d + j)];
            T[(size_t)(i * d + j)] = s;
        }
    for (int64_t i = 0; i < d; i++)  // A = T R
        for (int64_t j = 0; j < d; j++) {
            double s = 0;
            for (int64_t k = 0; k < d; k++) s += T[(size_t)(i * d + k)] * R[(size_t)(k * d + j)];
            A[(size_t)(i * d + j)] = s;
        }
    for (int64_t i = 0; i < d; i++)
        for (int64_t j = i + 1; j < d; j++) {
            const double s = 0.5 * (A[(size_t)(i * d + j)] + A[(size_t)(j * d + i)]);
            A[(size_t)(i * d + j)] = A[(size_t)(j * d + i)] = s;
        }
    sym_eigen(A.data(), d, ev.data(), nullptr);
    double trs = 0;
    for (int64_t i = 0; i < d; i++) trs += std::sqrt(std::max(ev[(size_t)i], 0.0));
    *out = diff + tr - 2 * trs;
    return MULTIACT_OK;
}

multiact_status diversity(const float* emb, int64_t n, int64_t dim, const int32_t* idx_a, const int32_t* idx_b, int64_t k,
                    double* out, multiact_error* err) {
    if (!emb || !idx_a || !idx_b || k <= 0 || dim <= 0)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "diversity: null input or %lld pairs", (long long)k);
    double s = 0;
    for (int64_t i = 0; i < k; i++) {
        if (idx_a[i] < 0 || idx_a[i] >= n || idx_b[i] < 0 || idx_b[i] >= n)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "diversity: pair %lld indexes row %d/%d of %lld", (long long)i, idx_a[i], idx_b[i], (long long)n);
        s += l2_distance(emb + (int64_t)idx_a[i] * dim, emb + (int64_t)idx_b[i] * dim, dim);
    }
    *out = s / (double)k;
    return MULTIACT_OK;
}

static const char* find_ci(const char* s, const char* pat) {
    const size_t m = std::strlen(pat);
    for (const char* p = s; *p; p++) {
        size_t i = 0;
        for (; i < m && p[i]; i++) {
            char c = p[i];
            if (c >= 'A' && c <= 'Z') c = (char)(c + 32);
            if (c != pat[i]) break;
        }
        if (i == m) return p;
    }
    return nullptr;
}

bool split_caption(const char* text, size_t* prefix_end, size_t* suffix_begin, const char** conj) {
    static const char* const pats[] = {" while ", " as ", " and "};
    static const char* const names[] = {"while", "as", "and"};
    for (int k = 0; k < 3; k++) {
        const char* p = find_ci(text, pats[k]);
        if (p) {
            *prefix_end = (size_t)(p - text);
            *suffix_begin = *prefix_end + std::strlen(pats[k]);
            *conj = names[k];
            return true;
        }
    }
    return false;
}

}  // namespace multiact
