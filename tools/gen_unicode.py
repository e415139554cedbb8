#!/usr/bin/env python3
"""gen_unicode.py — writes src/text/unicode_data.h and src/text/unicode_data.cpp, the Unicode
tables the tokenizer needs to behave exactly as Hugging Face's BertTokenizerFast
(the Rust `tokenizers` crate, 0.23.x, as shipped in the npm package `tokenizers`
0.23.2). Each property is taken from the data the Rust code itself uses
(docs/backbone.md §4.2):

* control (Cc, Cf, Co), non-spacing mark (Mn) and punctuation (P*): the crate
  unicode_categories 0.1.1 (`unicode_categories = "0.1"` in tokenizers' Cargo.toml),
  read from Debian's librust-unicode-categories-dev: src/tables.rs, plus the three
  private-use ranges its lib.rs matches explicitly. Its tables predate Unicode 9,
  so newer characters are not in them, exactly as in the Rust build.
* NFD decompositions and canonical combining classes: the crate
  unicode-normalization-alignments 0.1.12, whose tables are Unicode 9.0.0
  (UNICODE_VERSION = (9, 0, 0) in its src/tables.rs). Generated from Debian's
  unicode-data (UCD 15.0.0) UnicodeData.txt restricted by DerivedAge.txt to
  characters assigned by 9.0; both properties are immutable once assigned
  (Unicode normalization stability policy), so this equals the 9.0.0 data.
* lowercase (`char::to_lowercase`) and White_Space (`char::is_whitespace`): Rust's
  core library. The npm binary was built by rustc 1.98.0, whose tables are
  Unicode 17.0.0; Node's ICU (process.versions.unicode must be "17.0") provides the
  same version here: per code point String.toLowerCase() (full default mapping,
  no context applies to a lone character) and /\\p{White_Space}/u.

test/test_tokenizer.cpp checks the result against the npm binary for every code
point. Needs: apt-get install librust-unicode-categories-dev unicode-data nodejs.

usage: /usr/bin/python3 tools/gen_unicode.py [--out src/text]
"""
import argparse
import json
import os
import re
import subprocess

UCAT = "/usr/share/cargo/registry/unicode_categories-0.1.1/src"
UCD = "/usr/share/unicode"
NFD_VERSION = (9, 0)
RUST_UNICODE = "17.0"
# bert.rs is_chinese_char (note 0x2B920, not Python's 0x2B820).
CJK = [(0x4E00, 0x9FFF), (0x3400, 0x4DBF), (0x20000, 0x2A6DF), (0x2A700, 0x2B73F),
       (0x2B740, 0x2B81F), (0x2B920, 0x2CEAF), (0xF900, 0xFAFF), (0x2F800, 0x2FA1F)]
ASCII_PUNCT = [(33, 47), (58, 64), (91, 96), (123, 126)]


def ucat_table(text, name):
    m = re.search(r"pub static %s : &'static \[char\] = &\[(.*?)\];" % name, text, re.S)
    if not m:
        raise SystemExit("table %s not found in %s/tables.rs" % (name, UCAT))
    return {int(x, 16) for x in re.findall(r"\\u\{([0-9A-Fa-f]+)\}", m.group(1))}


def ucat_sets():
    tables = open(os.path.join(UCAT, "tables.rs"), encoding="utf-8").read()
    lib = open(os.path.join(UCAT, "lib.rs"), encoding="utf-8").read()
    other = ucat_table(tables, "OTHER_CONTROL") | ucat_table(tables, "OTHER_FORMAT")
    other |= ucat_table(tables, "OTHER_PRIVATE_USE")
    body = re.search(r"fn is_other_private_use\(self\) -> bool \{(.*?)\n    \}", lib, re.S).group(1)
    pua = re.findall(r"'\\u\{([0-9A-F]+)\}'\.\.\.'\\u\{([0-9A-F]+)\}'", body)
    if len(pua) != 3:
        raise SystemExit("unexpected is_other_private_use in lib.rs")
    for a, b in pua:
        other |= set(range(int(a, 16), int(b, 16) + 1))
    punct = set()
    for n in ["CONNECTOR", "DASH", "CLOSE", "FINAL_QUOTE", "INITIAL_QUOTE", "OTHER", "OPEN"]:
        punct |= ucat_table(tables, "PUNCTUATION_" + n)
    mn = ucat_table(tables, "MARK_NONSPACING")
    return other, punct, mn


