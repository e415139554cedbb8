// test_tokenizer.cpp — WordPiece tokenizer against BertTokenizerFast: the public
// test vectors of docs/backbone.md §4.6 (real bert-base-uncased vocab and
// HF's toy vocab), error cases, and a differential test against Hugging Face's
// Rust tokenizer (npm `tokenizers`, fixtures from test/ref/gen_tokenizer.py) over
// test/data/tokenizer_corpus.txt and over every Unicode code point.
#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "text/tokenizer.h"
#include "text/unicode_data.h"
#include "test_util.h"

namespace {

using ids_t = std::vector<int32_t>;

const multiact::tokenizer& bert_uncased() {
    static multiact::tokenizer t;
    static bool loaded = false;
    if (!loaded) {
        std::ifstream f("models/vocab/bert-base-uncased-vocab.txt");
        REQUIRE_MESSAGE(f.good(), "models/vocab/bert-base-uncased-vocab.txt not found (run from the repo root)");
        std::vector<std::string> v;
        std::string line;
        while (std::getline(f, line)) v.push_back(line);
        REQUIRE(v.size() == 30522);
        multiact_error err{};
        REQUIRE_MESSAGE(t.init(v, &err) == MULTIACT_OK, err.message);
        loaded = true;
    }
    return t;
}

ids_t enc(const multiact::tokenizer& t, const std::string& s, bool special = true, ids_t* words = nullptr) {
    ids_t ids, w;
    multiact_error err{};
    const multiact_status st = t.encode(s, special, &ids, &w, &err);
    CHECK_MESSAGE(st == MULTIACT_OK, s, ": ", err.message);
    if (words) *words = w;
    return ids;
}

std::vector<std::string> pieces(const multiact::tokenizer& t, const ids_t& ids) {
    std::vector<std::string> out;
    for (int32_t id : ids) out.push_back(t.token(id) ? t.token(id) : "<null>");
    return out;
}

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    size_t i = 0;
    while (i < s.size()) {
        size_t j = s.find(' ', i);
        if (j == std::string::npos) j = s.size();
        out.push_back(s.substr(i, j - i));
        i = j + 1;
    }
    return out;
}

multiact::tokenizer toy(const std::vector<std::string>& v) {
    multiact::tokenizer t;
    multiact_error err{};
    REQUIRE_MESSAGE(t.init(v, &err) == MULTIACT_OK, err.message);
    return t;
}

std::string hex(uint32_t c) {
    char b[16];
    std::snprintf(b, sizeof(b), "U+%04X", c);
    return b;
}

}  // namespace

TEST_CASE("tokenizer: vocab ids of the special and known tokens (docs/backbone.md §4.1)") {
    const multiact::tokenizer& t = bert_uncased();
    CHECK(t.vocab_size() == 30522);
    CHECK(t.id_pad() == 0);
    CHECK(t.id_unk() == 100);
    CHECK(t.id_cls() == 101);
    CHECK(t.id_sep() == 102);
    CHECK(std::string(t.token(1)) == "[unused0]");
    CHECK(std::string(t.token(103)) == "[MASK]");
    CHECK(std::string(t.token(2080)) == "##o");
    CHECK(t.token(30522) == nullptr);
    CHECK(t.token(-1) == nullptr);
}

