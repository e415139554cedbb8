// timeline_parse.cpp — reading and checking timelines (docs/timeline.md §1):
// STMC's "text # start # end # parts" lines (nv-tlabs/stmc src/stmc.py
// read_timelines / read_bodyparts) and the CLI form "START:END text".
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "timeline/timeline.h"

namespace multiact {

namespace {

const char* const k_part_names[TL_PARTS] = {"left arm", "right arm", "legs", "head", "spine"};

std::string tl_trim(const std::string& s) {
    size_t a = 0, b = s.size();
    while (a < b && std::isspace((unsigned char)s[a])) a++;
    while (b > a && std::isspace((unsigned char)s[b - 1])) b--;
    return s.substr(a, b - a);
}

std::string tl_lower(std::string s) {
    for (char& c : s) c = (char)std::tolower((unsigned char)c);
    return s;
}

// Seconds as STMC reads them: float(x); the whole field must be a number.
bool tl_parse_seconds(const std::string& field, double* out) {
    const std::string f = tl_trim(field);
    if (f.empty()) return false;
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(f.c_str(), &end);
    if (errno != 0 || end != f.c_str() + f.size() || !std::isfinite(v)) return false;
    *out = v;
    return true;
}

std::vector<std::string> tl_split(const std::string& s, char sep) {
    std::vector<std::string> out;
    size_t a = 0;
    for (;;) {
        const size_t b = s.find(sep, a);
        out.push_back(s.substr(a, b == std::string::npos ? std::string::npos : b - a));
        if (b == std::string::npos) break;
        a = b + 1;
    }
    return out;
}

std::string tl_parts_text(uint32_t parts) {
    std::string s;
    for (int p = 0; p < TL_PARTS; p++)
        if (parts & (1u << p)) s += (s.empty() ? "" : ", ") + std::string(k_part_names[p]);
    return s;
}

// Body-part fields (after the times); line > 0 names the line in messages.
multiact_status tl_read_parts(const std::vector<std::string>& fields, size_t first, const char* where, uint32_t* parts,
                           multiact_error* err) {
    uint32_t m = 0;
    for (size_t i = first; i < fields.size(); i++) {
        const std::string name = tl_trim(fields[i]);
        const uint32_t b = tl_part_from_name(name);
        if (!b)
            return fail(err, MULTIACT_ERR_INVALID_ARG,
                        "%sunknown body part '%s' (use left arm, right arm, legs, head, spine; aliases torso, neck, "
                        "left/right hand, left/right leg)",
                        where, name.c_str());
        m |= b;
    }
    *parts = m;
    return MULTIACT_OK;
}

}  // namespace

const char* tl_part_name(int32_t part) { return part >= 0 && part < TL_PARTS ? k_part_names[part] : nullptr; }

uint32_t tl_part_from_name(const std::string& raw) {
    const std::string n = tl_lower(tl_trim(raw));
    for (int p = 0; p < TL_PARTS; p++)
        if (n == k_part_names[p]) return 1u << p;
    // STMC's aliases (src/stmc.py read_bodyparts).
    if (n == "torso") return 1u << TL_SPINE;
    if (n == "neck") return 1u << TL_HEAD;
    if (n == "left hand") return 1u << TL_LEFT_ARM;
    if (n == "right hand") return 1u << TL_RIGHT_ARM;
    if (n == "left leg" || n == "right leg") return 1u << TL_LEGS;
    return 0;
}

uint32_t tl_guess_parts(const std::string& text) {
    const std::string t = " " + tl_lower(text) + " ";
    auto has = [&](const char* w) { return t.find(w) != std::string::npos; };
    uint32_t m = 0;
    if (has(" left hand") || has(" left arm")) m |= 1u << TL_LEFT_ARM;
    if (has(" right hand") || has(" right arm")) m |= 1u << TL_RIGHT_ARM;
    if (has(" hands") || has(" arms")) m |= (1u << TL_LEFT_ARM) | (1u << TL_RIGHT_ARM);
    if (has(" head ") || has(" nods")) m |= 1u << TL_HEAD;
    return m ? m : 1u << TL_LEGS;
}

multiact_status tl_add(tl_timeline* tl, const std::string& raw_text, double start_s, double end_s, uint32_t parts,
                       multiact_error* err) {
    const std::string text = tl_trim(raw_text);
    const int n = (int)tl->iv.size();
    if (n >= TL_MAX_INTERVALS)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: more than %d intervals", (int)TL_MAX_INTERVALS);
    if (text.empty()) return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline interval %d: the text is empty", n + 1);
    if (text.size() > (size_t)TL_MAX_TEXT)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline interval %d: text of %d bytes (at most %d)", n + 1,
                    (int)text.size(), (int)TL_MAX_TEXT);
    if (!std::isfinite(start_s) || !std::isfinite(end_s))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline interval '%s': start or end is not a finite number", text.c_str());
    if (start_s < 0)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline interval '%s': start %.3f s is negative", text.c_str(), start_s);
    const double max_s = TL_MAX_FRAMES / (double)MULTIACT_FPS;
    if (end_s > max_s)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline interval '%s': end %.3f s is past the longest timeline (%.0f s)",
                    text.c_str(), end_s, max_s);
    if (parts == 0 || (parts & ~TL_ALL_PARTS))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline interval '%s': body parts 0x%x (need a non-empty subset of 0x1f)",
                    text.c_str(), (unsigned)parts);
    tl_interval v;
    v.text = text;
    v.start_s = start_s;
    v.end_s = end_s;
    // int(fps * float(x)) as STMC (truncation; both are non-negative here).
    v.start = (int32_t)(MULTIACT_FPS * start_s);
    v.end = (int32_t)(MULTIACT_FPS * end_s);
    v.parts = parts;
    if (v.end <= v.start)
        return fail(err, MULTIACT_ERR_INVALID_ARG,
                    "timeline interval '%s': %.3f s to %.3f s is empty at %d fps (frames %d to %d)", text.c_str(), start_s,
                    end_s, (int)MULTIACT_FPS, (int)v.start, (int)v.end);
    for (const tl_interval& o : tl->iv) {
        const uint32_t shared = o.parts & parts;
        const int32_t a = o.start > v.start ? o.start : v.start, b = o.end < v.end ? o.end : v.end;
        if (shared && a < b)
            return fail(err, MULTIACT_ERR_INVALID_ARG,
                        "timeline: '%s' and '%s' both drive the %s from %.2f s to %.2f s (texts on one body part must not "
                        "overlap)",
                        o.text.c_str(), text.c_str(), tl_parts_text(shared).c_str(), a / (double)MULTIACT_FPS,
                        b / (double)MULTIACT_FPS);
    }
    tl->iv.push_back(v);
    return MULTIACT_OK;
}

