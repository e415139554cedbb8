// Caption processing of the evaluator: tokenizer, lemmatizer, tagger agreement
// with hand-written spaCy-style tags (test/data/pos_captions.txt).
#include <doctest/doctest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "eval/eval_text.h"

namespace {
std::string data_path() {
    const char* d = std::getenv("MULTIACT_TEST_DATA");
    return std::string(d ? d : "test/data") + "/pos_captions.txt";
}
std::vector<std::string> split_ws(const std::string& s) {
    std::istringstream in(s);
    std::vector<std::string> v;
    std::string w;
    while (in >> w) v.push_back(w);
    return v;
}
}  // namespace

TEST_CASE("eval_text: tokenizer follows process_text (hyphens, punctuation, contractions, isalpha)") {
    const auto w = multiact::caption_words("A T-pose, counter-clockwise; he can't/won't: person's 90 degrees cannot x2");
    const std::vector<std::string> expect = {"a", "tpose", "counterclockwise", "he", "ca", "wo", "person",
                                             "degrees", "can", "not"};
    CHECK(w == expect);
    CHECK(multiact::caption_words("  ").empty());
}

TEST_CASE("eval_text: spaCy-v2 rule lemmatizer with WordNet exceptions") {
    multiact::lexicon lx;
    const struct { const char* w; multiact::upos p; const char* lemma; } cases[] = {
        {"walks", multiact::UPOS_VERB, "walk"}, {"waving", multiact::UPOS_VERB, "wave"}, {"running", multiact::UPOS_VERB, "run"},
        {"jumped", multiact::UPOS_VERB, "jump"}, {"used", multiact::UPOS_VERB, "use"}, {"ran", multiact::UPOS_VERB, "run"},
        {"sat", multiact::UPOS_VERB, "sit"}, {"stood", multiact::UPOS_VERB, "stand"}, {"tries", multiact::UPOS_VERB, "try"},
        {"feet", multiact::UPOS_NOUN, "foot"}, {"knees", multiact::UPOS_NOUN, "knee"}, {"stairs", multiact::UPOS_NOUN, "stair"},
        {"boxes", multiact::UPOS_NOUN, "box"}, {"men", multiact::UPOS_NOUN, "man"}, {"walk", multiact::UPOS_VERB, "walk"},
        {"glass", multiact::UPOS_NOUN, "glass"}, {"quickly", multiact::UPOS_ADV, "quickly"},
    };
    for (const auto& c : cases) CHECK_MESSAGE(multiact::lemmatize(lx, c.w, c.p) == c.lemma, c.w);
}

TEST_CASE("eval_text: VIP lists and POS slots of word_vectorizer.py") {
    CHECK(multiact::vip_slot("left") == multiact::SLOT_LOC_VIP);
    CHECK(multiact::vip_slot("feet") == multiact::SLOT_BODY_VIP);
    CHECK(multiact::vip_slot("basketball") == multiact::SLOT_OBJ_VIP);
    CHECK(multiact::vip_slot("climb") == multiact::SLOT_ACT_VIP);
    CHECK(multiact::vip_slot("sadly") == multiact::SLOT_DESC_VIP);
    CHECK(multiact::vip_slot("person") == -1);
    CHECK(multiact::pos_slot(multiact::UPOS_ADV) == 8);
    CHECK(multiact::pos_slot(multiact::UPOS_SCONJ) == multiact::SLOT_OTHER);
    CHECK(multiact::pos_slot(multiact::UPOS_CCONJ) == multiact::SLOT_OTHER);
    multiact::lexicon lx;
    multiact::vocabulary v;
    const char* words[] = {"sos", "eos", "unk", "a", "person", "walk", "forward", "while", "wave", "his", "hand"};
    for (int i = 0; i < 11; i++) v.index[words[i]] = i;
    v.sos = 0; v.eos = 1; v.unk = 2;
    multiact::text_input in;
    REQUIRE(multiact::caption_input(lx, v, "A person walks forward while waving his right hand.", &in, nullptr) == MULTIACT_OK);
    CHECK(in.n_tokens == 11);
    const int idx[] = {0, 3, 4, 5, 6, 7, 8, 9, 2, 10, 1};
    const int slot[] = {14, 2, 1, 12, 9, 14, 0, 2, 14, 10, 14};  // 'right' is not in this vocabulary -> unk/OTHER
    for (int i = 0; i < 11; i++) { CHECK(in.word_idx[i] == idx[i]); CHECK(in.slot[i] == slot[i]); }
    for (int i = 11; i < 22; i++) CHECK(in.word_idx[i] == 2);
    // more than 20 words: cropped to 20, sent_len 22
    std::string long_cap;
    for (int i = 0; i < 30; i++) long_cap += "a person ";
    REQUIRE(multiact::caption_input(lx, v, long_cap.c_str(), &in, nullptr) == MULTIACT_OK);
    CHECK(in.n_tokens == 22);
    CHECK(in.word_idx[21] == 1);
}

TEST_CASE("eval_text: tagger agreement with the hand-tagged HumanML3D-style captions") {
    multiact::lexicon lx;
    std::ifstream f(data_path());
    REQUIRE_MESSAGE(f.good(), "missing " << data_path());
    std::string line;
    int ok = 0, total = 0, sent_ok = 0, sents = 0, count_ok = 0;
    while (std::getline(f, line)) {
        if (line.empty() || line[0] == '#') continue;
        const size_t h = line.find('#');
        REQUIRE(h != std::string::npos);
        const auto expect = split_ws(line.substr(h + 1));
        std::vector<std::string> got;
        for (const auto& t : multiact::process_caption(lx, line.substr(0, h).c_str())) got.push_back(t.word + "/" + multiact::upos_name(t.pos));
        for (size_t i = 0; i < expect.size(); i++, total++) ok += i < got.size() && got[i] == expect[i];
        sents++;
        sent_ok += got == expect;
        count_ok += got.size() == expect.size();
    }
    const double rate = (double)ok / total;
    MESSAGE("tagger: " << ok << "/" << total << " tokens (" << rate << "), " << sent_ok << "/" << sents
                       << " captions exact, " << count_ok << " with the right token count");
    CHECK(sents >= 60);
    CHECK(count_ok == sents);  // sent_len is what the GRU length depends on
    CHECK(rate >= 0.98);       // measured 489/496 = 0.986 when the file was written
}
