// tokenizer.cpp — BERT uncased WordPiece with BertTokenizerFast's exact
// semantics (docs/backbone.md §4.2–4.4): special tokens matched on the raw
// text, then per segment clean → CJK spacing → NFD (+ canonical reordering) →
// drop Mn → per-char lowercase → split on whitespace / isolate punctuation →
// greedy longest-match WordPiece ("##" continuations, [UNK] for an unmatched or
// >100-char word) → [CLS] … [SEP].
#include "text/tokenizer.h"

#include <algorithm>
#include <cstring>

#include "core/util.h"
#include "text/unicode_data.h"

namespace multiact {

namespace {

constexpr int      kMaxWordChars = 100;  // WordPiece max_input_chars_per_word
uint64_t piece_hash(const char* s, size_t n, bool continuation) {
    uint64_t h = FNV1A64_BASIS;
    if (continuation) h = fnv1a64(h, "##", 2);
    h = fnv1a64(h, s, n);
    return h ^ (h >> 29);
}

// Where ids go: a caller buffer of `cap` entries, or vectors. Counts past cap.
struct sink {
    int32_t* ids = nullptr;
    int32_t* words = nullptr;
    int64_t  cap = 0;
    std::vector<int32_t>* vids = nullptr;
    std::vector<int32_t>* vwords = nullptr;
    int64_t  n = 0;
    void put(int32_t id, int32_t word) {
        if (vids) {
            vids->push_back(id);
            if (vwords) vwords->push_back(word);
        } else if (n < cap) {
            ids[n] = id;
            if (words) words[n] = word;
        }
        n++;
    }
};

}  // namespace

struct tokenizer_impl {
    const tokenizer& t;
    sink&            out;
    int32_t          word = 0;               // index of the next pre-tokenized word
    std::vector<uint32_t> norm, fin;         // per-segment code points
    int32_t          special[5];             // ids of [PAD] [UNK] [CLS] [SEP] [MASK] (-1 if absent)

    // Greedy longest-match-first over one pre-token (code points w[0..n)).
    void wordpiece(const uint32_t* w, size_t n) {
        const int32_t wi = word++;
        if (n > (size_t)kMaxWordChars) { out.put(t.unk_, wi); return; }
        char   buf[kMaxWordChars * 4];
        size_t off[kMaxWordChars + 1];
        off[0] = 0;
        for (size_t i = 0; i < n; i++) off[i + 1] = off[i] + (size_t)utf8_encode(w[i], buf + off[i]);
        int32_t pieces[kMaxWordChars];
        int     np = 0;
        size_t  start = 0;
        while (start < n) {
            int32_t id = -1;
            size_t  end = n;
            for (; end > start; end--) {
                id = t.lookup(buf + off[start], off[end] - off[start], start > 0);
                if (id >= 0) break;
            }
            if (id < 0) { out.put(t.unk_, wi); return; }  // the whole word becomes [UNK]
            pieces[np++] = id;
            start = end;
        }
        for (int i = 0; i < np; i++) out.put(pieces[i], wi);
    }

