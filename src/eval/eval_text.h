// eval_text.h — caption processing for the T2M evaluator without spaCy
// (docs/evaluator.md §5–6): HumanML3D's process_text (hyphens deleted, tokens,
// isalpha filter, lemma for NOUN/VERB except 'left') with a lexicon-and-rules
// tagger and a spaCy-v2-style rule lemmatizer over WordNet data
// (src/eval_lexicon.inc, tools/gen_lexicon.py), then the WordVectorizer:
// sos/eos, at most 20 words, GloVe index (unk for unknown words) and the
// 15-way POS / VIP one-hot slot.
#pragma once

#include <string>
#include <unordered_map>
#include <vector>

#include "core/common.h"

namespace multiact {

// Universal POS tags the tagger emits.
enum upos : uint8_t {
    UPOS_ADJ, UPOS_ADP, UPOS_ADV, UPOS_AUX, UPOS_CCONJ, UPOS_DET, UPOS_INTJ, UPOS_NOUN, UPOS_NUM,
    UPOS_PART, UPOS_PRON, UPOS_PROPN, UPOS_SCONJ, UPOS_VERB, UPOS_X, UPOS_COUNT
};
const char* upos_name(upos p);

// POS_enumerator slots (word_vectorizer.py).
enum { SLOT_VERB = 0, SLOT_NOUN, SLOT_DET, SLOT_ADP, SLOT_NUM, SLOT_AUX, SLOT_PRON, SLOT_ADJ, SLOT_ADV,
       SLOT_LOC_VIP, SLOT_BODY_VIP, SLOT_OBJ_VIP, SLOT_ACT_VIP, SLOT_DESC_VIP, SLOT_OTHER, SLOT_COUNT };

struct tagged_word {
    std::string text;   // lowercased surface form
    std::string word;   // emitted form: the lemma for NOUN/VERB (not 'left'), else text
    upos        pos = UPOS_X;
};

// Sorted views of the generated WordNet tables; built once per evaluator.
class lexicon {
public:
    lexicon();
    // Classes of a word: bits 1 noun, 2 verb, 4 adj, 8 adv; 0 when unknown.
    // *dominant receives the bit of the most frequent class.
    unsigned classes(const std::string& w, unsigned* dominant = nullptr) const;
    // Exception lemma ("ran" -> "run") or empty.
    std::string noun_exception(const std::string& w) const;
    std::string verb_exception(const std::string& w) const;

private:
    struct table {
        std::vector<const char*> at;  // entry starts, sorted by key
        const char* find(const std::string& key) const;  // -> text after ':' or null
    };
    table words_, nexc_, vexc_;
    // pieces: the generated strings of one table, entries split at piece ends.
    template <size_t N> static void build(table* t, const char* const (&pieces)[N]) { build(t, pieces, N); }
    static void build(table* t, const char* const* pieces, size_t n);
};

// The lemma spaCy's rule lemmatizer gives a NOUN/VERB (docs/evaluator.md §6.3).
std::string lemmatize(const lexicon& lx, const std::string& w, upos pos);

// Lowercase, delete '-', split like spaCy's English tokenizer for the cases
// captions contain (punctuation, contractions, infixes), keep isalpha tokens.
std::vector<std::string> caption_words(const char* caption);

// process_text: tags and emitted words of a caption.
std::vector<tagged_word> process_caption(const lexicon& lx, const char* caption);

// WordVectorizer input of one caption: n_tokens = sent_len (sos + ≤ 20 words + eos).
struct text_input {
    int32_t n_tokens = 0;
    int32_t word_idx[22];
    int32_t slot[22];
    int32_t n_known = 0;  // words found in the vocabulary
};

struct vocabulary {
    std::unordered_map<std::string, int32_t> index;
    int32_t sos = -1, eos = -1, unk = -1;
};

int vip_slot(const std::string& w);  // SLOT_*_VIP or -1
int pos_slot(upos p);                // the POS_enumerator slot of a tag (OTHER for the rest)

// MULTIACT_ERR_TEXT for an empty caption (no word survives) or one without any vocabulary word.
multiact_status caption_input(const lexicon& lx, const vocabulary& voc, const char* caption, text_input* out,
                        multiact_error* err);

}  // namespace multiact
