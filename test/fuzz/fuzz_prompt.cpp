// fuzz_prompt.cpp — feeds bytes as a prompt to the text paths that take
// prompts from users: the WordPiece tokenizer (both entry points, with a
// caller buffer too small and large enough), the action-detail classifier
// (src/paramgate/action_detail.*), and the evaluator's caption side (spaCy-like
// split, the tagger of src/eval/eval_tagger.cpp, lemmas, the WordVectorizer
// input, the dual split). The vocabulary is models/vocab/bert-base-uncased-vocab.txt
// (MULTIACT_FUZZ_VOCAB overrides it; a built-in list of 24 tokens when absent).
// Seeds: test/fuzz/seeds/prompt and the lines of test/data/*.txt.
#include <fstream>
#include <vector>

#include "eval/eval_metrics.h"
#include "eval/eval_text.h"
#include "fuzz_common.h"
#include "paramgate/action_detail.h"
#include "text/tokenizer.h"

namespace multiact_fuzz {
namespace prompt_target {

struct state {
    multiact::tokenizer tok;
    multiact::lexicon lex;
    multiact::vocabulary voc;
    state() {
        const char* env = std::getenv("MULTIACT_FUZZ_VOCAB");
        std::ifstream f(env ? env : "models/vocab/bert-base-uncased-vocab.txt");
        std::vector<std::string> vocab;
        for (std::string line; std::getline(f, line);) vocab.push_back(line);
        if (vocab.size() < 1000)
            vocab = {"[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", "a", "person", "walks", "forward", "and", "wave",
                     "##s", "##ing", "left", "hand", "jump", "turn", "around", "slowly", "while", ",", ".", "-", "'"};
        multiact_error err{};
        if (tok.init(vocab, &err) != MULTIACT_OK) broken("tokenizer init", err.message);
        const char* words[] = {"sos", "eos", "unk", "person", "walk", "forward", "man", "jump", "turn", "left"};
        for (int32_t i = 0; i < 10; i++) voc.index.emplace(words[i], i);
        voc.sos = 0, voc.eos = 1, voc.unk = 2;
    }
};

void tokens(const state& s, const std::string& text) {
    const multiact::tokenizer& tok = s.tok;
    std::vector<int32_t> ids, widx;
    multiact_error err{};
    const multiact_status st = tok.encode(text, true, &ids, &widx, &err);
    if (st != MULTIACT_OK) {
        expect_error(st, err, "tokenizer::encode");
    } else {
        if (ids.size() < 2 || ids.front() != tok.id_cls() || ids.back() != tok.id_sep() || widx.size() != ids.size())
            broken("tokenizer::encode", "not [CLS] ... [SEP] with one word index per id");
        int32_t last = -1;
        for (size_t i = 0; i < ids.size(); i++) {
            if (!tok.token(ids[i])) broken("tokenizer::encode", "id out of range");
            const bool inner = i > 0 && i + 1 < ids.size();
            if (inner != (widx[i] >= 0) || (inner && widx[i] < last)) broken("tokenizer::encode", "word indexes out of order");
            if (inner) last = widx[i];
        }
    }
    // The caller-buffer entry agrees with the vector one, whether the buffer is large enough or not.
    for (int32_t cap : {0, 3, 512}) {
        std::vector<int32_t> buf((size_t)cap + 1), wbuf((size_t)cap + 1);
        int32_t n = -1;
        err = multiact_error{};
        const multiact_status st2 = tok.encode(text.c_str(), buf.data(), wbuf.data(), cap, &n, &err);
        if (st2 != MULTIACT_OK) expect_error(st2, err, "tokenizer::encode (buffer)");
        if (text.find('\0') != std::string::npos) continue;
        const bool want_ok = st == MULTIACT_OK && (int64_t)ids.size() <= cap;
        if ((st2 == MULTIACT_OK) != want_ok) broken("tokenizer::encode", "the two entries disagree");
        if (st == MULTIACT_OK && n != (int32_t)ids.size()) broken("tokenizer::encode", "needed count differs");
        if (st2 == MULTIACT_OK && std::memcmp(buf.data(), ids.data(), (size_t)n * 4) != 0) broken("tokenizer::encode", "ids differ");
    }
    ids.clear();
    err = multiact_error{};
    const multiact_status st3 = tok.encode(text, false, &ids, nullptr, &err);  // no specials: empty is fine
    if (st3 != MULTIACT_OK) expect_error(st3, err, "tokenizer::encode (no specials)");
}

void action_detail(const state& s, const char* text) {
    std::vector<multiact::action_token> words, cands;
    multiact_error err{};
    multiact_status st = multiact::prompt_words(s.tok, text, &words, &err);
    if (st != MULTIACT_OK) { expect_error(st, err, "prompt_words"); return; }
    err = multiact_error{};
    st = multiact::action_tokens(s.tok, text, &cands, &err);
    if (st != MULTIACT_OK) broken("action_tokens", "failed where prompt_words succeeded");
    int32_t last = multiact::TOKEN_NONE;
    for (const auto& c : cands) {
        if (c.cls < multiact::TOKEN_DIRECTION || c.cls > multiact::TOKEN_BODY || c.cls < last || c.index < 1)
            broken("action_tokens", "class or order out of range");
        last = c.cls;
        if (!multiact::token_class_name(c.cls)) broken("token_class_name");
    }
    if (cands.size() > words.size()) broken("action_tokens", "more candidates than words");
    if (!cands.empty()) {
        const int32_t k = multiact::action_detail_pick(0x9e3779b97f4a7c15ull ^ words.size(), (int32_t)cands.size());
        if (k < 0 || k >= (int32_t)cands.size()) broken("action_detail_pick", "out of range");
    }
}

void caption(const state& s, const char* text) {
    for (const std::string& w : multiact::caption_words(text))
        if (w.empty()) broken("caption_words", "an empty word");
    for (const multiact::tagged_word& t : multiact::process_caption(s.lex, text)) {
        if (t.pos >= multiact::UPOS_COUNT) broken("process_caption", "tag out of range");
        (void)multiact::lemmatize(s.lex, t.text, t.pos);
        (void)multiact::pos_slot(t.pos);
        (void)multiact::vip_slot(t.word);
    }
    multiact::text_input in;
    multiact_error err{};
    const multiact_status st = multiact::caption_input(s.lex, s.voc, text, &in, &err);
    if (st != MULTIACT_OK) {
        expect_error(st, err, "caption_input");
    } else {
        if (in.n_tokens < 3 || in.n_tokens > 22) broken("caption_input", "token count out of 3..22");
        for (int32_t i = 0; i < in.n_tokens; i++)
            if (in.word_idx[i] < 0 || in.word_idx[i] >= 10 || in.slot[i] < 0 || in.slot[i] >= multiact::SLOT_COUNT)
                broken("caption_input", "index or slot out of range");
    }
    size_t pe = 0, sb = 0;
    const char* conj = nullptr;
    if (multiact::split_caption(text, &pe, &sb, &conj) && (pe > sb || sb > std::strlen(text) || !conj))
        broken("split_caption", "split outside the text");
}

}  // namespace prompt_target

int prompt(const uint8_t* data, size_t size) {
    static const prompt_target::state s;
    const std::string text(reinterpret_cast<const char*>(data), size);  // may hold NULs; c_str() ends at the first
    prompt_target::tokens(s, text);
    prompt_target::action_detail(s, text.c_str());
    prompt_target::caption(s, text.c_str());
    return 0;
}

}  // namespace multiact_fuzz

#ifndef MULTIACT_FUZZ_NO_MAIN
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) { return multiact_fuzz::prompt(data, size); }
#endif