def ucd_nfd():
    age = {}
    for line in open(os.path.join(UCD, "DerivedAge.txt"), encoding="utf-8"):
        line = line.split("#")[0].strip()
        if not line:
            continue
        r, v = [x.strip() for x in line.split(";")]
        a, _, b = r.partition("..")
        ver = tuple(int(x) for x in v.split("."))
        for c in range(int(a, 16), int(b or a, 16) + 1):
            age[c] = ver
    decomp, ccc = {}, {}
    for line in open(os.path.join(UCD, "UnicodeData.txt"), encoding="utf-8"):
        f = line.split(";")
        c = int(f[0], 16)
        if age.get(c, (99,)) > NFD_VERSION:
            continue
        if f[3] != "0":
            ccc[c] = int(f[3])
        if f[5] and not f[5].startswith("<"):
            decomp[c] = [int(x, 16) for x in f[5].split()]

    def full(c):
        if c not in decomp:
            return [c]
        out = []
        for x in decomp[c]:
            out += full(x)
        return out
    return {c: full(c) for c in decomp}, ccc


def node_case_space():
    js = r"""
const out = {unicode: process.versions.unicode, lower: [], space: []};
for (let c = 0; c <= 0x10ffff; c++) {
  if (c >= 0xd800 && c <= 0xdfff) continue;
  const s = String.fromCodePoint(c), l = s.toLowerCase();
  if (l !== s) out.lower.push([c, Array.from(l).map((x) => x.codePointAt(0))]);
  if (/\p{White_Space}/u.test(s)) out.space.push(c);
}
console.log(JSON.stringify(out));
"""
    res = json.loads(subprocess.run(["node", "-e", js], check=True, capture_output=True, text=True).stdout)
    if res["unicode"] != RUST_UNICODE:
        raise SystemExit("node's ICU is Unicode %s; need %s (rustc 1.98's)" % (res["unicode"], RUST_UNICODE))
    return {c: l for c, l in res["lower"]}, set(res["space"])


def ranges(cps):
    out = []
    for c in sorted(cps):
        if out and out[-1][1] == c - 1:
            out[-1][1] = c
        else:
            out.append([c, c])
    return out


def lower_runs(single):
    """Runs lo..hi step `stride` (1 or 2) whose members all map to c + delta."""
    runs = []
    for c in sorted(single):
        d = single[c] - c
        if runs:
            lo, hi, delta, stride = runs[-1]
            if delta == d and c - hi in (1, 2) and (stride == 0 or c - hi == stride):
                runs[-1] = [lo, c, delta, c - hi]
                continue
        runs.append([c, c, d, 0])
    return [[lo, hi, d, s or 1] for lo, hi, d, s in runs]


def emit_ranges(name, rs, comment):
    lines = ["// %s (%d ranges)" % (comment, len(rs)), "const range %s[] = {" % name]
    row = []
    for a, b in rs:
        row.append("{0x%X, 0x%X}," % (a, b))
        if len(row) == 6:
            lines.append("    " + " ".join(row))
            row = []
    if row:
        lines.append("    " + " ".join(row))
    lines.append("};")
    return "\n".join(lines)


HEADER = """// unicode_data.h — GENERATED by tools/gen_unicode.py; do not edit.
// Character properties exactly as Hugging Face tokenizers 0.23 (Rust) sees them:
// control/punctuation/Mn from the crate unicode_categories 0.1.1, NFD + combining
// classes from unicode-normalization-alignments 0.1.12 (Unicode 9.0.0), lowercase
// and White_Space from Rust 1.98's core (Unicode 17.0.0). See the script for why.
#pragma once

#include <cstdint>

namespace multiact {
namespace uni {

constexpr int kMaxDecomp = %(maxd)d;  // longest full canonical decomposition
constexpr int kMaxLower  = %(maxl)d;  // longest lowercase mapping

// BertNormalizer clean_text: dropped (U+0000, U+FFFD, Cc/Cf/Co except \\t \\n \\r).
bool is_drop(uint32_t c);
// \\t, \\n, \\r or Rust char::is_whitespace (White_Space).
bool is_space(uint32_t c);
// ASCII punctuation ranges or a P* category.
bool is_punct(uint32_t c);
// Mn (non-spacing mark): removed after NFD.
bool is_mn(uint32_t c);
// bert.rs is_chinese_char ranges.
bool is_cjk(uint32_t c);
// Canonical combining class (0 for starters and unknown characters).
uint8_t ccc(uint32_t c);
// Full canonical decomposition into out (kMaxDecomp slots); returns the count (1 = none).
int nfd(uint32_t c, uint32_t* out);
// char::to_lowercase into out (kMaxLower slots); returns the count.
int lower(uint32_t c, uint32_t* out);

}  // namespace uni
}  // namespace multiact
"""

