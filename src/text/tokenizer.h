// tokenizer.h — BERT uncased WordPiece, behaving exactly as Hugging Face's
// BertTokenizerFast (docs/backbone.md §4): clean text, CJK spacing,
// lowercase + NFD accent stripping, whitespace/punctuation split, greedy
// longest-match WordPiece with "##", [UNK] for unmatched or >100-char words.
#pragma once

#include <string>
#include <vector>

#include "core/common.h"

namespace multiact {

class tokenizer {
public:
    // vocab[i] is the string of id i, "##" marking continuations, as in vocab.txt.
    multiact_status init(const std::vector<std::string>& vocab, multiact_error* err);

    // Ids of "[CLS] text [SEP]". word_index (optional) gets, per id, the index of
    // the pre-tokenized word it came from (-1 for [CLS]/[SEP]). max_ids bounds the
    // output including specials; *n_ids is the count needed. MULTIACT_ERR_TEXT for
    // invalid UTF-8, an empty prompt (no token), or more than max_ids tokens.
    multiact_status encode(const char* text, int32_t* ids, int32_t* word_index, int32_t max_ids, int32_t* n_ids,
                     multiact_error* err) const;
    // Convenience for tests and tools; no specials when add_special is false.
    multiact_status encode(const std::string& text, bool add_special, std::vector<int32_t>* ids,
                     std::vector<int32_t>* word_index, multiact_error* err) const;

    const char* token(int32_t id) const;  // nullptr if out of range
    int32_t     vocab_size() const { return (int32_t)vocab_.size(); }
    int32_t     id_cls() const { return cls_; }
    int32_t     id_sep() const { return sep_; }
    int32_t     id_pad() const { return pad_; }
    int32_t     id_unk() const { return unk_; }

private:
    std::vector<std::string> vocab_;
    // Open-addressing hash from piece string to id, built once at init.
    std::vector<int32_t> table_;
    uint64_t mask_ = 0;
    int32_t cls_ = -1, sep_ = -1, pad_ = -1, unk_ = -1;
    int32_t lookup(const char* s, size_t n, bool continuation) const;
    friend struct tokenizer_impl;
};

}  // namespace multiact
