// action_detail.h — the candidate tokens M(y) of a prompt without an LLM
// (docs/method.md §6): a lexicon and a few rules over the prompt's words.
//
// Classes: direction words (forward, backward(s), left, right, up, around,
// sideways, clockwise, …), manner (adverbs: -ly words, fast, slow, …), style
// (adjectives and styles: drunk, happy, zombie in "zombie-like" or "like a
// zombie", -ful/-ous words, …), verbs (a motion-verb lexicon matched after
// stripping -s/-es/-ies/-ing/-ed, and other -ing words) and body parts.
// Closed-class words (determiners, pronouns, auxiliaries, conjunctions,
// prepositions that are not directions) and non-informative nouns ("person",
// "man") are never candidates; neither is a word the lexicon does not know.
//
// Order of the list: direction, manner, style, verb, body part; within a class
// the order of the words in the prompt; a word that occurs twice is listed once
// (its first occurrence). Each entry names the word's first WordPiece.
#pragma once

#include <string>
#include <vector>

#include "text/tokenizer.h"

namespace multiact {

enum token_class : int32_t {
    TOKEN_NONE = 0,
    TOKEN_DIRECTION = 1,
    TOKEN_MANNER = 2,
    TOKEN_STYLE = 3,
    TOKEN_VERB = 4,
    TOKEN_BODY = 5,
};

const char* token_class_name(int32_t cls);

struct action_token {
    std::string word;        // lower-cased, as the uncased tokenizer sees it
    int32_t     index = 0;   // WordPiece index of the first piece in [CLS] … [SEP]
    int32_t     word_index = 0;
    int32_t     cls = TOKEN_NONE;
};

// Class of one word given the two words before it ("" at the start).
int32_t classify_word(const std::string& w, const std::string& prev, const std::string& prev2,
                      const std::string& next, const std::string& next2);

// Every word of the prompt with its class (TOKEN_NONE included), in prompt order.
multiact_status prompt_words(const tokenizer& tok, const char* text, std::vector<action_token>* words, multiact_error* err);
// The candidate list in the documented order.
multiact_status action_tokens(const tokenizer& tok, const char* text, std::vector<action_token>* out, multiact_error* err);

// The action-detail choice: an index in 0..n-1 drawn from the seed (n >= 1).
int32_t action_detail_pick(uint64_t seed, int32_t n);

}  // namespace multiact