    // One stretch of raw text between special tokens (BertNormalizer + BertPreTokenizer).
    void segment(const unsigned char* s, size_t n) {
        norm.clear();
        uint32_t d[uni::kMaxDecomp];
        for (size_t i = 0; i < n;) {
            uint32_t c = 0;
            i += (size_t)utf8_decode(s, n, i, &c);  // validated by the caller
            if (uni::is_drop(c)) continue;
            if (uni::is_space(c)) { norm.push_back(' '); continue; }
            const bool cjk = uni::is_cjk(c);
            if (cjk) norm.push_back(' ');
            const int k = uni::nfd(c, d);
            norm.insert(norm.end(), d, d + k);
            if (cjk) norm.push_back(' ');
        }
        // Canonical ordering: stable sort of each run of non-starters by class.
        for (size_t i = 0; i < norm.size();) {
            if (uni::ccc(norm[i]) == 0) { i++; continue; }
            size_t j = i + 1;
            while (j < norm.size() && uni::ccc(norm[j]) != 0) j++;
            if (j - i > 1)
                std::stable_sort(norm.begin() + (ptrdiff_t)i, norm.begin() + (ptrdiff_t)j,
                                 [](uint32_t a, uint32_t b) { return uni::ccc(a) < uni::ccc(b); });
            i = j;
        }
        fin.clear();
        uint32_t l[uni::kMaxLower];
        for (uint32_t c : norm) {
            if (uni::is_mn(c)) continue;
            const int k = uni::lower(c, l);
            fin.insert(fin.end(), l, l + k);
        }
        size_t ws = 0;  // start of the current word in fin
        for (size_t i = 0; i < fin.size(); i++) {
            const uint32_t c = fin[i];
            if (uni::is_space(c)) {
                if (i > ws) wordpiece(&fin[ws], i - ws);
                ws = i + 1;
            } else if (uni::is_punct(c)) {
                if (i > ws) wordpiece(&fin[ws], i - ws);
                wordpiece(&fin[i], 1);
                ws = i + 1;
            }
        }
        if (fin.size() > ws) wordpiece(&fin[ws], fin.size() - ws);
    }

    // Special tokens ("[CLS]" etc., normalized=false) split the raw text first.
    // Returns the id and sets *len, or -1. The five never overlap or prefix each other.
    int32_t special_at(const char* s, size_t left, size_t* len) const {
        if (s[0] != '[') return -1;
        static const char* const names[] = {"[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]"};
        for (int k = 0; k < 5; k++) {
            const size_t m = std::strlen(names[k]);
            if (m > left || std::memcmp(s, names[k], m) != 0) continue;
            const int32_t id = special[k];
            if (id >= 0) *len = m;
            return id;
        }
        return -1;
    }

    void run(const char* text, size_t n) {
        size_t seg = 0;
        for (size_t i = 0; i < n; i++) {
            size_t m = 0;
            const int32_t id = special_at(text + i, n - i, &m);
            if (id < 0) continue;
            if (i > seg) segment((const unsigned char*)text + seg, i - seg);
            out.put(id, word++);
            i += m - 1;
            seg = i + 1;
        }
        if (n > seg) segment((const unsigned char*)text + seg, n - seg);
    }

