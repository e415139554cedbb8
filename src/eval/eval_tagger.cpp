// eval_tagger.cpp — the lexicon-and-rules POS tagger that stands in for
// spaCy's en_core_web_sm in HumanML3D's process_text (docs/evaluator.md §6.4–6.5).
// Closed classes are listed here; open-class words get their possible classes
// from WordNet (eval_lexicon.inc) and are resolved by a few left-to-right
// context rules fitted to the shape of motion captions ("a person <verb>s …
// while <verb>ing his <adj> <noun>"). Tags follow the UPOS mapping seen in
// HumanML3D's texts (his/DET, is/AUX, before/ADP, while/SCONJ, something/PRON).
#include <cstring>

#include "core/util.h"
#include "eval/eval_text.h"

namespace multiact {

namespace {

enum : unsigned { C_N = 1, C_V = 2, C_A = 4, C_R = 8 };

struct closed_entry { const char* w; upos p; };

// Unambiguous closed-class words.
const closed_entry k_closed[] = {
    {"a", UPOS_DET}, {"an", UPOS_DET}, {"the", UPOS_DET}, {"this", UPOS_DET}, {"these", UPOS_DET},
    {"those", UPOS_DET}, {"each", UPOS_DET}, {"every", UPOS_DET}, {"some", UPOS_DET}, {"any", UPOS_DET},
    {"no", UPOS_DET}, {"all", UPOS_DET}, {"both", UPOS_DET}, {"another", UPOS_DET}, {"either", UPOS_DET},
    {"neither", UPOS_DET}, {"his", UPOS_DET}, {"their", UPOS_DET}, {"its", UPOS_DET}, {"my", UPOS_DET},
    {"your", UPOS_DET}, {"our", UPOS_DET}, {"whose", UPOS_DET},
    {"he", UPOS_PRON}, {"she", UPOS_PRON}, {"it", UPOS_PRON}, {"they", UPOS_PRON}, {"him", UPOS_PRON},
    {"them", UPOS_PRON}, {"himself", UPOS_PRON}, {"herself", UPOS_PRON}, {"itself", UPOS_PRON},
    {"themselves", UPOS_PRON}, {"someone", UPOS_PRON}, {"something", UPOS_PRON}, {"somebody", UPOS_PRON},
    {"anyone", UPOS_PRON}, {"anything", UPOS_PRON}, {"everything", UPOS_PRON}, {"everyone", UPOS_PRON},
    {"everybody", UPOS_PRON}, {"nothing", UPOS_PRON}, {"nobody", UPOS_PRON}, {"who", UPOS_PRON},
    {"what", UPOS_PRON}, {"i", UPOS_PRON}, {"me", UPOS_PRON}, {"you", UPOS_PRON}, {"we", UPOS_PRON},
    {"us", UPOS_PRON}, {"myself", UPOS_PRON}, {"yourself", UPOS_PRON}, {"there", UPOS_PRON},
    {"is", UPOS_AUX}, {"are", UPOS_AUX}, {"was", UPOS_AUX}, {"were", UPOS_AUX}, {"be", UPOS_AUX},
    {"been", UPOS_AUX}, {"being", UPOS_AUX}, {"am", UPOS_AUX}, {"can", UPOS_AUX}, {"could", UPOS_AUX},
    {"will", UPOS_AUX}, {"would", UPOS_AUX}, {"shall", UPOS_AUX}, {"should", UPOS_AUX}, {"may", UPOS_AUX},
    {"might", UPOS_AUX}, {"must", UPOS_AUX}, {"ca", UPOS_AUX}, {"wo", UPOS_AUX},
    {"and", UPOS_CCONJ}, {"or", UPOS_CCONJ}, {"but", UPOS_CCONJ}, {"nor", UPOS_CCONJ}, {"yet", UPOS_CCONJ},
    {"plus", UPOS_CCONJ},
    {"while", UPOS_SCONJ}, {"as", UPOS_SCONJ}, {"if", UPOS_SCONJ}, {"because", UPOS_SCONJ},
    {"although", UPOS_SCONJ}, {"though", UPOS_SCONJ}, {"unless", UPOS_SCONJ}, {"whereas", UPOS_SCONJ},
    {"whether", UPOS_SCONJ},
    {"not", UPOS_PART},
    {"with", UPOS_ADP}, {"of", UPOS_ADP}, {"from", UPOS_ADP}, {"into", UPOS_ADP}, {"onto", UPOS_ADP},
    {"at", UPOS_ADP}, {"for", UPOS_ADP}, {"toward", UPOS_ADP}, {"towards", UPOS_ADP}, {"before", UPOS_ADP},
    {"after", UPOS_ADP}, {"without", UPOS_ADP}, {"between", UPOS_ADP}, {"against", UPOS_ADP},
    {"upon", UPOS_ADP}, {"within", UPOS_ADP}, {"like", UPOS_ADP}, {"than", UPOS_ADP}, {"until", UPOS_ADP},
    {"during", UPOS_ADP}, {"via", UPOS_ADP}, {"per", UPOS_ADP}, {"beside", UPOS_ADP}, {"besides", UPOS_ADP},
    {"amongst", UPOS_ADP}, {"among", UPOS_ADP}, {"in", UPOS_ADP}, {"on", UPOS_ADP}, {"by", UPOS_ADP},
    {"then", UPOS_ADV}, {"also", UPOS_ADV}, {"again", UPOS_ADV}, {"very", UPOS_ADV}, {"just", UPOS_ADV},
    {"so", UPOS_ADV}, {"too", UPOS_ADV}, {"once", UPOS_ADV}, {"twice", UPOS_ADV}, {"thrice", UPOS_ADV},
    {"here", UPOS_ADV}, {"how", UPOS_ADV}, {"where", UPOS_ADV}, {"when", UPOS_ADV}, {"forward", UPOS_ADV},
    {"forwards", UPOS_ADV}, {"backward", UPOS_ADV}, {"backwards", UPOS_ADV}, {"away", UPOS_ADV},
    {"aside", UPOS_ADV}, {"apart", UPOS_ADV}, {"together", UPOS_ADV}, {"sideways", UPOS_ADV},
    {"clockwise", UPOS_ADV}, {"counterclockwise", UPOS_ADV}, {"anticlockwise", UPOS_ADV},
    {"zero", UPOS_NUM}, {"one", UPOS_NUM}, {"two", UPOS_NUM}, {"three", UPOS_NUM}, {"four", UPOS_NUM},
    {"five", UPOS_NUM}, {"six", UPOS_NUM}, {"seven", UPOS_NUM}, {"eight", UPOS_NUM}, {"nine", UPOS_NUM},
    {"ten", UPOS_NUM}, {"eleven", UPOS_NUM}, {"twelve", UPOS_NUM}, {"thirteen", UPOS_NUM},
    {"fourteen", UPOS_NUM}, {"fifteen", UPOS_NUM}, {"sixteen", UPOS_NUM}, {"seventeen", UPOS_NUM},
    {"eighteen", UPOS_NUM}, {"nineteen", UPOS_NUM}, {"twenty", UPOS_NUM}, {"thirty", UPOS_NUM},
    {"forty", UPOS_NUM}, {"fifty", UPOS_NUM}, {"sixty", UPOS_NUM}, {"seventy", UPOS_NUM}, {"eighty", UPOS_NUM},
    {"ninety", UPOS_NUM}, {"hundred", UPOS_NUM}, {"thousand", UPOS_NUM},
};

// Words tagged by context below rather than by the table.
const char* const k_particles[] = {"up", "down", "around", "over", "out", "off", "along", "across", "through",
                                   "behind", "inside", "outside", "about", "near", "past", "above", "below",
                                   "under", "underneath", "beneath", "round", "throughout", "alongside"};
const char* const k_ambiguous[] = {"to", "that", "her", "which", "has", "have", "had", "do", "does", "did",
                                   "left", "right", "back"};

bool in_list(const std::string& w, const char* const* list, size_t n) {
    for (size_t i = 0; i < n; i++) if (w == list[i]) return true;
    return false;
}
#define IN_LIST(w, arr) in_list((w), (arr), sizeof(arr) / sizeof((arr)[0]))

bool closed_tag(const std::string& w, upos* p) {
    for (const auto& e : k_closed) if (w == e.w) { *p = e.p; return true; }
    return false;
}
bool is_contextual(const std::string& w) { return IN_LIST(w, k_particles) || IN_LIST(w, k_ambiguous); }
bool is_open(const std::string& w) { upos p; return !closed_tag(w, &p) && !is_contextual(w); }

// Inflection class of a verb form: 0 base, 1 -s, 2 -ed / irregular past, 3 -ing.
int inflection(const std::string& w, const std::string& lemma) {
    if (lemma == w) return 0;
    if (ends_with(w, "ing")) return 3;
    if (ends_with(w, "s")) return 1;
    return 2;
}

struct word_info {
    unsigned cls = 0, dom = 0;
    std::string vlemma;
    bool verbish = false, nounish = false, adjish = false, advish = false;
};

word_info info(const lexicon& lx, const std::string& w) {
    word_info r;
    r.cls = lx.classes(w, &r.dom);
    r.vlemma = lemmatize(lx, w, UPOS_VERB);
    r.verbish = (r.cls & C_V) || (lx.classes(r.vlemma) & C_V);
    r.nounish = (r.cls & C_N) || (lx.classes(lemmatize(lx, w, UPOS_NOUN)) & C_N) || r.cls == 0;
    r.adjish = (r.cls & C_A) != 0;
    r.advish = (r.cls & C_R) != 0;
    return r;
}

}  // namespace

std::vector<tagged_word> process_caption(const lexicon& lx, const char* caption) {
    const std::vector<std::string> w = caption_words(caption);
    const size_t n = w.size();
    std::vector<upos> t(n, UPOS_X);
    // Does an open noun phrase (or a determiner/pronoun/number) start at i?
    auto np_at = [&](size_t i) {
        if (i >= n) return false;
        upos p;
        if (closed_tag(w[i], &p)) return p == UPOS_DET || p == UPOS_PRON || p == UPOS_NUM;
        if (w[i] == "her" || w[i] == "that" || w[i] == "left" || w[i] == "right" || w[i] == "back") return true;
        if (!is_open(w[i])) return false;
        const word_info f = info(lx, w[i]);
        return f.nounish || f.adjish;
    };
    auto noun_at = [&](size_t i) {
        if (i >= n || !is_open(w[i])) return false;
        const word_info f = info(lx, w[i]);
        return f.nounish && !(ends_with(w[i], "ly") && f.advish) && !(f.dom == C_R);
    };
    bool subject = false, finite = false;
    int last_infl = -1;
    for (size_t i = 0; i < n; i++) {
        const std::string& x = w[i];
        const upos pt = i > 0 ? t[i - 1] : UPOS_X;
        upos p;
        if (closed_tag(x, &p)) {
            t[i] = p;
            if (p == UPOS_PRON && !finite) subject = true;
            if (p == UPOS_SCONJ) { subject = false; finite = false; }
            if (p == UPOS_CCONJ || x == "then") finite = false;
            continue;
        }
        if (x == "to") {
            const bool verb_next = i + 1 < n && is_open(w[i + 1]) && info(lx, w[i + 1]).verbish &&
                                   !(info(lx, w[i + 1]).dom == C_N && !(info(lx, w[i + 1]).cls & C_V)) &&
                                   w[i + 1] != "side" && w[i + 1] != "front";
            t[i] = verb_next ? UPOS_PART : UPOS_ADP;
            continue;
        }
        if (x == "that") {
            upos q;
            if (i + 1 < n && closed_tag(w[i + 1], &q) && (q == UPOS_DET || q == UPOS_PRON)) t[i] = UPOS_SCONJ;
            else if (noun_at(i + 1)) t[i] = UPOS_DET;
            else t[i] = UPOS_PRON;
            continue;
        }
        if (x == "her" || x == "which") {
            t[i] = (noun_at(i + 1) || (i + 1 < n && (w[i + 1] == "left" || w[i + 1] == "right"))) ? UPOS_DET
                                                                                                   : UPOS_PRON;
            continue;
        }
        if (x == "has" || x == "have" || x == "had" || x == "do" || x == "does" || x == "did") {
            bool aux = false;
            if (i + 1 < n) {
                const std::string& y = w[i + 1];
                if (y == "not") aux = true;
                else if (is_open(y)) {
                    const word_info f = info(lx, y);
                    aux = f.verbish && inflection(y, f.vlemma) >= (x[0] == 'h' ? 2 : 0) &&
                          (x[0] == 'h' || inflection(y, f.vlemma) == 0) && !(f.dom == C_N && x[0] != 'h');
                }
            }
            t[i] = aux ? UPOS_AUX : UPOS_VERB;
            if (!aux && subject) { finite = true; last_infl = x == "has" || x == "does" ? 1 : 0; }
            continue;
        }
        if (IN_LIST(x, k_particles)) {
            t[i] = np_at(i + 1) ? UPOS_ADP : UPOS_ADV;
            continue;
        }
        if (x == "left" || x == "right" || x == "back") {
            if (noun_at(i + 1) && x != "back") t[i] = UPOS_ADJ;
            else if (pt == UPOS_DET || pt == UPOS_ADJ) t[i] = UPOS_NOUN;
            else if (x == "left" && subject && !finite) { t[i] = UPOS_VERB; finite = true; last_infl = 2; }
            else t[i] = UPOS_ADV;
            continue;
        }
        // Open-class words.
        const word_info f = info(lx, x);
        const int infl = f.verbish ? inflection(x, f.vlemma) : -1;
        upos r;
        const bool next_noun = noun_at(i + 1);
        if (ends_with(x, "ly") && f.advish) {
            r = UPOS_ADV;
        } else if (pt == UPOS_PART && f.verbish) {
            r = UPOS_VERB;
        } else if (pt == UPOS_AUX && f.verbish && infl >= 2) {
            r = UPOS_VERB;
        } else if (pt == UPOS_AUX && f.adjish) {
            r = UPOS_ADJ;
        } else if (pt == UPOS_DET || pt == UPOS_ADJ || pt == UPOS_NUM) {
            r = (f.adjish && next_noun && f.dom != C_N) || (f.adjish && f.dom == C_A && next_noun) ? UPOS_ADJ
                                                                                                      : UPOS_NOUN;
        } else if (f.verbish && infl == 3 && !(f.cls & C_N && !(f.cls & C_V) && f.vlemma == x)) {
            r = UPOS_VERB;
        } else if (f.verbish && infl == 2 && subject && !finite) {
            r = UPOS_VERB;
            finite = true;
            last_infl = 2;
        } else if (f.verbish && infl == 2) {
            r = UPOS_VERB;
        } else if (f.verbish && subject && !finite && infl <= 1 && !(f.dom == C_R)) {
            r = UPOS_VERB;
            finite = true;
            last_infl = infl;
        } else if (f.verbish && (pt == UPOS_CCONJ || pt == UPOS_ADV) && subject && infl == last_infl &&
                   infl >= 1) {
            r = UPOS_VERB;
            finite = true;
        } else if (f.advish && (f.dom == C_R || ((pt == UPOS_VERB || pt == UPOS_ADV) && !next_noun))) {
            r = UPOS_ADV;
        } else if (pt == UPOS_CCONJ && i >= 2 && t[i - 2] == UPOS_NOUN && f.nounish) {
            r = UPOS_NOUN;
        } else if (pt == UPOS_CCONJ && i >= 2 && t[i - 2] == UPOS_ADJ && f.adjish) {
            r = UPOS_ADJ;
        } else if (f.adjish && next_noun && !(f.dom == C_N)) {
            r = UPOS_ADJ;
        } else if (f.adjish && f.dom == C_A) {
            r = UPOS_ADJ;
        } else if (i == 0 && f.verbish && (i + 1 >= n || !is_open(w[i + 1]))) {
            r = UPOS_VERB;  // an imperative ("walk forward")
            finite = true;
            subject = true;
            last_infl = infl;
        } else if (f.nounish) {
            r = UPOS_NOUN;
        } else if (f.verbish) {
            r = UPOS_VERB;
        } else {
            r = UPOS_NOUN;
        }
        if (r == UPOS_NOUN && !finite) subject = true;
        t[i] = r;
    }
    std::vector<tagged_word> out(n);
    for (size_t i = 0; i < n; i++) {
        out[i].text = w[i];
        out[i].pos = t[i];
        out[i].word = ((t[i] == UPOS_NOUN || t[i] == UPOS_VERB) && w[i] != "left") ? lemmatize(lx, w[i], t[i]) : w[i];
    }
    return out;
}

}  // namespace multiact
