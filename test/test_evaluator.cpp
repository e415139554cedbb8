// T2M evaluator vs PyTorch (test/ref/gen_evaluator.py, t2m_ref.py) on the
// full-size layout twin converted by weights_converter/convert.py t2m.
#include <doctest/doctest.h>

#include <fstream>
#include <string>
#include <vector>

#include "eval/evaluator.h"
#include "test_util.h"

using multiact_test::fixture;
using multiact_test::must_load_npy;

namespace {

const multiact_model_params kLoadParams = {1, 1, MULTIACT_COMPUTE_STORAGE};  // use_mmap, verify_checksum, compute

struct ev_guard {
    multiact_evaluator* ev = nullptr;
    ev_guard() {
        multiact_error err{};
        ev = multiact_evaluator_load(fixture("evaluator/eval_full.mact").c_str(), &kLoadParams, &err);
        if (!ev) FAIL("cannot load evaluator fixture: " << err.message);
    }
    ~ev_guard() { multiact_evaluator_free(ev); }
};

std::vector<std::string> lines(const std::string& path) {
    std::vector<std::string> out;
    std::ifstream f(path);
    if (!f) FAIL("missing fixture " << path);
    std::string l;
    while (std::getline(f, l)) if (!l.empty()) out.push_back(l);
    return out;
}

}  // namespace

TEST_CASE("evaluator: motion embeddings match PyTorch (lengths 4..196, padding, stats)") {
    ev_guard g;
    const auto feats = must_load_npy(fixture("evaluator/mot_feats.npy"));
    const auto frames = must_load_npy(fixture("evaluator/mot_frames.npy")).i64();
    const auto ref = must_load_npy(fixture("evaluator/mot_emb.npy"));
    const int D = multiact_evaluator_embed_dim(g.ev);
    REQUIRE(D == 512);
    REQUIRE(ref.shape[1] == D);
    const auto x = feats.f32();
    const auto r = ref.f32();
    double worst = 0;
    for (size_t i = 0; i < frames.size(); i++) {
        std::vector<float> emb(D);
        multiact_error err{};
        REQUIRE_MESSAGE(multiact_eval_motion_embedding(g.ev, x.data() + i * 196 * 263, (int32_t)frames[i], emb.data(), &err) == MULTIACT_OK, err.message);
        const double e = multiact_test::max_abs_diff(emb.data(), r.data() + i * D, D);
        MESSAGE("motion " << i << " (" << frames[i] << " frames): max abs err " << e << ", |ref| " << multiact_test::max_abs(r.data() + i * D, D));
        worst = std::max(worst, e);
    }
    CHECK(worst <= 1e-4);
    // batched == one at a time
    std::vector<float> b(2 * D), one(D);
    REQUIRE(multiact_eval_motion_embeddings(g.ev, x.data(), 2, (int32_t)frames[0], b.data(), nullptr) == MULTIACT_OK);
    REQUIRE(multiact_eval_motion_embedding(g.ev, x.data() + 196 * 263, (int32_t)frames[0], one.data(), nullptr) == MULTIACT_OK);
    CHECK(multiact_test::max_abs_diff(b.data() + D, one.data(), D) == 0.0);
}

TEST_CASE("evaluator: text embeddings from word rows and slots match PyTorch") {
    ev_guard g;
    const auto idx = must_load_npy(fixture("evaluator/txt_idx.npy")).i64();
    const auto slot = must_load_npy(fixture("evaluator/txt_slot.npy")).i64();
    const auto len = must_load_npy(fixture("evaluator/txt_len.npy")).i64();
    const auto ref = must_load_npy(fixture("evaluator/txt_emb.npy"));
    const auto r = ref.f32();
    const int D = multiact_evaluator_embed_dim(g.ev);
    multiact::evaluator* ev = multiact::evaluator_of(g.ev);
    double worst = 0;
    for (size_t i = 0; i < len.size(); i++) {
        multiact::text_input in;
        in.n_tokens = (int32_t)len[i];
        for (int k = 0; k < 22; k++) { in.word_idx[k] = (int32_t)idx[i * 22 + k]; in.slot[k] = (int32_t)slot[i * 22 + k]; }
        std::vector<float> emb(D);
        multiact_error err{};
        REQUIRE_MESSAGE(multiact::text_embedding(ev, in, emb.data(), &err) == MULTIACT_OK, err.message);
        worst = std::max(worst, multiact_test::max_abs_diff(emb.data(), r.data() + i * D, D));
    }
    MESSAGE("text embeddings: max abs err " << worst);
    CHECK(worst <= 1e-4);
}

