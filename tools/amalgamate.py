#!/usr/bin/env python3
"""Writes the single-file distribution dist/multiact.hpp (docs/distribution.md).

Layout (stb style):
  1. multiact.hpp as it is (C API + C++ part), under an include guard in place of
     its #pragma once: usable alone, like the installed header.
  2. #if defined(MULTIACT_IMPLEMENTATION): every src/**/*.cpp, in the folder order
     of docs/README.md (core, cpu, io, text, model, guide, eval, paramgate, api),
     with each internal #include "..." replaced by the file's text.

Internal headers all use #pragma once. A header first reached outside any #if is
written there once and its later #include lines are dropped; one first reached
inside an #if (e.g. cpu/vec.h under #if MULTIACT_BUILD_AVX2) is written with an
include guard at every such place until one reached outside any #if, so each
configuration sees it once. #include "multiact.hpp" is dropped (part 1 is above).

All .cpp files share one translation unit, so:
  * macros a .cpp defines are #undef'd after it;
  * names with internal linkage (static, anonymous namespace) must differ between
    files; `--check-names` lists clashes (it needs nm and the objects of a -O0
    build, see mk/single.mk). src/cpu's per-ISA files are renamed here, one
    #define per name around the file (RENAME below), since src/cpu is not edited
    for this.

Only the Python standard library is used.
"""
import argparse
import os
import re
import subprocess
import sys

FOLDERS = ["core", "cpu", "io", "text", "model", "guide", "eval", "paramgate", "timeline", "api"]

# Names with internal linkage defined in more than one per-ISA file: renamed for
# the span of the file (a #define before it, an #undef after it). Found with
# --check-names; every entry is a function of that file's anonymous namespace.
RENAME = {
    # The C++ part of multiact.hpp declares multiact::evaluator (an owner of
    # multiact_evaluator*), visible in the single file; the runtime's struct of the
    # same name is written there as multiact::t2m_evaluator.
    "src/eval/evaluator.h": {"evaluator": "t2m_evaluator"},
    "src/eval/evaluator.cpp": {"evaluator": "t2m_evaluator"},
    "src/eval/eval_api.cpp": {"evaluator": "t2m_evaluator"},
}

