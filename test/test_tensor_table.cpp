// test_tensor_table.cpp — the loaders' table routine on a real container
// (the small f16 DistilBERT twin): binding, and a message naming the tensor
// or key for each kind of mismatch.
#include <doctest/doctest.h>

#include <string>

#include "io/tensor_table.h"
#include "test_util.h"

using namespace multiact;

TEST_CASE("tensor table: binds tensors and metadata, names what does not match") {
    mact_file f;
    multiact_error err{};
    REQUIRE(f.open(multiact_test::fixture("bert/small_f16.mact").c_str(), true, true, &err) == MULTIACT_OK);
    const mact_tensor* emb = f.find("bert.embeddings.word_embeddings.weight");
    const mact_tensor* ln = f.find("bert.embeddings.LayerNorm.weight");
    REQUIRE(emb);
    REQUIRE(ln);
    REQUIRE(emb->typ == TYPE_F16);
    REQUIRE(ln->typ == TYPE_F32);
    const int64_t V = emb->shape[0], D = emb->shape[1];

    int32_t dim = 0;
    int64_t vocab = 0;
    const meta_entry meta[] = {{"dim", 1, 1u << 20, &dim, nullptr}, {"vocab_size", 1, 1u << 20, nullptr, &vocab}};
    REQUIRE(load_meta(f, "bert.", meta, &err) == MULTIACT_OK);
    CHECK(dim == D);
    CHECK(vocab == V);

    weight w;
    const float* g = nullptr;
    const tensor_entry good[] = {tensor_weight("embeddings.word_embeddings.weight", V, D, &w),
                                 tensor_f32("embeddings.LayerNorm.weight", {D}, &g)};
    REQUIRE(load_tensors(f, "bert.", good, &err) == MULTIACT_OK);
    CHECK(w.typ == TYPE_F16);
    CHECK(w.rows == V);
    CHECK(w.cols == D);
    CHECK(w.data == emb->data);
    CHECK(g == static_cast<const float*>(ln->data));

    struct bad { tensor_entry e; multiact_status st; const char* needles[2]; };
    const bad cases[] = {
        {tensor_f32("embeddings.word_embeddings.weight", {V, D}, &g), MULTIACT_ERR_MODEL,
         {"'bert.embeddings.word_embeddings.weight'", "stored as f16"}},
        {tensor_f32("embeddings.LayerNorm.weight", {D + 1}, &g), MULTIACT_ERR_MODEL,
         {"'bert.embeddings.LayerNorm.weight'", "shape"}},
        {tensor_weight("embeddings.LayerNorm.weight", 1, D, &w), MULTIACT_ERR_MODEL, {"LayerNorm.weight", "shape"}},
        {tensor_f32("embeddings.nope", {D}, &g), MULTIACT_ERR_MODEL, {"missing tensor", "'bert.embeddings.nope'"}},
        {tensor_f32("embeddings.LayerNorm.weight", {1, 1, 1, 1, D}, &g), MULTIACT_ERR_MODEL, {"LayerNorm.weight", "dimensions"}},
        {tensor_f32("embeddings.LayerNorm.weight", {D}, nullptr), MULTIACT_ERR_INVALID_ARG, {"LayerNorm.weight", "malformed"}},
    };
    for (const bad& c : cases) {
        CAPTURE(c.needles[1]);
        err = multiact_error{};
        CHECK(load_tensors(f, "bert.", &c.e, 1, &err) == c.st);
        const std::string msg = err.message;
        INFO(msg);
        CHECK(msg.find(c.needles[0]) != std::string::npos);
        CHECK(msg.find(c.needles[1]) != std::string::npos);
    }

    const meta_entry narrow[] = {{"dim", 1, 4, &dim, nullptr}};
    CHECK(load_meta(f, "bert.", narrow, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message).find("'bert.dim' = " + std::to_string(D) + " outside 1..4") != std::string::npos);
    const meta_entry absent[] = {{"no_such_key", 1, 4, &dim, nullptr}};
    CHECK(load_meta(f, "bert.", absent, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message).find("bert.no_such_key") != std::string::npos);
}