multiact_status tl_parse_lines(tl_timeline* tl, const char* text, multiact_error* err) {
    if (!text) return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: text is null");
    const std::vector<std::string> lines = tl_split(text, '\n');
    int read = 0;
    for (size_t li = 0; li < lines.size(); li++) {
        const std::string line = tl_trim(lines[li]);
        if (line.empty() || line.compare(0, 2, "//") == 0) continue;
        char where[48];
        std::snprintf(where, sizeof where, "timeline line %d: ", (int)li + 1);
        const std::vector<std::string> f = tl_split(line, '#');
        if (f.size() < 4)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "%sexpected 'text # start # end # body part [# body part ...]', got '%s'",
                        where, line.c_str());
        double s0, s1;
        if (!tl_parse_seconds(f[1], &s0) || !tl_parse_seconds(f[2], &s1))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "%sstart '%s' / end '%s' are not numbers of seconds", where,
                        tl_trim(f[1]).c_str(), tl_trim(f[2]).c_str());
        uint32_t parts = 0;
        multiact_status st = tl_read_parts(f, 3, where, &parts, err);
        if (st != MULTIACT_OK) return st;
        if ((st = tl_add(tl, f[0], s0, s1, parts, err)) != MULTIACT_OK) {
            if (err) {  // name the line too
                char msg[sizeof err->message];
                const size_t w = std::strlen(where);
                std::memcpy(msg, where, w);
                std::memcpy(msg + w, err->message, sizeof msg - w - 1);
                msg[sizeof msg - 1] = '\0';
                std::memcpy(err->message, msg, sizeof msg);
            }
            return st;
        }
        read++;
    }
    if (read == 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: no interval (expected lines 'text # start # end # body parts')");
    return MULTIACT_OK;
}

multiact_status tl_parse_spec(tl_timeline* tl, const char* spec, multiact_error* err) {
    if (!spec) return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: spec is null");
    const std::string s = tl_trim(spec);
    const size_t colon = s.find(':');
    size_t sp = s.find_first_of(" \t");
    if (colon == std::string::npos || sp == std::string::npos || colon > sp)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: '%s' is not 'START:END text' (seconds, e.g. '0:4 a person walks')",
                    s.c_str());
    double s0, s1;
    if (!tl_parse_seconds(s.substr(0, colon), &s0) || !tl_parse_seconds(s.substr(colon + 1, sp - colon - 1), &s1))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: '%s': START:END must be numbers of seconds", s.substr(0, sp).c_str());
    const std::vector<std::string> f = tl_split(s.substr(sp + 1), '#');
    uint32_t parts = 0;
    char where[16] = "timeline: ";
    if (f.size() > 1) {
        const multiact_status st = tl_read_parts(f, 1, where, &parts, err);
        if (st != MULTIACT_OK) return st;
    } else {
        parts = tl_guess_parts(f[0]);
    }
    return tl_add(tl, f[0], s0, s1, parts, err);
}

}  // namespace multiact