# Per-ISA files: names they declare for themselves (anonymous namespace, static,
# namespace-scope aliases and constants) that another per-ISA file declares too
# get the file's ISA as a suffix (V -> V_avx512), found by file_local_names().
PER_ISA = re.compile(r"^src/cpu/isa_(\w+)\.cpp$")

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*(//.*)?$')
COND_OPEN = re.compile(r"^\s*#\s*(if|ifdef|ifndef)\b")
COND_ELSE = re.compile(r"^\s*#\s*(else|elif)\b")
COND_CLOSE = re.compile(r"^\s*#\s*endif\b")
PRAGMA_ONCE = re.compile(r"^\s*#\s*pragma\s+once\s*$")
DEFINE = re.compile(r"^\s*#\s*define\s+([A-Za-z_][A-Za-z_0-9]*)")


def rename_tokens(lines, mapping):
    """lines with every identifier in mapping replaced, outside comments and literals."""
    if not mapping:
        return lines
    word = re.compile(r"\b(%s)\b" % "|".join(re.escape(k) for k in sorted(mapping)))
    out, in_block = [], False
    for line in lines:
        parts, i, start, n = [], 0, 0, len(line)
        while i < n:
            if in_block:
                j = line.find("*/", i)
                if j < 0:
                    i = n
                    break
                i = j + 2
                in_block = False
                parts.append(line[start:i])
                start = i
                continue
            c = line[i]
            if c in "\"'/" and not (c == "/" and line[i + 1:i + 2] not in ("/", "*")):
                parts.append(word.sub(lambda m: mapping[m.group(1)], line[start:i]))
                start = i
                if c == "/" and line[i + 1] == "/":
                    i = n
                elif c == "/":
                    in_block = True
                    i += 2
                    continue
                else:  # a literal: up to the unescaped closing quote
                    i += 1
                    while i < n and line[i] != c:
                        i += 2 if line[i] == "\\" else 1
                    i += 1
                parts.append(line[start:i])
                start = i
                continue
            i += 1
        rest = line[start:]
        parts.append(rest if in_block else word.sub(lambda m: mapping[m.group(1)], rest))
        out.append("".join(parts))
    return out


NOT_NAMES = {"if", "for", "while", "switch", "return", "sizeof", "decltype", "alignas", "static_assert"}


def file_local_names(lines):
    """Names a .cpp declares at column 0 inside an anonymous namespace, or as
    static, constexpr or a type alias anywhere: a small heuristic for the
    per-ISA files, whose layout is regular (docs/distribution.md)."""
    names, anon, after_template = set(), False, False
    for line in lines:
        if re.match(r"^namespace\s*\{", line):
            anon = True
            continue
        if anon and re.match(r"^\}\s*//\s*namespace\s*$", line):
            anon = False
            continue
        decl_line = after_template
        after_template = bool(re.match(r"^template\s*<", line)) and "(" not in line
        if not line or line[0] in " \t#/}" or line.startswith(("namespace", "template", "extern")):
            continue
        m = (re.match(r"^using\s+(\w+)\s*=", line) or re.match(r"^(?:static\s+)?constexpr\b[^=(]*?\b(\w+)\s*=", line))
        if m:
            names.add(m.group(1))
            continue
        if not (anon or decl_line or line.startswith("static")):
            continue
        m = re.match(r"^(?:struct|class|union)\s+(\w+)", line) or re.match(r"^[^(=;]*?\b(\w+)\s*\(", line)
        if m and m.group(1) not in NOT_NAMES and not m.group(1).startswith(("__", "MULTIACT_")):
            names.add(m.group(1))
    return names


def guard_name(path):
    return "MULTIACT_SINGLE_" + re.sub(r"[^A-Za-z0-9]", "_", path).upper()


class Amalgamator:
    def __init__(self, root):
        self.root = root
        self.src = os.path.join(root, "src")
        self.where = {}     # header -> the #if branches it was written in (tuples of branch ids)
        self.branch = []    # ids of the #if branches open at the current line
        self.next_id = 0
        self.out = []
        self.inputs = []  # every file read, for the make dependency list

    def read(self, path):
        self.inputs.append(path)
        with open(path, encoding="utf-8") as f:
            return f.read().split("\n")

    def resolve(self, name, including_dir):
        for base in (self.src, including_dir):
            p = os.path.normpath(os.path.join(base, name))
            if os.path.isfile(p):
                return p
        raise SystemExit("amalgamate: cannot find #include \"%s\"" % name)

    def emit_file(self, path):
        """Writes path's lines, its internal #includes resolved."""
        rel = os.path.relpath(path, self.root)
        start = len(self.branch)
        lines = rename_tokens(self.read(path), self.renames.get(rel, {}))
        if lines and lines[-1] == "":
            lines.pop()
        for line in lines:
            if PRAGMA_ONCE.match(line):
                continue
            m = INCLUDE.match(line)
            if m:
                if m.group(1) == "multiact.hpp":
                    self.out.append("// (#include \"multiact.hpp\": above)")
                    continue
                self.include(self.resolve(m.group(1), os.path.dirname(path)), m.group(1))
                continue
            self.track(line)
            self.out.append(line)
        if len(self.branch) != start:
            raise SystemExit("amalgamate: unbalanced #if/#endif in " + rel)

    def track(self, line):
        if COND_OPEN.match(line):
            self.branch.append(self.new_id())
        elif COND_ELSE.match(line):
            self.branch[-1] = self.new_id()
        elif COND_CLOSE.match(line):
            self.branch.pop()

    def new_id(self):
        self.next_id += 1
        return self.next_id

    def include(self, path, spelled):
        rel = os.path.relpath(path, self.root)
        here = tuple(self.branch)
        if not rel.endswith(".h"):  # .inc: data, written where it is included
            self.out.append("// ---- begin %s" % rel)
            self.emit_file(path)
            self.out.append("// ---- end %s" % rel)
            return
        before = self.where.setdefault(rel, [])
        if any(here[:len(b)] == b for b in before):  # written in a branch that encloses this line
            self.out.append('// (#include "%s": above)' % spelled)
            return
        self.out.append("// ---- begin %s" % rel)
        # Guarded while a copy may be active in some configuration (one written
        # under an #if, or this one).
        guarded = bool(here) or bool(before)
        g = guard_name(rel)
        if guarded:
            self.out += ["#ifndef " + g, "#define " + g]
            self.branch.append(self.new_id())
        before.append(here)
        self.emit_file(path)
        if guarded:
            self.branch.pop()
            self.out.append("#endif  // " + g)
        self.out.append("// ---- end %s" % rel)

    def sources(self):
        found = []
        for folder in FOLDERS:
            d = os.path.join(self.src, folder)
            found += sorted(os.path.join(d, f) for f in os.listdir(d) if f.endswith(".cpp"))
        every = sorted(
            os.path.join(dp, f) for dp, _, fs in os.walk(self.src) for f in fs if f.endswith(".cpp"))
        missing = sorted(set(every) - set(found))
        if missing:
            raise SystemExit("amalgamate: sources outside the known folders: " + ", ".join(missing))
        return found

    def run(self, stamp):
        public = self.read(os.path.join(self.root, "multiact.hpp"))
        if public and public[-1] == "":
            public.pop()
        o = self.out
        o += [
            "// multiact.hpp — single-file distribution (" + stamp + "), written by tools/amalgamate.py;",
            "// do not edit: edit multiact.hpp and src/, then `make single`.",
            "//",
            "// Everywhere: #include \"multiact.hpp\" — the header as installed (C API + C++ part).",
            "// In exactly one C++17 file of the program:",
            "//     #define MULTIACT_IMPLEMENTATION",
            "//     #include \"multiact.hpp\"",
            "// which compiles the whole library into that file. Link with -pthread. The",
            "// kernels are those the file is compiled for (-march=native: AVX2/AVX-512 or",
            "// NEON; no -m flags: scalar); run-time dispatch (MULTIACT_DISPATCH) needs the",
            "// Makefile build. Give that file its own .cpp: it sees the library's internal",
            "// names (namespace multiact, `using namespace multiact` at file scope).",
            "// See docs/distribution.md.",
            "",
        ]
        seen_once = False
        for line in public:
            if PRAGMA_ONCE.match(line) and not seen_once:
                seen_once = True
                o += ["#ifndef MULTIACT_HPP_SINGLE", "#define MULTIACT_HPP_SINGLE"]
                continue
            o.append(line)
        if not seen_once:
            raise SystemExit("amalgamate: multiact.hpp has no #pragma once")
        o += ["#endif  // MULTIACT_HPP_SINGLE", ""]
        o += [
            "// ====================================================================== implementation",
            "#if defined(MULTIACT_IMPLEMENTATION) && !defined(MULTIACT_IMPLEMENTATION_DONE)",
            "#define MULTIACT_IMPLEMENTATION_DONE",
            "#ifndef __cplusplus",
            "#error \"MULTIACT_IMPLEMENTATION needs a C++17 file (the C API can be used from C elsewhere)\"",
            "#endif",
            "#if defined(MULTIACT_DISPATCH) && MULTIACT_DISPATCH",
            "#error \"the single file compiles the kernels for the flags it is given; MULTIACT_DISPATCH needs the Makefile build\"",
            "#endif",
            "// GCC warns when a type of a header has a member of an anonymous-namespace",
            "// type (a risk when the header is in several files); this part is in one.",
            "#if defined(__GNUC__) && !defined(__clang__)",
            "#pragma GCC diagnostic push",
            "#pragma GCC diagnostic ignored \"-Wsubobject-linkage\"",
            "#endif",
            "// As src/cpu/vec.h does: GCC 12's AVX-512 headers trip -Wuninitialized (GCC bug",
            "// 105593). Here core/pool.cpp would include <immintrin.h> first, without that.",
            "#if defined(__x86_64__) || defined(__i386__)",
            "#pragma GCC diagnostic push",
            "#pragma GCC diagnostic ignored \"-Wuninitialized\"",
            "#if !defined(__clang__)",
            "#pragma GCC diagnostic ignored \"-Wmaybe-uninitialized\"",
            "#endif",
            "#include <immintrin.h>",
            "#pragma GCC diagnostic pop",
            "#endif",
        ]
        sources = self.sources()
        self.renames = {k: dict(v) for k, v in RENAME.items()}
        local = {}
        for path in sources:
            rel = os.path.relpath(path, self.root)
            if PER_ISA.match(rel):
                with open(path, encoding="utf-8") as f:
                    local[rel] = file_local_names(f.read().split("\n"))
        for rel, names in local.items():
            tag = PER_ISA.match(rel).group(1)
            for name in names:
                if any(name in other for r, other in local.items() if r != rel):
                    self.renames.setdefault(rel, {})[name] = "%s_%s" % (name, tag)
        for path in sources:
            rel = os.path.relpath(path, self.root)
            o.append("")
            o.append("// ==================================================================== " + rel)
            start = len(o)
            self.emit_file(path)
            own = []
            for line in self.read(path):
                m = DEFINE.match(line)
                if m and m.group(1) not in own:
                    own.append(m.group(1))
            for name in own:
                o.append("#undef " + name)
            if len(o) == start:
                raise SystemExit("amalgamate: empty " + rel)
        o += ["", "#if defined(__GNUC__) && !defined(__clang__)", "#pragma GCC diagnostic pop", "#endif",
              "#endif  // MULTIACT_IMPLEMENTATION", ""]
        return "\n".join(o)


def check_names(nm_files):
    """Names with internal linkage defined by more than one .cpp (from `nm -C -l`)."""
    defined = {}  # key -> set of (file, kind)
    for path in nm_files:
        with open(path, encoding="utf-8", errors="replace") as f:
            for line in f:
                m = re.match(r"^(\S+)\t[0-9a-f]+ (\S) (.*?)(\t(\S+):\d+)?$", line.rstrip("\n"))
                if not m:
                    continue
                tu, kind, name, where = m.group(1), m.group(2), m.group(3), m.group(5) or ""
                internal = kind.islower() or "(anonymous namespace)" in name
                name = name.replace("(anonymous namespace)::", "")
                if kind in "uvwVWn" or ")::" in name or "{lambda" in name or "guard variable" in name:
                    continue  # weak (inline, templates), or local to a function
                if not where or not os.path.normpath(where).endswith((tu, ".inc")):
                    continue  # defined in a header: one definition in the single file
                key = name.split("(")[0]
                while "<" in key:  # template arguments, then the return type of an instance
                    key = re.sub(r"<[^<>]*>", "", key)
                key = key.split()[-1]
                # `using namespace multiact` at file scope: ::f and multiact::f meet
                key = key[len("multiact::"):] if key.startswith("multiact::") else key
                defined.setdefault(key, set()).add((tu, internal))
    clashes = []
    for key, places in sorted(defined.items()):
        tus = sorted({tu for tu, _ in places})
        if len(tus) > 1 and any(internal for _, internal in places):
            clashes.append("%s: %s" % (key, ", ".join(tus)))
    return clashes


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", default=".")
    ap.add_argument("--out", default="dist/multiact.hpp")
    ap.add_argument("--deps", help="also write a make rule: OUT depends on every file read")
    ap.add_argument("--check-names", nargs="+", metavar="NM", help="files of `nm -C -l` lines, each prefixed with its source and a tab")
    a = ap.parse_args()
    if a.check_names:
        clashes = check_names(a.check_names)
        for c in clashes:
            print("clash: " + c)
        print("%d names with internal linkage defined in more than one source" % len(clashes))
        return 1 if clashes else 0
    root = os.path.abspath(a.root)
    try:
        stamp = subprocess.run(["git", "-C", root, "describe", "--always", "--dirty"], capture_output=True,
                               text=True, check=True).stdout.strip()
        stamp = "git " + stamp
    except (OSError, subprocess.CalledProcessError):
        stamp = "no git"
    am = Amalgamator(root)
    text = am.run(stamp)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    tmp = a.out + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, a.out)
    if a.deps:
        files = sorted(set(os.path.relpath(p, root) for p in am.inputs))
        with open(a.deps, "w", encoding="utf-8") as f:
            f.write("%s: %s\n" % (a.out, " ".join(files)))
            f.write("".join("%s:\n" % p for p in files))
    return 0


if __name__ == "__main__":
    sys.exit(main())
