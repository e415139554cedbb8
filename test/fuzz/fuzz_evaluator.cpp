// fuzz_evaluator.cpp — feeds bytes as an evaluator file to
// multiact_evaluator_load (the .mact reader, then the T2M loader: sizes, the
// three encoders' tensor tables, GloVe words and vectors, statistics). A file
// that loads embeds a caption and a short motion and scores one deviation, so
// that sizes taken from a mutated file are exercised too. Seeds: the generated
// twin (make_seeds) and the small fixtures.
#include <vector>

#include "fuzz_common.h"

namespace multiact_fuzz {
namespace evaluator_target {

void use(multiact_evaluator* ev) {
    const int32_t dim = multiact_evaluator_embed_dim(ev);
    if (dim < 1 || dim > MULTIACT_EMBED_DIM) broken("multiact_evaluator_embed_dim", "out of 1..512");
    float emb[MULTIACT_EMBED_DIM];
    multiact_error err{};
    multiact_status st = multiact_eval_text_embedding(ev, "a person walks forward", emb, &err);
    if (st != MULTIACT_OK) expect_error(st, err, "multiact_eval_text_embedding");
    char tokens[256];
    err = multiact_error{};
    st = multiact_eval_caption_tokens(ev, "A man kicks, then turns around.", tokens, sizeof tokens, &err);
    if (st != MULTIACT_OK) expect_error(st, err, "multiact_eval_caption_tokens");
    else if (!std::memchr(tokens, 0, sizeof tokens)) broken("multiact_eval_caption_tokens", "unterminated");
    const int32_t T = 8;
    std::vector<float> feats((size_t)T * MULTIACT_N_FEATURES);
    for (size_t i = 0; i < feats.size(); i++) feats[i] = (float)((int)(i % 7) - 3) * 0.1f;
    err = multiact_error{};
    st = multiact_eval_motion_embedding(ev, feats.data(), T, emb, &err);
    if (st != MULTIACT_OK) expect_error(st, err, "multiact_eval_motion_embedding");
    const char* prompts[1] = {"a person walks forward while waving"};
    multiact_deviation d{};
    err = multiact_error{};
    st = multiact_eval_deviation(ev, prompts, feats.data(), 1, T, &d, &err);
    if (st != MULTIACT_OK) expect_error(st, err, "multiact_eval_deviation");
    else if (d.n_parts != 1 && d.n_parts != 2) broken("multiact_eval_deviation", "n_parts not 1 or 2");
}

}  // namespace evaluator_target

int evaluator(const uint8_t* data, size_t size) {
    return load_and_use(data, size, "multiact_evaluator_load", multiact_evaluator_load, evaluator_target::use, multiact_evaluator_free);
}

}  // namespace multiact_fuzz

#ifndef MULTIACT_FUZZ_NO_MAIN
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) { return multiact_fuzz::evaluator(data, size); }
#endif
