// eval_text.cpp — lexicon, lemmatizer, tokenizer and WordVectorizer input of
// the evaluator's captions (docs/evaluator.md §5–6). The tagger is in eval_tagger.cpp.
#include "eval/eval_text.h"

#include <algorithm>

#include "core/util.h"
#include "eval/eval_lexicon.inc"

namespace multiact {

const char* upos_name(upos p) {
    static const char* const names[UPOS_COUNT] = {"ADJ", "ADP", "ADV", "AUX", "CCONJ", "DET", "INTJ", "NOUN",
                                                  "NUM", "PART", "PRON", "PROPN", "SCONJ", "VERB", "X"};
    return p < UPOS_COUNT ? names[p] : "X";
}

// ------------------------------------------------------------------ lexicon
static int key_cmp(const char* entry, const std::string& key) {
    size_t i = 0;
    for (; entry[i] != ':' && i < key.size(); i++) {
        if ((unsigned char)entry[i] != (unsigned char)key[i]) return (unsigned char)entry[i] < (unsigned char)key[i] ? -1 : 1;
    }
    if (entry[i] == ':') return i == key.size() ? 0 : -1;
    return 1;
}

void lexicon::build(table* t, const char* const* pieces, size_t n) {
    for (size_t i = 0; i < n; i++) {
        for (const char* p = pieces[i]; *p; ) {
            t->at.push_back(p);
            while (*p && *p != '\n') p++;
            if (*p) p++;
        }
    }
    // Sorted by the generator (then one linear check); sorted by key here otherwise, so that a
    // hand edit cannot break lookups.
    const auto by_key = [](const char* x, const char* y) {
        while (*x != ':' && *x == *y) { x++; y++; }
        const unsigned cx = *x == ':' ? 0u : (unsigned char)*x, cy = *y == ':' ? 0u : (unsigned char)*y;
        return cx < cy;
    };
    if (!std::is_sorted(t->at.begin(), t->at.end(), by_key)) std::sort(t->at.begin(), t->at.end(), by_key);
}

const char* lexicon::table::find(const std::string& key) const {
    size_t lo = 0, hi = at.size();
    while (lo < hi) {
        const size_t mid = (lo + hi) / 2;
        const int c = key_cmp(at[mid], key);
        if (c == 0) return at[mid] + key.size() + 1;
        if (c < 0) lo = mid + 1; else hi = mid;
    }
    return nullptr;
}

lexicon::lexicon() {
    build(&words_, MULTIACT_LEX_WORDS);
    build(&nexc_, MULTIACT_LEX_NOUN_EXC);
    build(&vexc_, MULTIACT_LEX_VERB_EXC);
}

unsigned lexicon::classes(const std::string& w, unsigned* dominant) const {
    if (dominant) *dominant = 0;
    const char* v = words_.find(w);
    if (!v) return 0;
    unsigned m = 0;
    for (; *v && *v != '\n'; v++) {
        unsigned bit = 0;
        switch (*v | 0x20) {
            case 'n': bit = 1; break;
            case 'v': bit = 2; break;
            case 'a': bit = 4; break;
            case 'r': bit = 8; break;
            default: break;
        }
        m |= bit;
        if (dominant && *v >= 'A' && *v <= 'Z') *dominant = bit;
    }
    return m;
}

static std::string entry_value(const char* v) {
    std::string s;
    if (v) for (; *v && *v != '\n'; v++) s += *v;
    return s;
}
std::string lexicon::noun_exception(const std::string& w) const { return entry_value(nexc_.find(w)); }
std::string lexicon::verb_exception(const std::string& w) const { return entry_value(vexc_.find(w)); }

// ------------------------------------------------------------------ lemmatizer
std::string lemmatize(const lexicon& lx, const std::string& w, upos pos) {
    // spaCy v2 rules (en_lemma_rules.json), in file order.
    static const char* const noun_rules[][2] = {{"s", ""}, {"ses", "s"}, {"ves", "f"}, {"xes", "x"}, {"zes", "z"},
                                                {"ches", "ch"}, {"shes", "sh"}, {"men", "man"}, {"ies", "y"}};
    static const char* const verb_rules[][2] = {{"s", ""}, {"ies", "y"}, {"es", "e"}, {"es", ""},
                                                {"ed", "e"}, {"ed", ""}, {"ing", "e"}, {"ing", ""}};
    const bool noun = pos == UPOS_NOUN;
    if (pos != UPOS_NOUN && pos != UPOS_VERB) return w;
    const unsigned bit = noun ? 1u : 2u;
    const std::string exc = noun ? lx.noun_exception(w) : lx.verb_exception(w);
    if (!exc.empty()) return exc;
    // Base-form shortcut: a singular noun (NN) or a base/present verb (VB/VBP) is its own lemma.
    // Without the fine tag, a word that is itself in the index and not inflected-looking is base.
    const bool inflected = noun ? (ends_with(w, "s") && !ends_with(w, "ss") && !ends_with(w, "us") &&
                                   !ends_with(w, "is")) || ends_with(w, "men")
                                : (ends_with(w, "s") && !ends_with(w, "ss")) || ends_with(w, "ed") ||
                                  ends_with(w, "ing");
    if (!inflected) return w;
    std::string oov;
    const auto& rules = noun ? noun_rules : verb_rules;
    const size_t n_rules = noun ? sizeof(noun_rules) / sizeof(noun_rules[0]) : sizeof(verb_rules) / sizeof(verb_rules[0]);
    for (size_t i = 0; i < n_rules; i++) {
        if (!ends_with(w, rules[i][0])) continue;
        const std::string form = w.substr(0, w.size() - std::strlen(rules[i][0])) + rules[i][1];
        if (form.empty()) continue;
        if (lx.classes(form) & bit) return form;
        if (oov.empty()) oov = form;
    }
    if (lx.classes(w) & bit) return w;  // e.g. a noun in -s that the index lists as it is ("pants")
    return oov.empty() ? w : oov;
}

// ------------------------------------------------------------------ tokenizer
static bool is_alpha(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }

static void emit(std::vector<std::string>* out, const std::string& t) {
    if (t.empty()) return;
    for (char c : t) if (!is_alpha(c)) return;  // str.isalpha()
    out->push_back(t);
}

// One whitespace chunk: contraction suffixes split off, infix punctuation splits.
static void split_chunk(const std::string& c, std::vector<std::string>* out) {
    std::vector<std::string> parts;
    std::string cur;
    for (size_t i = 0; i < c.size(); i++) {
        const char ch = c[i];
        if (is_alpha(ch) || (ch >= '0' && ch <= '9')) { cur += ch; continue; }
        if (ch == '\'' && !cur.empty()) {  // 's 're 'll 've 'd 'm n't
            if (!cur.empty() && cur.back() == 'n' && i + 1 < c.size() && c[i + 1] == 't') {
                parts.push_back(cur.substr(0, cur.size() - 1));  // "can't" -> ca n't, "won't" -> wo n't
                parts.push_back("n't");
                cur.clear();
                i++;
                continue;
            }
            parts.push_back(cur);
            cur = "'";
            continue;
        }
        if (!cur.empty()) parts.push_back(cur);
        cur.clear();  // punctuation and other bytes are tokens isalpha drops
    }
    if (!cur.empty()) parts.push_back(cur);
    for (const auto& p : parts) {
        if (p == "cannot") { emit(out, "can"); emit(out, "not"); continue; }
        emit(out, p);
    }
}

std::vector<std::string> caption_words(const char* caption) {
    std::vector<std::string> out;
    std::string chunk;
    for (const char* p = caption;; p++) {
        const char ch = *p;
        if (ch == '\0' || ch == ' ' || ch == '\t' || ch == '\n' || ch == '\r') {
            if (!chunk.empty()) split_chunk(chunk, &out);
            chunk.clear();
            if (ch == '\0') break;
            continue;
        }
        if (ch == '-') continue;  // process_text deletes hyphens
        chunk += (ch >= 'A' && ch <= 'Z') ? (char)(ch + 32) : ch;
    }
    return out;
}

// ------------------------------------------------------------------ vectorizer
int vip_slot(const std::string& w) {
    // word_vectorizer.py VIP_dict, checked in its order.
    static const char* const loc[] = {"left", "right", "clockwise", "counterclockwise", "anticlockwise", "forward",
                                      "back", "backward", "up", "down", "straight", "curve"};
    static const char* const body[] = {"arm", "chin", "foot", "feet", "face", "hand", "mouth", "leg", "waist",
                                       "eye", "knee", "shoulder", "thigh"};
    static const char* const obj[] = {"stair", "dumbbell", "chair", "window", "floor", "car", "ball", "handrail",
                                      "baseball", "basketball"};
    static const char* const act[] = {"walk", "run", "swing", "pick", "bring", "kick", "put", "squat", "throw",
                                      "hop", "dance", "jump", "turn", "stumble", "dance", "stop", "sit", "lift",
                                      "lower", "raise", "wash", "stand", "kneel", "stroll", "rub", "bend",
                                      "balance", "flap", "jog", "shuffle", "lean", "rotate", "spin", "spread",
                                      "climb"};
    static const char* const desc[] = {"slowly", "carefully", "fast", "careful", "slow", "quickly", "happy",
                                       "angry", "sad", "happily", "angrily", "sadly"};
    for (const char* s : loc) if (w == s) return SLOT_LOC_VIP;
    for (const char* s : body) if (w == s) return SLOT_BODY_VIP;
    for (const char* s : obj) if (w == s) return SLOT_OBJ_VIP;
    for (const char* s : act) if (w == s) return SLOT_ACT_VIP;
    for (const char* s : desc) if (w == s) return SLOT_DESC_VIP;
    return -1;
}

int pos_slot(upos p) {
    switch (p) {
        case UPOS_VERB: return SLOT_VERB;
        case UPOS_NOUN: return SLOT_NOUN;
        case UPOS_DET: return SLOT_DET;
        case UPOS_ADP: return SLOT_ADP;
        case UPOS_NUM: return SLOT_NUM;
        case UPOS_AUX: return SLOT_AUX;
        case UPOS_PRON: return SLOT_PRON;
        case UPOS_ADJ: return SLOT_ADJ;
        case UPOS_ADV: return SLOT_ADV;
        default: return SLOT_OTHER;
    }
}

multiact_status caption_input(const lexicon& lx, const vocabulary& voc, const char* caption, text_input* out,
                        multiact_error* err) {
    if (!caption) return fail(err, MULTIACT_ERR_INVALID_ARG, "caption is null");
    if (voc.sos < 0 || voc.eos < 0 || voc.unk < 0)
        return fail(err, MULTIACT_ERR_MODEL, "evaluator vocabulary lacks sos/eos/unk");
    const std::vector<tagged_word> words = process_caption(lx, caption);
    if (words.empty()) return fail(err, MULTIACT_ERR_TEXT, "caption \"%.200s\" has no word (empty after processing)", caption);
    const size_t n = std::min<size_t>(words.size(), 20);  // max_text_len: the first 20 words
    out->n_tokens = (int32_t)n + 2;
    out->n_known = 0;
    out->word_idx[0] = voc.sos;
    out->slot[0] = SLOT_OTHER;
    for (size_t i = 0; i < n; i++) {
        const auto it = voc.index.find(words[i].word);
        if (it == voc.index.end()) {
            out->word_idx[i + 1] = voc.unk;
            out->slot[i + 1] = SLOT_OTHER;
            continue;
        }
        out->n_known++;
        out->word_idx[i + 1] = it->second;
        const int vip = vip_slot(words[i].word);
        out->slot[i + 1] = vip >= 0 ? vip : pos_slot(words[i].pos);
    }
    out->word_idx[n + 1] = voc.eos;
    out->slot[n + 1] = SLOT_OTHER;
    for (size_t i = n + 2; i < 22; i++) { out->word_idx[i] = voc.unk; out->slot[i] = SLOT_OTHER; }
    if (out->n_known == 0)
        return fail(err, MULTIACT_ERR_TEXT, "caption \"%.200s\" has no word in the evaluator's vocabulary", caption);
    return MULTIACT_OK;
}

}  // namespace multiact