TEST_CASE("evaluator: captions through the tagger match PyTorch on hand-tagged tokens") {
    ev_guard g;
    const auto caps = lines(fixture("evaluator/captions.txt"));
    const auto ref = must_load_npy(fixture("evaluator/cap_emb.npy"));
    const auto r = ref.f32();
    const int D = multiact_evaluator_embed_dim(g.ev);
    REQUIRE(caps.size() == (size_t)ref.shape[0]);
    for (size_t i = 0; i < caps.size(); i++) {
        std::vector<float> emb(D);
        multiact_error err{};
        REQUIRE_MESSAGE(multiact_eval_text_embedding(g.ev, caps[i].c_str(), emb.data(), &err) == MULTIACT_OK, err.message);
        const double e = multiact_test::max_abs_diff(emb.data(), r.data() + i * D, D);
        char toks[512];
        multiact_eval_caption_tokens(g.ev, caps[i].c_str(), toks, sizeof toks, nullptr);
        MESSAGE(caps[i] << " -> " << toks << ": max abs err " << e);
        CHECK(e <= 1e-4);
    }
}

TEST_CASE("evaluator: dual MM-dist split at while / as / and, single part otherwise") {
    ev_guard g;
    const auto prompts = lines(fixture("evaluator/dev_prompts.txt"));
    const auto feats = must_load_npy(fixture("evaluator/dev_feats.npy"));
    const auto ref = must_load_npy(fixture("evaluator/dev_ref.npy"));
    const int n = (int)prompts.size();
    REQUIRE(ref.shape[1] == n);
    const auto x = feats.f32();
    const auto rr = ref.f32();
    const int T = (int)feats.shape[1];
    std::vector<const char*> p;
    for (auto& s : prompts) p.push_back(s.c_str());
    std::vector<multiact_deviation> out(n);
    multiact_error err{};
    REQUIRE_MESSAGE(multiact_eval_deviation(g.ev, p.data(), x.data(), n, T, out.data(), &err) == MULTIACT_OK, err.message);
    const char* conj[] = {"while", "as", "and", ""};
    for (int i = 0; i < n; i++) {
        MESSAGE(prompts[i] << ": dual " << out[i].dual << " (ref " << rr[i] << "), parts " << out[i].n_parts);
        CHECK(out[i].n_parts == (int)rr[3 * n + i]);
        CHECK(std::string(out[i].split) == conj[i]);
        CHECK(std::fabs(out[i].dual - rr[i]) <= 1e-4 * std::fabs(rr[i]));
        CHECK(std::fabs(out[i].prefix - rr[n + i]) <= 1e-4 * std::fabs(rr[n + i]));
        CHECK(std::fabs(out[i].suffix - rr[2 * n + i]) <= 1e-4 * std::fabs(rr[2 * n + i]) + 1e-6);
    }
    CHECK(out[0].prefix_end == 22);
    CHECK(out[0].suffix_begin == 29);
}