TEST_CASE("tokenizer: HF test vectors with the real vocab (docs/backbone.md §4.6 A)") {
    const multiact::tokenizer& t = bert_uncased();
    CHECK(enc(t, "My name is John") == ids_t{101, 2026, 2171, 2003, 2198, 102});
    CHECK(enc(t, "My name is John", false) == ids_t{2026, 2171, 2003, 2198});
    CHECK(enc(t, "pair", false) == ids_t{3940});
    CHECK(pieces(t, enc(t, "I love HuggingFace")) == split("[CLS] i love hugging ##face [SEP]"));
    CHECK(pieces(t, enc(t, "Do you?", false)) == split("do you ?"));
    CHECK(pieces(t, enc(t, "My name is Georges")) == split("[CLS] my name is georges [SEP]"));
    ids_t w;
    CHECK(pieces(t, enc(t, "Yesterday I saw a [MASK] far away", false, &w)) ==
          split("yesterday i saw a [MASK] far away"));
    CHECK(w == ids_t{0, 1, 2, 3, 4, 5, 6});
    // Offsets (0,1),(1,2),(3,8),(9,15),(16,21),(21,23),(23,24),... put allen ##nl ##p in one word.
    CHECK(pieces(t, enc(t, "A, naïve [MASK] AllenNLP sentence.", true, &w)) ==
          split("[CLS] a , naive [MASK] allen ##nl ##p sentence . [SEP]"));
    CHECK(w == ids_t{-1, 0, 1, 2, 3, 4, 4, 4, 5, 6, -1});
    const ids_t body = enc(t, "sequence builders", false);
    ids_t with = {101};
    with.insert(with.end(), body.begin(), body.end());
    with.push_back(102);
    CHECK(enc(t, "sequence builders") == with);
}

TEST_CASE("tokenizer: transformers.js vectors with the real vocab (docs/backbone.md §4.6 C)") {
    const multiact::tokenizer& t = bert_uncased();
    struct vec { const char* in; ids_t ids; };
    const std::vector<vec> cases = {
        {"How are you doing?", {101, 2129, 2024, 2017, 2725, 1029, 102}},
        {"You should've done this", {101, 2017, 2323, 1005, 2310, 2589, 2023, 102}},
        {"The company was founded in 2016.", {101, 1996, 2194, 2001, 2631, 1999, 2355, 1012, 102}},
        {"A\n'll !!to?'d''d of, can't.",
         {101, 1037, 1005, 2222, 999, 999, 2000, 1029, 1005, 1040, 1005, 1005, 1040, 1997, 1010, 2064, 1005, 1056, 1012, 102}},
        {"def main():\n\tpass", {101, 13366, 2364, 1006, 1007, 1024, 3413, 102}},
        {"let a = obj.toString();\ntoString();",
         {101, 2292, 1037, 1027, 27885, 3501, 1012, 2000, 3367, 4892, 1006, 1007, 1025, 2000, 3367, 4892, 1006, 1007, 1025, 102}},
        {"This\n\nis\na\ntest.", {101, 2023, 2003, 1037, 3231, 1012, 102}},
        {"UNwant\u00e9d,running", {101, 18162, 1010, 2770, 102}},
        {"Hello World", {101, 7592, 2088, 102}},
        {"hello world", {101, 7592, 2088, 102}},
        {"生活的真谛是", {101, 1910, 100, 1916, 1921, 100, 100, 102}},
        {"   leading space", {101, 2877, 2686, 102}},
        {"trailing space   ", {101, 12542, 2686, 102}},
        {"Hi  Hello", {101, 7632, 7592, 102}},
        {"test $1 R2 #3 €4 £5 ¥6 ₣7 ₹8 ₱9 test",
         {101, 3231, 1002, 1015, 1054, 2475, 1001, 1017, 1574, 2549, 27813, 1071, 2575, 100, 1576, 2620, 1575, 2683, 3231, 102}},
        {"I bought an apple for $1.00 at the store.",
         {101, 1045, 4149, 2019, 6207, 2005, 1002, 1015, 1012, 4002, 2012, 1996, 3573, 1012, 102}},
        {"you…  ", {101, 2017, 1529, 102}},
        {"you…\u00A0\u00A0", {101, 2017, 1529, 102}},
        {"weird \uFF5E edge \uFF5E case", {101, 6881, 1995, 3341, 1995, 2553, 102}},
        {"▁This ▁is ▁a ▁test ▁.", {101, 100, 100, 100, 100, 100, 1012, 102}},
        {"ah\u535a\u63a8zz", {101, 6289, 1786, 100, 1062, 2480, 102}},
        {"H\u00e9llo", {101, 7592, 102}},
        {" \tHeLLo!how  \n Are yoU?  ", {101, 7592, 999, 2129, 2024, 2017, 1029, 102}},
        {" \tHäLLo!how  \n Are yoU?  ", {101, 2534, 2080, 999, 2129, 2024, 2017, 1029, 102}},
        {"Hello, world!", {101, 7592, 1010, 2088, 999, 102}},
        {"Hello, world! How are you?", {101, 7592, 1010, 2088, 999, 2129, 2024, 2017, 1029, 102}},
    };
    for (const vec& c : cases) CHECK_MESSAGE(enc(t, c.in) == c.ids, c.in);
    // NUL and U+FFFD are dropped: "1\u00002\uFFFD3" -> 123.
    CHECK(enc(t, std::string("1\0" "2\xEF\xBF\xBD" "3", 7)) == ids_t{101, 13138, 102});
    CHECK(enc(t, "hello", false) == ids_t{7592});  // pair "hello" + "world": [101, 7592, 102, 2088, 102]
    CHECK(enc(t, "world", false) == ids_t{2088});
    CHECK(pieces(t, enc(t, "You should've done this", false)) == split("you should ' ve done this"));
    CHECK(pieces(t, enc(t, " \tHäLLo!how  \n Are yoU?  ", false)) == split("hall ##o ! how are you ?"));
}

