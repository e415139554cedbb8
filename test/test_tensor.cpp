// test_tensor.cpp — strided views, copies, concat and reductions on iota data,
// checked against index formulas derived by hand.
#include <doctest/doctest.h>

#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "core/tensor.h"

namespace {
std::vector<float> iota(size_t n) {
    std::vector<float> v(n);
    std::iota(v.begin(), v.end(), 0.0f);
    return v;
}
}  // namespace

TEST_CASE("tensor: make, strides, contiguity, ptr") {
    auto buf = iota(24);
    multiact::tensor t = multiact::tensor_of(buf.data(), {2, 3, 4});
    REQUIRE(t.ndim == 3);
    CHECK(t.stride[0] == 12);
    CHECK(t.stride[1] == 4);
    CHECK(t.stride[2] == 1);
    CHECK(t.numel() == 24);
    CHECK(t.is_contiguous());
    CHECK(*t.ptr(1, 2, 3) == 23.0f);
    CHECK(*t.ptr(1, 0, 2) == 14.0f);
    multiact::tensor s = multiact::tensor_of(buf.data(), {});
    CHECK(s.ndim == 0);
    CHECK(s.numel() == 1);
    CHECK(multiact::tensor_of(buf.data(), {1, 2, 3, 4, 5}).ndim == -1);
    CHECK(multiact::tensor_of(buf.data(), {2, -3}).ndim == -1);
    multiact_error err{};
    multiact::tensor bad;
    const int64_t shp[2] = {4, -1};
    CHECK(multiact::tensor_make(buf.data(), 2, shp, &bad, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("dim 1") != std::string::npos);
}

TEST_CASE("tensor: slice, select, permute, transpose") {
    auto buf = iota(24);
    multiact::tensor t = multiact::tensor_of(buf.data(), {2, 3, 4});
    multiact_error err{};
    multiact::tensor v;
    // t[:, 1:3, ::2]
    REQUIRE(multiact::tensor_slice(t, 1, 1, 3, 1, &v, &err) == MULTIACT_OK);
    REQUIRE(multiact::tensor_slice(v, -1, 0, 4, 2, &v, &err) == MULTIACT_OK);
    CHECK(v.shape[0] == 2);
    CHECK(v.shape[1] == 2);
    CHECK(v.shape[2] == 2);
    CHECK_FALSE(v.is_contiguous());
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++)
            for (int k = 0; k < 2; k++) CHECK(*v.ptr(i, j, k) == (float)(i * 12 + (j + 1) * 4 + 2 * k));
    // t[1, :, 3]
    multiact::tensor s;
    REQUIRE(multiact::tensor_select(t, 0, 1, &s, &err) == MULTIACT_OK);
    REQUIRE(multiact::tensor_select(s, 1, 3, &s, &err) == MULTIACT_OK);
    CHECK(s.ndim == 1);
    for (int j = 0; j < 3; j++) CHECK(*s.ptr(j) == (float)(12 + 4 * j + 3));
    // permute (2, 0, 1): p[l][i][j] = t[i][j][l]
    const int perm[3] = {2, 0, 1};
    multiact::tensor p;
    REQUIRE(multiact::tensor_permute(t, perm, &p, &err) == MULTIACT_OK);
    CHECK(p.shape[0] == 4);
    CHECK(p.shape[1] == 2);
    CHECK(p.shape[2] == 3);
    for (int l = 0; l < 4; l++)
        for (int i = 0; i < 2; i++)
            for (int j = 0; j < 3; j++) CHECK(*p.ptr(l, i, j) == (float)(i * 12 + j * 4 + l));
    multiact::tensor tr;
    REQUIRE(multiact::tensor_transpose(t, 0, -1, &tr, &err) == MULTIACT_OK);
    CHECK(*tr.ptr(3, 2, 1) == 23.0f);
    CHECK(*tr.ptr(1, 0, 0) == 1.0f);
    // errors name the problem
    CHECK(multiact::tensor_slice(t, 1, 2, 4, 1, &v, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("size 3") != std::string::npos);
    CHECK(multiact::tensor_slice(t, 3, 0, 1, 1, &v, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact::tensor_slice(t, 0, 0, 1, 0, &v, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact::tensor_select(t, 2, 4, &s, &err) == MULTIACT_ERR_INVALID_ARG);
    const int dup[3] = {0, 0, 1};
    CHECK(multiact::tensor_permute(t, dup, &p, &err) == MULTIACT_ERR_INVALID_ARG);
    multiact::tensor h = t;
    h.typ = multiact::TYPE_F16;
    CHECK(multiact::tensor_select(h, 0, 0, &s, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("f16") != std::string::npos);
}

TEST_CASE("tensor: reshape needs contiguity and infers one -1") {
    auto buf = iota(24);
    multiact::tensor t = multiact::tensor_of(buf.data(), {2, 3, 4});
    multiact_error err{};
    multiact::tensor r;
    const int64_t s1[2] = {6, -1};
    REQUIRE(multiact::tensor_reshape(t, 2, s1, &r, &err) == MULTIACT_OK);
    CHECK(r.shape[1] == 4);
    CHECK(*r.ptr(5, 3) == 23.0f);
    const int64_t s2[4] = {1, 4, 1, 6};
    REQUIRE(multiact::tensor_reshape(t, 4, s2, &r, &err) == MULTIACT_OK);
    CHECK(*r.ptr(0, 2, 0, 1) == 13.0f);
    const int64_t s3[2] = {5, 5};
    CHECK(multiact::tensor_reshape(t, 2, s3, &r, &err) == MULTIACT_ERR_INVALID_ARG);
    const int64_t s4[2] = {-1, -1};
    CHECK(multiact::tensor_reshape(t, 2, s4, &r, &err) == MULTIACT_ERR_INVALID_ARG);
    multiact::tensor tr;
    REQUIRE(multiact::tensor_transpose(t, 1, 2, &tr, &err) == MULTIACT_OK);
    CHECK(multiact::tensor_reshape(tr, 2, s1, &r, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("contiguous") != std::string::npos);
    // a size-1 dim's stride does not matter for contiguity
    multiact::tensor one;
    REQUIRE(multiact::tensor_slice(t, 0, 1, 2, 1, &one, &err) == MULTIACT_OK);
    CHECK(one.is_contiguous());
}

TEST_CASE("tensor: copy / contiguous of a strided view, concat along each dim") {
    auto buf = iota(24);
    multiact::tensor t = multiact::tensor_of(buf.data(), {2, 3, 4});
    multiact_error err{};
    const int perm[3] = {2, 0, 1};
    multiact::tensor p, c;
    REQUIRE(multiact::tensor_permute(t, perm, &p, &err) == MULTIACT_OK);
    std::vector<float> out(24, -1.0f);
    CHECK(multiact::tensor_contiguous(p, out.data(), 23, &c, &err) == MULTIACT_ERR_OUT_OF_MEMORY);
    REQUIRE(multiact::tensor_contiguous(p, out.data(), 24, &c, &err) == MULTIACT_OK);
    CHECK(c.is_contiguous());
    for (int l = 0; l < 4; l++)
        for (int i = 0; i < 2; i++)
            for (int j = 0; j < 3; j++) CHECK(out[(l * 2 + i) * 3 + j] == (float)(i * 12 + j * 4 + l));
    // concat [2,3,4] ++ [2,1,4] along dim 1, and along the last dim
    auto b2 = iota(8);
    for (auto& x : b2) x += 100.0f;
    multiact::tensor u = multiact::tensor_of(b2.data(), {2, 1, 4});
    std::vector<float> cat(32, -1.0f);
    multiact::tensor dst = multiact::tensor_of(cat.data(), {2, 4, 4});
    const multiact::tensor parts[2] = {t, u};
    REQUIRE(multiact::tensor_concat(parts, 2, 1, dst, &err) == MULTIACT_OK);
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 4; j++)
            for (int k = 0; k < 4; k++)
                CHECK(*dst.ptr(i, j, k) == (j < 3 ? (float)(i * 12 + j * 4 + k) : 100.0f + i * 4 + k));
    multiact::tensor u2 = multiact::tensor_of(b2.data(), {2, 3, 1});  // 6 of the 8 values
    std::vector<float> cat2(30, -1.0f);
    multiact::tensor dst2 = multiact::tensor_of(cat2.data(), {2, 3, 5});
    const multiact::tensor parts2[2] = {u2, t};
    REQUIRE(multiact::tensor_concat(parts2, 2, -1, dst2, &err) == MULTIACT_OK);
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 3; j++) {
            CHECK(*dst2.ptr(i, j, 0) == 100.0f + i * 3 + j);
            for (int k = 0; k < 4; k++) CHECK(*dst2.ptr(i, j, k + 1) == (float)(i * 12 + j * 4 + k));
        }
    // mismatches are reported
    CHECK(multiact::tensor_concat(parts, 2, 0, dst, &err) == MULTIACT_ERR_INVALID_ARG);
    multiact::tensor small = multiact::tensor_of(cat.data(), {2, 3, 4});
    CHECK(multiact::tensor_concat(parts, 2, 1, small, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("sum to 4") != std::string::npos);
    // copy into a strided destination (odd columns of a [3, 8] buffer)
    std::vector<float> wide(24, 0.0f);
    multiact::tensor w = multiact::tensor_of(wide.data(), {3, 8}), odd;
    REQUIRE(multiact::tensor_slice(w, 1, 1, 8, 2, &odd, &err) == MULTIACT_OK);
    multiact::tensor t0;
    REQUIRE(multiact::tensor_select(t, 0, 1, &t0, &err) == MULTIACT_OK);
    REQUIRE(multiact::tensor_copy(t0, odd, &err) == MULTIACT_OK);
    for (int j = 0; j < 3; j++)
        for (int k = 0; k < 8; k++) CHECK(wide[j * 8 + k] == (k % 2 ? (float)(12 + j * 4 + k / 2) : 0.0f));
    CHECK(multiact::tensor_copy(t, odd, &err) == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("tensor: sum / mean / max over the last dim, strided input, keepdim output") {
    auto buf = iota(24);
    for (size_t i = 0; i < buf.size(); i++) buf[i] = (float)((i * 7) % 11) - 5.0f;  // mixed signs
    multiact::tensor t = multiact::tensor_of(buf.data(), {2, 3, 4});
    multiact_error err{};
    std::vector<float> s(6), m(6), x(6);
    multiact::tensor ds = multiact::tensor_of(s.data(), {2, 3}), dm = multiact::tensor_of(m.data(), {2, 3, 1});
    multiact::tensor dx = multiact::tensor_of(x.data(), {2, 3});
    REQUIRE(multiact::tensor_sum_last(t, ds, &err) == MULTIACT_OK);
    REQUIRE(multiact::tensor_mean_last(t, dm, &err) == MULTIACT_OK);
    REQUIRE(multiact::tensor_max_last(t, dx, &err) == MULTIACT_OK);
    for (int r = 0; r < 6; r++) {
        float es = 0, ex = -1e30f;
        for (int k = 0; k < 4; k++) {
            es += buf[r * 4 + k];
            ex = std::fmax(ex, buf[r * 4 + k]);
        }
        CHECK(s[r] == es);
        CHECK(m[r] == es / 4);
        CHECK(x[r] == ex);
    }
    // over dim 1 via a transposed view: [2, 4, 3] -> [2, 4]
    multiact::tensor tr;
    REQUIRE(multiact::tensor_transpose(t, 1, 2, &tr, &err) == MULTIACT_OK);
    std::vector<float> s2(8);
    multiact::tensor d2 = multiact::tensor_of(s2.data(), {2, 4});
    REQUIRE(multiact::tensor_sum_last(tr, d2, &err) == MULTIACT_OK);
    for (int i = 0; i < 2; i++)
        for (int k = 0; k < 4; k++)
            CHECK(s2[i * 4 + k] == buf[i * 12 + k] + buf[i * 12 + 4 + k] + buf[i * 12 + 8 + k]);
    // 1-D input reduces to a scalar
    float one = 0;
    multiact::tensor row = multiact::tensor_of(buf.data(), {24}), sc = multiact::tensor_of(&one, {});
    REQUIRE(multiact::tensor_max_last(row, sc, &err) == MULTIACT_OK);
    CHECK(one == 5.0f);
    CHECK(multiact::tensor_sum_last(t, dx, &err) == MULTIACT_OK);
    multiact::tensor wrong = multiact::tensor_of(s.data(), {3, 2});
    CHECK(multiact::tensor_sum_last(t, wrong, &err) == MULTIACT_ERR_INVALID_ARG);
    multiact::tensor empty = multiact::tensor_of(buf.data(), {2, 0});
    multiact::tensor d0 = multiact::tensor_of(s.data(), {2});
    CHECK(multiact::tensor_mean_last(empty, d0, &err) == MULTIACT_ERR_INVALID_ARG);
    REQUIRE(multiact::tensor_max_last(empty, d0, &err) == MULTIACT_OK);
    CHECK(std::isinf(s[0]));
    CHECK(s[0] < 0);
}