TEST_CASE("evaluator: R-precision, MM-dist, FID and diversity match numpy (utils/metrics.py)") {
    const auto t = must_load_npy(fixture("evaluator/met_text.npy"));
    const auto m = must_load_npy(fixture("evaluator/met_motion.npy"));
    const auto ref = must_load_npy(fixture("evaluator/met_ref.npy")).f32();
    const auto tv = t.f32(), mv = m.f32();
    float r[3], mm;
    REQUIRE(multiact_eval_matching(tv.data(), mv.data(), (int32_t)t.shape[0], (int32_t)t.shape[1], r, &mm, nullptr) == MULTIACT_OK);
    for (int k = 0; k < 3; k++) CHECK(std::fabs(r[k] - ref[k]) <= 1e-4 * ref[k]);
    CHECK(std::fabs(mm - ref[3]) <= 1e-4 * ref[3]);
    MESSAGE("R@1..3 " << r[0] << " " << r[1] << " " << r[2] << ", MM-dist " << mm << " (ref " << ref[3] << ")");
    const auto fa = must_load_npy(fixture("evaluator/fid_a.npy"));
    const auto fb = must_load_npy(fixture("evaluator/fid_b.npy"));
    const auto fr = must_load_npy(fixture("evaluator/fid_ref.npy"));
    const auto fav = fa.f32(), fbv = fb.f32();
    double f1, f2;
    REQUIRE(multiact_eval_fid(fav.data(), (int32_t)fa.shape[0], fbv.data(), (int32_t)fb.shape[0], (int32_t)fa.shape[1], &f1, nullptr) == MULTIACT_OK);
    REQUIRE(multiact_eval_fid(fav.data(), (int32_t)fa.shape[0], fav.data(), 150, (int32_t)fa.shape[1], &f2, nullptr) == MULTIACT_OK);
    const auto frf = fr.f32();
    MESSAGE("FID " << f1 << " (ref " << frf[0] << "), " << f2 << " (ref " << frf[1] << ")");
    CHECK(std::fabs(f1 - frf[0]) <= 1e-4 * std::fabs(frf[0]));
    CHECK(std::fabs(f2 - frf[1]) <= 1e-4 * std::fabs(frf[1]));
    const auto da = must_load_npy(fixture("evaluator/div_a.npy")).i64();
    const auto db = must_load_npy(fixture("evaluator/div_b.npy")).i64();
    const auto dr = must_load_npy(fixture("evaluator/div_ref.npy")).f32();
    std::vector<int32_t> ia(da.begin(), da.end()), ib(db.begin(), db.end());
    float dv;
    REQUIRE(multiact_eval_diversity(mv.data(), (int32_t)m.shape[0], (int32_t)m.shape[1], ia.data(), ib.data(), (int32_t)ia.size(), 0, &dv, nullptr) == MULTIACT_OK);
    CHECK(std::fabs(dv - dr[0]) <= 1e-4 * dr[0]);
    // fewer than 32 samples: no R-precision batch
    multiact_error err{};
    CHECK(multiact_eval_matching(tv.data(), mv.data(), 31, 32, r, &mm, &err) == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("evaluator: clear errors for bad captions, motion lengths and containers") {
    ev_guard g;
    const int D = multiact_evaluator_embed_dim(g.ev);
    std::vector<float> emb(D), feats(200 * 263, 0.5f);
    multiact_error err{};
    CHECK(multiact_eval_text_embedding(g.ev, "", emb.data(), &err) == MULTIACT_ERR_TEXT);
    CHECK(std::string(err.message).find("no word") != std::string::npos);
    CHECK(multiact_eval_text_embedding(g.ev, "... 123 !!", emb.data(), &err) == MULTIACT_ERR_TEXT);
    CHECK(multiact_eval_text_embedding(g.ev, "zebras photosynthesize", emb.data(), &err) == MULTIACT_ERR_TEXT);
    CHECK(std::string(err.message).find("vocabulary") != std::string::npos);
    CHECK(multiact_eval_motion_embedding(g.ev, feats.data(), 3, emb.data(), &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("3 frames") != std::string::npos);
    CHECK(multiact_eval_motion_embedding(g.ev, feats.data(), 197, emb.data(), &err) == MULTIACT_ERR_INVALID_ARG);
    feats[5] = NAN;
    CHECK(multiact_eval_motion_embedding(g.ev, feats.data(), 20, emb.data(), &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_evaluator_load(fixture("evaluator/wrong.mact").c_str(), &kLoadParams, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message).find("t2m_evaluator") != std::string::npos);
    CHECK(multiact_evaluator_load(fixture("evaluator/missing.mact").c_str(), &kLoadParams, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_IO);
}