LOOKUPS = r"""
template <size_t N>
bool in(const range (&t)[N], uint32_t c) {
    size_t lo = 0, hi = N;
    while (lo < hi) {
        const size_t mid = (lo + hi) / 2;
        if (c < t[mid].lo) hi = mid;
        else if (c > t[mid].hi) lo = mid + 1;
        else return true;
    }
    return false;
}

}  // namespace

bool is_drop(uint32_t c) { return in(k_drop, c); }
bool is_space(uint32_t c) { return in(k_space, c); }
bool is_punct(uint32_t c) { return in(k_punct, c); }
bool is_mn(uint32_t c) { return in(k_mn, c); }
bool is_cjk(uint32_t c) { return in(k_cjk, c); }

uint8_t ccc(uint32_t c) {
    size_t lo = 0, hi = sizeof(k_ccc) / sizeof(k_ccc[0]);
    while (lo < hi) {
        const size_t mid = (lo + hi) / 2;
        if (c < k_ccc[mid].lo) hi = mid;
        else if (c > k_ccc[mid].hi) lo = mid + 1;
        else return k_ccc[mid].val;
    }
    return 0;
}

int nfd(uint32_t c, uint32_t* out) {
    // Hangul syllables decompose algorithmically (Unicode §3.12).
    if (c >= 0xAC00 && c <= 0xD7A3) {
        const uint32_t s = c - 0xAC00, t = s % 28;
        out[0] = 0x1100 + s / 588;
        out[1] = 0x1161 + (s % 588) / 28;
        if (t == 0) return 2;
        out[2] = 0x11A7 + t;
        return 3;
    }
    size_t lo = 0, hi = sizeof(k_nfd) / sizeof(k_nfd[0]);
    while (lo < hi) {
        const size_t mid = (lo + hi) / 2;
        if (c < k_nfd[mid].cp) hi = mid;
        else if (c > k_nfd[mid].cp) lo = mid + 1;
        else {
            for (int i = 0; i < k_nfd[mid].len; i++) out[i] = k_nfd_pool[k_nfd[mid].off + i];
            return k_nfd[mid].len;
        }
    }
    out[0] = c;
    return 1;
}

int lower(uint32_t c, uint32_t* out) {
    for (const lower_multi& m : k_lower_multi) {
        if (m.cp == c) {
            for (int i = 0; i < m.len; i++) out[i] = m.to[i];
            return m.len;
        }
    }
    size_t lo = 0, hi = sizeof(k_lower) / sizeof(k_lower[0]);
    while (lo < hi) {
        const size_t mid = (lo + hi) / 2;
        const lower_run& r = k_lower[mid];
        if (c < r.lo) hi = mid;
        else if (c > r.hi) lo = mid + 1;
        else {
            out[0] = (c - r.lo) % r.stride == 0 ? (uint32_t)((int32_t)c + r.delta) : c;
            return 1;
        }
    }
    out[0] = c;
    return 1;
}

}  // namespace uni
}  // namespace multiact
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "src", "text"))
    args = ap.parse_args()

    other, punct, mn = ucat_sets()
    decomp, ccc = ucd_nfd()
    lower, space = node_case_space()

    drop = ({0, 0xFFFD} | other) - {9, 10, 13}
    space |= {9, 10, 13}
    for a, b in ASCII_PUNCT:
        punct |= set(range(a, b + 1))
    single = {c: l[0] for c, l in lower.items() if len(l) == 1}
    multi = {c: l for c, l in lower.items() if len(l) > 1}
    runs = lower_runs(single)
    maxd = max(max(len(v) for v in decomp.values()), 3)
    maxl = max([1] + [len(v) for v in multi.values()])

    ccc_runs = []
    for c in sorted(ccc):
        if ccc_runs and ccc_runs[-1][1] == c - 1 and ccc_runs[-1][2] == ccc[c]:
            ccc_runs[-1][1] = c
        else:
            ccc_runs.append([c, c, ccc[c]])

    src = ["// unicode_data.cpp — GENERATED by tools/gen_unicode.py; do not edit.",
           '#include "unicode_data.h"', "", "#include <cstddef>", "",
           "namespace multiact {", "namespace uni {", "namespace {", "",
           "struct range { uint32_t lo, hi; };",
           "struct ccc_run { uint32_t lo, hi; uint8_t val; };",
           "struct nfd_entry { uint32_t cp; uint16_t off; uint8_t len; };",
           "struct lower_run { uint32_t lo, hi; int32_t delta; uint32_t stride; };",
           "struct lower_multi { uint32_t cp; int len; uint32_t to[%d]; };" % maxl, ""]
    src.append(emit_ranges("k_drop", ranges(drop), "U+0000, U+FFFD, Cc Cf Co (unicode_categories 0.1.1) minus \\t\\n\\r"))
    src.append(emit_ranges("k_space", ranges(space), "White_Space (Unicode 17.0) plus \\t\\n\\r"))
    src.append(emit_ranges("k_punct", ranges(punct), "ASCII punctuation, P* (unicode_categories 0.1.1)"))
    src.append(emit_ranges("k_mn", ranges(mn), "Mn (unicode_categories 0.1.1)"))
    src.append(emit_ranges("k_cjk", sorted(CJK), "bert.rs is_chinese_char"))
    src.append("// canonical combining class != 0 (Unicode 9.0.0), %d runs" % len(ccc_runs))
    src.append("const ccc_run k_ccc[] = {")
    for i in range(0, len(ccc_runs), 5):
        src.append("    " + " ".join("{0x%X, 0x%X, %d}," % tuple(r) for r in ccc_runs[i:i + 5]))
    src.append("};")
    pool, entries = [], []
    for c in sorted(decomp):
        entries.append((c, len(pool), len(decomp[c])))
        pool += decomp[c]
    assert len(pool) < 65536
    src.append("// full canonical decompositions (Unicode 9.0.0), %d entries" % len(entries))
    src.append("const uint32_t k_nfd_pool[] = {")
    for i in range(0, len(pool), 10):
        src.append("    " + " ".join("0x%X," % x for x in pool[i:i + 10]))
    src.append("};")
    src.append("const nfd_entry k_nfd[] = {")
    for i in range(0, len(entries), 5):
        src.append("    " + " ".join("{0x%X, %d, %d}," % e for e in entries[i:i + 5]))
    src.append("};")
    src.append("// char::to_lowercase (Unicode 17.0.0): runs lo..hi, every stride-th maps to c + delta")
    src.append("const lower_run k_lower[] = {")
    for i in range(0, len(runs), 4):
        src.append("    " + " ".join("{0x%X, 0x%X, %d, %d}," % tuple(r) for r in runs[i:i + 4]))
    src.append("};")
    src.append("const lower_multi k_lower_multi[] = {")
    for c in sorted(multi):
        to = multi[c] + [0] * (maxl - len(multi[c]))
        src.append("    {0x%X, %d, {%s}}," % (c, len(multi[c]), ", ".join("0x%X" % x for x in to)))
    src.append("};")
    text = "\n".join(src) + "\n" + LOOKUPS

    with open(os.path.join(args.out, "unicode_data.h"), "w", encoding="utf-8") as f:
        f.write(HEADER % {"maxd": maxd, "maxl": maxl})
    with open(os.path.join(args.out, "unicode_data.cpp"), "w", encoding="utf-8") as f:
        f.write(text)
    print("unicode_data: %d drop, %d space, %d punct, %d mn ranges; %d nfd, %d ccc runs, %d lower runs"
          % (len(ranges(drop)), len(ranges(space)), len(ranges(punct)), len(ranges(mn)),
             len(entries), len(ccc_runs), len(runs)))


if __name__ == "__main__":
    main()