TEST_CASE("tokenizer: HF toy-vocab vectors (docs/backbone.md §4.6 B)") {
    const multiact::tokenizer t = toy({"[UNK]", "[CLS]", "[SEP]", "[PAD]", "[MASK]", "want", "##want", "##ed", "wa", "un",
                                 "runn", "##ing", ",", "low", "lowest"});
    CHECK(enc(t, "UNwant\u00E9d,running", false) == ids_t{9, 6, 7, 12, 10, 11});
    CHECK(pieces(t, enc(t, "unwanted running", false)) == split("un ##want ##ed runn ##ing"));
    CHECK(pieces(t, enc(t, "unwantedX running", false)) == split("[UNK] runn ##ing"));
    CHECK(enc(t, "", false).empty());
    CHECK(enc(t, "Test", false) == ids_t{0});
    CHECK(enc(t, "\u00ad", false).empty());  // soft hyphen (Cf) is deleted
    CHECK(enc(t, "test", false) == ids_t{0});

    // BasicTokenizer splits: with every expected word in the vocab, the pieces are the words.
    const multiact::tokenizer w = toy({"[UNK]", "[CLS]", "[SEP]", "hello", "!", "how", "are", "you", "?", "hallo", "ah",
                                 "\u535A", "\u63A8", "zz", "a", "'", "ll", "to", "d", "of", ",", "can", "t", "."});
    CHECK(pieces(w, enc(w, " \tHeLLo!how  \n Are yoU?  ", false)) == split("hello ! how are you ?"));
    CHECK(pieces(w, enc(w, "H\u00e9llo", false)) == split("hello"));
    CHECK(pieces(w, enc(w, " \tHäLLo!how  \n Are yoU?  ", false)) == split("hallo ! how are you ?"));
    CHECK(pieces(w, enc(w, "ah\u535A\u63A8zz", false)) == split("ah \u535A \u63A8 zz"));
    CHECK(pieces(w, enc(w, "a\n'll !!to?'d of, can't.", false)) == split("a ' ll ! ! to ? ' d of , can ' t ."));
    // (strip_accents=False, "hällo", is a configuration BertTokenizerFast-uncased never uses.)
}

