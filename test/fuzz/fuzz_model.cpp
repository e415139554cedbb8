// fuzz_model.cpp — feeds bytes as a model file to multiact_model_load (the
// .mact reader, then the tokenizer, DistilBERT and MDM loaders that check every
// tensor table and hyperparameter). A file that loads is then used: info,
// tokenizing, a session and one text encoding, so that sizes taken from a
// mutated file are exercised too. Seeds: generated twins (make_seeds) and
// the small fixtures.
#include "fuzz_common.h"

namespace multiact_fuzz {
namespace model_target {

void use(multiact_model* m) {
    multiact_model_info info{};
    if (multiact_model_get_info(m, &info) != MULTIACT_OK) broken("multiact_model_get_info");
    if (!std::memchr(info.architecture, 0, sizeof info.architecture)) broken("model info", "architecture unterminated");
    int32_t ids[32], words[32], n = 0;
    multiact_error err{};
    multiact_status st = multiact_tokenize(m, "a person walks forward", ids, words, 32, &n, &err);
    if (st == MULTIACT_OK) {
        for (int32_t i = 0; i < n; i++)
            if (ids[i] < 0 || ids[i] >= info.vocab_size || !multiact_token_text(m, ids[i])) broken("multiact_tokenize", "id out of range");
    } else {
        expect_error(st, err, "multiact_tokenize");
    }
    multiact_session_params sp = multiact_session_default_params();
    sp.max_frames = 8;
    sp.max_tokens = 8;
    sp.max_guided_layer = -1;
    err = multiact_error{};
    multiact_session* s = multiact_session_create(m, &sp, &err);
    if (!s) {
        expect_error(err.status, err, "multiact_session_create");
        return;
    }
    // Only when the encoder is small: a mutated width must not make one run take seconds.
    if ((int64_t)info.text_dim * info.text_ff * info.text_layers <= (1 << 16)) {
        float hidden[8 * 64];
        int32_t nt = 0;
        if (info.text_dim <= 64) {
            err = multiact_error{};
            st = multiact_encode_text(s, "walk", hidden, 8, &nt, &err);
            if (st != MULTIACT_OK) expect_error(st, err, "multiact_encode_text");
        }
    }
    multiact_session_free(s);
}

}  // namespace model_target

int model(const uint8_t* data, size_t size) {
    return load_and_use(data, size, "multiact_model_load", multiact_model_load, model_target::use, multiact_model_free);
}

}  // namespace multiact_fuzz

#ifndef MULTIACT_FUZZ_NO_MAIN
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) { return multiact_fuzz::model(data, size); }
#endif
