// action_detail.cpp — lexicon and rules for the action-detail candidate tokens.
#include "core/util.h"
#include "paramgate/action_detail.h"

#include <cstring>

namespace multiact {

namespace {

// Word lists (alphabetical for the reader; looked up linearly).
const char* const CLOSED[] = {
    "a", "about", "after", "again", "all", "also", "am", "an", "and", "another", "any", "are", "as", "at", "be",
    "been", "before", "being", "both", "boy", "but", "by", "can", "character", "could", "did", "do", "does", "during",
    "each", "even", "few", "figure", "for", "from", "girl", "guy", "had", "has", "have", "he", "her", "here", "hers",
    "herself", "him", "himself", "his", "how", "human", "i", "if", "in", "into", "is", "it", "its", "itself", "just",
    "lady", "like", "man", "many", "may", "me", "might", "more", "most", "much", "must", "my", "no", "not", "of", "on",
    "once", "one", "onto", "or", "other", "our", "people", "person", "same", "several", "she", "should", "so",
    "some", "somebody", "someone", "something", "still", "than", "that", "the", "their", "them", "themselves",
    "then", "there", "these", "they", "thing", "this", "those", "through", "time", "times", "to", "too", "towards",
    "toward", "until", "upon", "very", "was", "way", "were", "what", "when", "where", "which", "while", "who",
    "will", "with", "within", "without", "woman", "would", "you", "your",
};
const char* const DIRECTION[] = {
    "ahead", "anticlockwise", "around", "aside", "away", "back", "backward", "backwards", "circle", "circles",
    "clockwise", "counterclockwise", "diagonal", "diagonally", "down", "downward", "downwards", "forward",
    "forwards", "inward", "inwards", "left", "outward", "outwards", "overhead", "right", "round", "side",
    "sideways", "straight", "up", "upward", "upwards", "zigzag",
};
const char* const MANNER[] = {
    "fast", "hard", "quick", "slow", "softly", "twice",
};
const char* const NOT_MANNER_LY[] = {  // -ly words that are not adverbs of manner
    "ally", "apply", "belly", "bully", "family", "fly", "holy", "jelly", "lily", "only", "rally", "rely", "reply",
    "supply", "ugly",
};
const char* const STYLE[] = {
    "afraid", "aggressive", "angry", "ballerina", "ballet", "bent", "big", "boxer", "bouncy", "brisk", "calm",
    "careful", "casual", "cat", "cautious", "cheerful", "chicken", "clumsy", "confident", "crazy", "crouched",
    "depressed", "dizzy", "dramatic", "drunk", "drunken", "elderly", "elegant", "energetic", "excited", "exhausted",
    "exaggerated", "frightened", "funny", "gentle", "gorilla", "graceful", "happy", "heavy", "hesitant", "high",
    "hunched", "hurt", "injured", "joyful", "large", "lazy", "light", "limp", "little", "long", "loose", "low",
    "mechanical", "military", "monkey", "nervous", "ninja", "old", "penguin", "playful", "proud", "rapid",
    "relaxed", "robot", "robotic", "sad", "scared", "shy", "silly", "small", "sneaky", "soldier", "steady",
    "stealthy", "stiff", "strange", "tired", "weird", "wide", "wild", "wobbly", "wounded", "young", "zombie",
};
const char* const BODY[] = {
    "ankle", "ankles", "arm", "arms", "belly", "body", "butt", "chest", "elbow", "elbows", "face", "feet",
    "finger", "fingers", "fist", "fists", "foot", "hand", "hands", "head", "heel", "heels", "hip", "hips",
    "knee", "knees", "leg", "legs", "limbs", "neck", "palm", "palms", "shoulder", "shoulders", "spine",
    "stomach", "thumb", "toe", "toes", "torso", "waist", "wrist", "wrists",
};
const char* const VERB[] = {
    "bend", "bounce", "bow", "box", "carry", "catch", "cartwheel", "cheer", "clap", "climb", "crawl", "cross",
    "crouch", "dance", "dodge", "drink", "drop", "eat", "fall", "fight", "flap", "flip", "fold", "gallop", "get",
    "go", "golf", "grab", "hold", "hop", "hug", "jog", "juggle", "jump", "kick", "kneel", "knock", "lean", "lie",
    "lift", "limp", "look", "lower", "lunge", "march", "move", "nod", "pace", "pick", "place", "play", "point",
    "pull", "punch", "push", "put", "raise", "reach", "rest", "roll", "rotate", "rub", "run", "salute", "scratch",
    "shake", "shuffle", "sit", "skip", "slide", "sneak", "spin", "sprint", "squat", "stagger", "stand", "step",
    "stomp", "stop", "stretch", "stroll", "stumble", "sway", "sweep", "swim", "swing", "take", "throw", "tiptoe",
    "touch", "trip", "turn", "twist", "walk", "wave", "wipe", "wobble",
};
const char* const NOT_VERB_ING[] = {  // -ing words that are not actions
    "anything", "ceiling", "during", "evening", "everything", "morning", "nothing", "something", "spring",
    "string", "thing",
};

template <size_t N> bool in(const char* const (&list)[N], const std::string& w) {
    for (const char* s : list)
        if (w == s) return true;
    return false;
}

bool is_vowel(char c) { return c == 'a' || c == 'e' || c == 'i' || c == 'o' || c == 'u'; }

// The lexicon verb an inflected form comes from, or "".
bool verb_lemma(const std::string& w) {
    if (in(VERB, w)) return true;
    std::vector<std::string> c;
    if (ends_with(w, "ies")) c.push_back(w.substr(0, w.size() - 3) + "y");
    if (ends_with(w, "es")) c.push_back(w.substr(0, w.size() - 2));
    if (ends_with(w, "s")) c.push_back(w.substr(0, w.size() - 1));
    for (const char* suf : {"ing", "ed"}) {
        if (!ends_with(w, suf) || w.size() < std::strlen(suf) + 2) continue;
        const std::string b = w.substr(0, w.size() - std::strlen(suf));
        c.push_back(b);
        c.push_back(b + "e");
        if (b.size() >= 2 && b[b.size() - 1] == b[b.size() - 2] && !is_vowel(b.back()))
            c.push_back(b.substr(0, b.size() - 1));  // running -> run
        if (ends_with(b, "i")) c.push_back(b.substr(0, b.size() - 1) + "y");  // carried -> carry
    }
    for (const auto& s : c)
        if (in(VERB, s)) return true;
    return false;
}

bool is_word(const std::string& w) {
    if (w.empty()) return false;
    for (char ch : w)
        if (!((ch >= 'a' && ch <= 'z') || (unsigned char)ch >= 0x80)) return false;
    return true;
}

}  // namespace

const char* token_class_name(int32_t cls) {
    switch (cls) {
        case TOKEN_DIRECTION: return "direction";
        case TOKEN_MANNER: return "manner";
        case TOKEN_STYLE: return "style";
        case TOKEN_VERB: return "verb";
        case TOKEN_BODY: return "body";
        default: return "-";
    }
}

int32_t classify_word(const std::string& w, const std::string& prev, const std::string& prev2,
                      const std::string& next, const std::string& next2) {
    if (!is_word(w) || in(CLOSED, w)) return TOKEN_NONE;
    if (in(DIRECTION, w)) return TOKEN_DIRECTION;
    if (in(MANNER, w) || (w.size() >= 5 && ends_with(w, "ly") && !in(NOT_MANNER_LY, w))) return TOKEN_MANNER;
    // "zombie-like", "like a zombie", "like zombies": the head is the style.
    if (next == "-" && next2 == "like") return TOKEN_STYLE;
    if (prev == "like" || ((prev == "a" || prev == "an") && prev2 == "like")) return TOKEN_STYLE;
    if (in(STYLE, w) || (w.size() >= 6 && (ends_with(w, "ful") || ends_with(w, "ous")))) return TOKEN_STYLE;
    if (in(BODY, w)) return TOKEN_BODY;
    if (verb_lemma(w)) return TOKEN_VERB;
    if (w.size() >= 5 && ends_with(w, "ing") && !in(NOT_VERB_ING, w)) return TOKEN_VERB;
    return TOKEN_NONE;
}

multiact_status prompt_words(const tokenizer& tok, const char* text, std::vector<action_token>* words, multiact_error* err) {
    if (!text) return fail(err, MULTIACT_ERR_INVALID_ARG, "action tokens: null prompt");
    std::vector<int32_t> ids, widx;
    multiact_status st = tok.encode(std::string(text), true, &ids, &widx, err);
    if (st != MULTIACT_OK) return st;
    words->clear();
    for (size_t i = 0; i < ids.size(); i++) {
        if (widx[i] < 0) continue;
        const char* piece = tok.token(ids[i]);
        std::string p = piece ? piece : "";
        const bool cont = !words->empty() && words->back().word_index == widx[i];
        if (cont) {
            words->back().word += p.compare(0, 2, "##") == 0 ? p.substr(2) : p;
        } else {
            action_token a;
            a.word = p;
            a.index = (int32_t)i;
            a.word_index = widx[i];
            words->push_back(a);
        }
    }
    const size_t n = words->size();
    auto at = [&](size_t i, int d) -> std::string {
        const long j = (long)i + d;
        return j < 0 || j >= (long)n ? std::string() : (*words)[(size_t)j].word;
    };
    for (size_t i = 0; i < n; i++)
        (*words)[i].cls = classify_word((*words)[i].word, at(i, -1), at(i, -2), at(i, 1), at(i, 2));
    return MULTIACT_OK;
}

multiact_status action_tokens(const tokenizer& tok, const char* text, std::vector<action_token>* out, multiact_error* err) {
    std::vector<action_token> words;
    multiact_status st = prompt_words(tok, text, &words, err);
    if (st != MULTIACT_OK) return st;
    out->clear();
    for (int32_t cls : {TOKEN_DIRECTION, TOKEN_MANNER, TOKEN_STYLE, TOKEN_VERB, TOKEN_BODY})
        for (const auto& w : words) {
            if (w.cls != cls) continue;
            bool seen = false;
            for (const auto& o : *out) seen = seen || o.word == w.word;
            if (!seen) out->push_back(w);
        }
    return MULTIACT_OK;
}

int32_t action_detail_pick(uint64_t seed, int32_t n) {
    if (n <= 1) return 0;
    uint64_t state = seed;
    return (int32_t)(splitmix64_next(&state) % (uint64_t)n);
}

}  // namespace multiact