TEST_CASE("tokenizer: 100-character word limit counts normalized code points") {
    const multiact::tokenizer t = toy({"[UNK]", "[CLS]", "[SEP]", "a", "##a", "\u0436", "##\u0436"});
    CHECK(enc(t, std::string(100, 'a'), false).size() == 100);
    CHECK(enc(t, std::string(101, 'a'), false) == ids_t{0});
    std::string zh100, zh101;
    for (int i = 0; i < 100; i++) zh100 += "\u0436";
    zh101 = zh100 + "\u0436";
    CHECK(enc(t, zh100, false).size() == 100);   // 200 bytes, 100 chars
    CHECK(enc(t, zh101, false) == ids_t{0});
    std::string acc;  // 120 raw code points, 60 after accent stripping
    for (int i = 0; i < 60; i++) acc += "a\u0301";
    CHECK(enc(t, acc, false).size() == 60);
    // An unmatched piece anywhere makes the whole word [UNK], earlier pieces discarded.
    CHECK(enc(t, "aaab aa", false) == ids_t{0, 3, 4});
}

TEST_CASE("tokenizer: bad input is MULTIACT_ERR_TEXT with a clear message") {
    const multiact::tokenizer& t = bert_uncased();
    int32_t ids[8], words[8], n = -1;
    multiact_error err{};
    struct bad { std::string s; size_t at; };
    const std::vector<bad> cases = {
        {"ab\x80", 2}, {"\xC0\xAF", 0}, {"x\xE0\x80\x80", 1}, {"ok \xED\xA0\x80", 3}, {"\xF4\x90\x80\x80", 0},
        {"ab\xE2\x82", 2}, {"\xF5\x80\x80\x80", 0}, {"\xC3(", 0}, {"a\xFF", 1},
    };
    for (const bad& b : cases) {
        err = {};
        CHECK(t.encode(b.s.c_str(), ids, words, 8, &n, &err) == MULTIACT_ERR_TEXT);
        CHECK(err.status == MULTIACT_ERR_TEXT);
        const std::string want = "offset " + std::to_string(b.at);
        CHECK_MESSAGE(std::strstr(err.message, want.c_str()) != nullptr, err.message, " (want ", want, ")");
    }
    err = {};
    CHECK(t.encode("", ids, words, 8, &n, &err) == MULTIACT_ERR_TEXT);
    CHECK(std::strstr(err.message, "empty") != nullptr);
    for (const char* s : {"   \t\n ", "\xC2\xAD", "\xE2\x80\x8B\xEF\xBB\xBF", "\x01\x02"}) {
        err = {};
        CHECK(t.encode(s, ids, words, 8, &n, &err) == MULTIACT_ERR_TEXT);
        CHECK(std::strstr(err.message, "no tokens") != nullptr);
    }
    err = {};
    CHECK(t.encode("a b c d e f g", ids, words, 8, &n, &err) == MULTIACT_ERR_TEXT);
    CHECK(n == 9);
    CHECK_MESSAGE(std::strstr(err.message, "9 tokens") != nullptr, err.message);
    err = {};
    CHECK(t.encode("a b c d e f", ids, words, 8, &n, &err) == MULTIACT_OK);
    CHECK(n == 8);
    CHECK(ids[0] == 101);
    CHECK(ids[7] == 102);
    CHECK(words[0] == -1);
    CHECK(words[6] == 5);
    CHECK(t.encode(nullptr, ids, words, 8, &n, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(t.encode("a", nullptr, nullptr, 8, &n, &err) == MULTIACT_ERR_INVALID_ARG);

    multiact::tokenizer empty;
    CHECK(empty.encode("a", ids, words, 8, &n, &err) == MULTIACT_ERR_INVALID_ARG);
    multiact::tokenizer nounk;
    CHECK(nounk.init({"[CLS]", "[SEP]", "a"}, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::strstr(err.message, "[UNK]") != nullptr);
    CHECK(nounk.init({}, &err) == MULTIACT_ERR_MODEL);
}

TEST_CASE("tokenizer: a long prompt is linear, not quadratic") {
    const multiact::tokenizer& t = bert_uncased();
    std::string s;
    for (int i = 0; i < 40000; i++) s += "walk, ";
    s += std::string(5000, 'x');  // one 5000-char word: a single [UNK]
    const auto t0 = std::chrono::steady_clock::now();
    const ids_t ids = enc(t, s);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    CHECK(ids.size() == 80003);
    CHECK(ids[ids.size() - 2] == 100);
    MESSAGE("tokenizer: 245 KB prompt (80003 ids) in " << ms << " ms");
    CHECK(ms < 2000);
}

TEST_CASE("tokenizer: corpus ids identical to HF tokenizers (npm, Rust)") {
    const multiact::tokenizer& t = bert_uncased();
    const multiact_test::npy text = multiact_test::must_load_npy(multiact_test::fixture("tokenizer/corpus_utf8.npy"));
    const std::vector<int64_t> toff = multiact_test::must_load_npy(multiact_test::fixture("tokenizer/corpus_off.npy")).i64();
    const std::vector<int64_t> rid = multiact_test::must_load_npy(multiact_test::fixture("tokenizer/ids.npy")).i64();
    const std::vector<int64_t> rwd = multiact_test::must_load_npy(multiact_test::fixture("tokenizer/words.npy")).i64();
    const std::vector<int64_t> ioff = multiact_test::must_load_npy(multiact_test::fixture("tokenizer/ids_off.npy")).i64();
    REQUIRE(toff.size() == ioff.size());
    REQUIRE(toff.size() > 2000);
    const size_t n = toff.size() - 1;
    size_t same = 0, empty = 0, c_api = 0, c_api_same = 0;
    std::vector<int32_t> buf(1024), wbuf(1024);
    for (size_t i = 0; i < n; i++) {
        const std::string s((const char*)text.bytes.data() + toff[i], (size_t)(toff[i + 1] - toff[i]));
        const ids_t want(rid.begin() + ioff[i], rid.begin() + ioff[i + 1]);
        const ids_t want_w(rwd.begin() + ioff[i], rwd.begin() + ioff[i + 1]);
        ids_t got, got_w;
        multiact_error err{};
        const multiact_status st = t.encode(s, true, &got, &got_w, &err);
        // HF gives [CLS][SEP] for a text with no tokens; the library rejects it instead.
        const bool ok = got == want && got_w == want_w && (st == MULTIACT_OK) == (want.size() > 2);
        if (want.size() == 2) empty++;
        if (ok) same++;
        else if (i < 100000) {
            std::string g, w;
            for (int32_t id : got) g += std::to_string(id) + " ";
            for (int32_t id : want) w += std::to_string(id) + " ";
            MESSAGE("corpus line " << i + 1 << ": got [" << g << "] want [" << w << "] status " << st);
        }
        if (s.find('\0') == std::string::npos && want.size() > 2) {  // the C-string entry point too
            c_api++;
            int32_t cnt = 0;
            const multiact_status cs = t.encode(s.c_str(), buf.data(), wbuf.data(), (int32_t)buf.size(), &cnt, &err);
            if (cs == MULTIACT_OK && ids_t(buf.begin(), buf.begin() + cnt) == want &&
                ids_t(wbuf.begin(), wbuf.begin() + cnt) == want_w)
                c_api_same++;
            else if (cs != MULTIACT_OK && cnt > (int32_t)buf.size() && cnt == (int32_t)want.size())
                c_api_same++;  // longer than the buffer: the count needed is still exact
        }
    }
    MESSAGE("tokenizer corpus: " << same << "/" << n << " identical (" << empty << " with no tokens), C API "
                                 << c_api_same << "/" << c_api);
    CHECK(same == n);
    CHECK(c_api_same == c_api);
}

TEST_CASE("tokenizer: every code point normalizes and classifies as HF tokenizers") {
    const std::vector<int64_t> cls = multiact_test::must_load_npy(multiact_test::fixture("tokenizer/cp_class.npy")).i64();
    const std::vector<int64_t> norm = multiact_test::must_load_npy(multiact_test::fixture("tokenizer/cp_norm.npy")).i64();
    const std::vector<int64_t> off = multiact_test::must_load_npy(multiact_test::fixture("tokenizer/cp_off.npy")).i64();
    REQUIRE(cls.size() == 0x110000);
    REQUIRE(off.size() == 0x110001);
    size_t n = 0, bad_norm = 0, bad_cls = 0;
    for (uint32_t c = 0; c < 0x110000; c++) {
        if (c >= 0xD800 && c <= 0xDFFF) continue;
        n++;
        // Pre-tokenizer class of the raw char: whitespace split first, then punctuation.
        const int k = multiact::uni::is_space(c) ? 1 : multiact::uni::is_punct(c) ? 2 : 0;
        if (k != cls[c]) {
            if (++bad_cls <= 20) MESSAGE(hex(c) << ": class " << k << " want " << cls[c]);
        }
        // BertNormalizer on the one-char string, composed from the same tables:
        // clean, CJK spacing, NFD (+ canonical order), drop Mn, lowercase.
        std::vector<uint32_t> want(norm.begin() + off[c], norm.begin() + off[c + 1]);
        std::vector<uint32_t> got;
        if (!multiact::uni::is_drop(c)) {
            if (multiact::uni::is_space(c)) {
                got.push_back(' ');
            } else {
                uint32_t d[multiact::uni::kMaxDecomp], l[multiact::uni::kMaxLower];
                const int nd = multiact::uni::nfd(c, d);
                for (int i = 0; i < nd;) {  // stable sort of each run of non-starters
                    int j = i;
                    while (j < nd && multiact::uni::ccc(d[j]) != 0) j++;
                    std::stable_sort(d + i, d + j, [](uint32_t a, uint32_t b) { return multiact::uni::ccc(a) < multiact::uni::ccc(b); });
                    i = j > i ? j : i + 1;
                }
                if (multiact::uni::is_cjk(c)) got.push_back(' ');
                for (int i = 0; i < nd; i++) {
                    if (multiact::uni::is_mn(d[i])) continue;
                    const int nl = multiact::uni::lower(d[i], l);
                    got.insert(got.end(), l, l + nl);
                }
                if (multiact::uni::is_cjk(c)) got.push_back(' ');
            }
        }
        if (got != want) {
            if (++bad_norm <= 20) MESSAGE(hex(c) << ": normalized differently");
        }
    }
    MESSAGE("tokenizer code points: " << n - bad_norm << "/" << n << " normalized identically, " << n - bad_cls << "/" << n
                                      << " classified identically");
    CHECK(bad_norm == 0);
    CHECK(bad_cls == 0);
}

TEST_CASE("tokenizer: canonical reordering and normalization across characters") {
    // Through encode, with a vocab whose pieces spell the expected normalized text.
    const multiact::tokenizer t = toy({"[UNK]", "[CLS]", "[SEP]", "q", "##\U0001D165\U0001D16D", ";", "`", "\u00b7", "\u8c48"});
    // U+1D16D (Mc, ccc 226) before U+1D165 (Mc, ccc 216): NFD puts 1D165 first.
    CHECK(enc(t, "q\U0001D16D\U0001D165", false) == ids_t{3, 4});
    // With an accent (Mn, ccc 230) in the run, sorted then stripped.
    CHECK(enc(t, "q\U0001D165\u0301\U0001D16D", false) == ids_t{3, 4});
    // A dropped format char (U+200B) is gone before NFD, so the marks reorder across it.
    CHECK(enc(t, "q\U0001D16D\u200b\U0001D165", false) == ids_t{3, 4});
    // Canonical singletons that become punctuation after NFD are isolated as punctuation.
    CHECK(enc(t, "q\u037eq\u1fefq\u0387", false) == ids_t{3, 5, 3, 6, 3, 7});
    // A CJK compatibility ideograph is spaced, then decomposed (U+F900 -> U+8C48).
    CHECK(enc(t, "q\uf900q", false) == ids_t{3, 8, 3});
}