    static multiact_status encode(const tokenizer& t, const char* text, size_t n, bool add_special, bool allow_empty,
                            sink& out, multiact_error* err) {
        if (t.unk_ < 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "tokenizer: not initialised");
        const unsigned char* s = (const unsigned char*)text;
        for (size_t i = 0; i < n;) {
            uint32_t c;
            const int k = utf8_decode(s, n, i, &c);
            if (k == 0) return fail(err, MULTIACT_ERR_TEXT, "prompt is not valid UTF-8: bad byte 0x%02X at offset %zu", s[i], i);
            i += (size_t)k;
        }
        if (add_special) out.put(t.cls_, -1);
        const int64_t before = out.n;
        tokenizer_impl impl{t, out, 0, {}, {}, {t.pad_, t.unk_, t.cls_, t.sep_, t.lookup("[MASK]", 6, false)}};
        impl.norm.reserve(n + 8);
        impl.fin.reserve(n + 8);
        impl.run(text, n);
        const int64_t body = out.n - before;
        if (add_special) out.put(t.sep_, -1);
        if (body == 0 && !allow_empty)
            return fail(err, MULTIACT_ERR_TEXT, n == 0 ? "prompt is empty" : "prompt has no tokens after text cleaning");
        return MULTIACT_OK;
    }
};

multiact_status tokenizer::init(const std::vector<std::string>& vocab, multiact_error* err) {
    vocab_.clear();
    table_.clear();
    cls_ = sep_ = pad_ = unk_ = -1;
    if (vocab.empty()) return fail(err, MULTIACT_ERR_MODEL, "tokenizer: empty vocabulary");
    if (vocab.size() > (size_t)(INT32_MAX / 4)) return fail(err, MULTIACT_ERR_MODEL, "tokenizer: vocabulary too large (%zu)", vocab.size());
    vocab_ = vocab;
    size_t cap = 16;
    while (cap < vocab_.size() * 2) cap <<= 1;
    table_.assign(cap, -1);
    mask_ = cap - 1;
    for (size_t id = 0; id < vocab_.size(); id++) {
        const std::string& v = vocab_[id];
        uint64_t h = piece_hash(v.data(), v.size(), false) & mask_;
        while (table_[h] >= 0 && vocab_[(size_t)table_[h]] != v) h = (h + 1) & mask_;
        table_[h] = (int32_t)id;  // a repeated token: the later id wins, as in both HF loaders
    }
    cls_ = lookup("[CLS]", 5, false);
    sep_ = lookup("[SEP]", 5, false);
    pad_ = lookup("[PAD]", 5, false);
    const int32_t unk = lookup("[UNK]", 5, false);
    if (unk < 0 || cls_ < 0 || sep_ < 0) {
        const char* missing = unk < 0 ? "[UNK]" : cls_ < 0 ? "[CLS]" : "[SEP]";
        vocab_.clear();
        table_.clear();
        cls_ = sep_ = pad_ = -1;
        return fail(err, MULTIACT_ERR_MODEL, "tokenizer: vocabulary has no %s token", missing);
    }
    unk_ = unk;
    return MULTIACT_OK;
}

int32_t tokenizer::lookup(const char* s, size_t n, bool continuation) const {
    if (table_.empty()) return -1;
    const size_t pre = continuation ? 2 : 0;
    uint64_t h = piece_hash(s, n, continuation) & mask_;
    for (;;) {
        const int32_t id = table_[h];
        if (id < 0) return -1;
        const std::string& v = vocab_[(size_t)id];
        if (v.size() == n + pre && (!continuation || (v[0] == '#' && v[1] == '#')) &&
            std::memcmp(v.data() + pre, s, n) == 0)
            return id;
        h = (h + 1) & mask_;
    }
}

multiact_status tokenizer::encode(const char* text, int32_t* ids, int32_t* word_index, int32_t max_ids, int32_t* n_ids,
                            multiact_error* err) const {
    if (n_ids) *n_ids = 0;
    if (!text) return fail(err, MULTIACT_ERR_INVALID_ARG, "tokenize: text is null");
    if (max_ids < 0 || (max_ids > 0 && !ids)) return fail(err, MULTIACT_ERR_INVALID_ARG, "tokenize: bad output buffer (max_ids %d)", max_ids);
    sink out;
    out.ids = ids;
    out.words = word_index;
    out.cap = max_ids;
    const multiact_status st = tokenizer_impl::encode(*this, text, std::strlen(text), true, false, out, err);
    if (n_ids) *n_ids = (int32_t)std::min<int64_t>(out.n, INT32_MAX);
    if (st != MULTIACT_OK) return st;
    if (out.n > max_ids)
        return fail(err, MULTIACT_ERR_TEXT, "prompt needs %lld tokens including [CLS] and [SEP], more than the %d allowed",
                    (long long)out.n, max_ids);
    return MULTIACT_OK;
}

multiact_status tokenizer::encode(const std::string& text, bool add_special, std::vector<int32_t>* ids,
                            std::vector<int32_t>* word_index, multiact_error* err) const {
    if (!ids) return fail(err, MULTIACT_ERR_INVALID_ARG, "tokenize: ids is null");
    ids->clear();
    if (word_index) word_index->clear();
    sink out;
    out.vids = ids;
    out.vwords = word_index;
    // Without specials an empty result is a valid answer (HF returns []).
    return tokenizer_impl::encode(*this, text.data(), text.size(), add_special, !add_special, out, err);
}

const char* tokenizer::token(int32_t id) const {
    if (id < 0 || (size_t)id >= vocab_.size()) return nullptr;
    return vocab_[(size_t)id].c_str();
}

}  // namespace multiact
