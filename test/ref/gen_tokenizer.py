#!/usr/bin/env python3
"""gen_tokenizer.py — reference token ids from Hugging Face's own Rust tokenizer.

Installs the npm package `tokenizers` (Node bindings of the Rust library behind
BertTokenizerFast; a prebuilt native binary ships inside the package) into
build/node_cache (reused when present), then runs test/ref/tokenizer_ref.js:

  corpus:     every string of test/data/tokenizer_corpus.txt (JSON lines) with the
              real vocab (models/vocab/bert-base-uncased-vocab.txt);
  codepoints: the normalizer's output and the pre-tokenizer's class of every
              Unicode scalar value alone.

Writes to --out: corpus_utf8.npy (u1) + corpus_off.npy (i8, N+1), ids.npy (i4) +
words.npy (i4, -1 for [CLS]/[SEP]) + ids_off.npy (i8, N+1), cp_class.npy (u1 per
code point 0..0x10FFFF, 255 for surrogates), cp_norm.npy (i4) + cp_off.npy (i8).

  /usr/bin/python3 test/ref/gen_tokenizer.py --out build/fixtures/tokenizer/
  /usr/bin/python3 test/ref/gen_tokenizer.py --make-corpus   # rewrite the corpus (seeded)
"""
import argparse
import json
import os
import random
import shutil
import struct
import subprocess
import sys
import unicodedata

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
VOCAB = os.path.join(ROOT, "models", "vocab", "bert-base-uncased-vocab.txt")
CORPUS = os.path.join(ROOT, "test", "data", "tokenizer_corpus.txt")
NPM_PACKAGE = "tokenizers@0.23.2"


def node_env():
    cache = os.path.join(ROOT, "build", "node_cache")
    mod = os.path.join(cache, "node_modules", "tokenizers")
    if not os.path.isdir(mod):
        if not shutil.which("npm"):
            sys.exit("gen_tokenizer: npm not found (apt-get install nodejs npm)")
        os.makedirs(cache, exist_ok=True)
        subprocess.run(["npm", "install", "--prefix", cache, "--no-save", "--no-audit", "--no-fund",
                        "--loglevel=error", NPM_PACKAGE], check=True)
    env = dict(os.environ)
    env["NODE_PATH"] = os.path.join(cache, "node_modules")
    return env


# ---------------------------------------------------------------- corpus
def escape_line(s):
    """JSON with every control/format/separator/unassigned char escaped, so the
    corpus file is one string per line and readable."""
    out = []
    for ch in json.dumps(s, ensure_ascii=False)[1:-1]:
        cat = unicodedata.category(ch)
        if ch != " " and cat[0] in "CZ":
            c = ord(ch)
            if c > 0xFFFF:
                c -= 0x10000
                out.append("\\u%04x\\u%04x" % (0xD800 + (c >> 10), 0xDC00 + (c & 0x3FF)))
            else:
                out.append("\\u%04x" % c)
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


HAND = [
    # docs/backbone.md §4.6 A and C
    "My name is John", "I love HuggingFace", "My name is Georges", "Yesterday I saw a [MASK] far away",
    "A, naïve [MASK] AllenNLP sentence.", "sequence builders", "How are you doing?", "You should've done this",
    "The company was founded in 2016.", "A\n'll !!to?'d''d of, can't.", "def main():\n\tpass",
    "let a = obj.toString();\ntoString();", "This\n\nis\na\ntest.", "UNwant\u00e9d,running", "1\u00002\ufffd3",
    "Hello World", "hello world", "生活的真谛是", "   leading space", "trailing space   ", "Hi  Hello",
    "test $1 R2 #3 €4 £5 ¥6 ₣7 ₹8 ₱9 test", "I bought an apple for $1.00 at the store.", "you…  ",
    "you…\u00a0\u00a0", "weird \uff5e edge \uff5e case", "▁This ▁is ▁a ▁test ▁.", "ah\u535a\u63a8zz", "H\u00e9llo",
    " \tHeLLo!how  \n Are yoU?  ", " \tHäLLo!how  \n Are yoU?  ", "Hello, world!", "Hello, world! How are you?",
    "unaffable", "unwanted running", "unwantedX running", "Test", "test", "\u00ad", " ", "\n\t\r",
    # special tokens on the raw text
    "[CLS]", "[SEP] a [SEP]", "a[MASK]b", "[mask]", "[MASK][MASK]", "[MASK ]", "[[MASK]]", "[UNK]x[PAD]",
    "[unused0] [unused1]", "[CLS ]", "[ MASK]", "x[SEP", "##ing ##", "###", "##", "#", "[", "]",
    # casing / normalization edge cases
    "ΟΔΟΣ", "Σ", "ὈΔΥΣΣΕΎΣ", "İstanbul", "STRASSE straße ẞ", "ǅemal ǈ ǋ", "Ω Å K", "ﬁ ﬂ ﬀ", "Ⅻ ⅻ",
    "Ꭰ Ꮳ ꭰ", "Ⴀ ა Ა", "𐐀 𐐨", "𞤀 𞤢", "Ǳ", "ΐ ΰ", "ά έ ή", "e\u0301\u0316", "a\u0316\u0301\u0300",
    "\u037e \u0387 \u1fef \u1fee", "\u0958\u0959", "\ufb1d \ufb2a", "\u2126\u212a\u212b", "\U0001d15e\U0001d165",
    "q\U0001d165\u0301\U0001d166", "q\U0001d16d\U0001d165", "q\U0001d16d\u200b\U0001d165",
    "q\U0001d165\u0301\U0001d16d", "q\u037eq\u1fefq\u0387", "q\uf900q", "\U00011938 \U00011935\U00011930", "\U00010d50\U00010d70 \U00016ea0",
    "\ua7cb\ua7cc\ua7dc \u1c89", "\U0002b820\U0002b91f\U0002b920", "\U0002f800\uf900\ufa6d",
    # whitespace and invisible characters
    "a\u00a0b\u1680c\u2000d\u200ae\u2028f\u2029g\u202fh\u205fi\u3000j", "a\u180eb", "a\u200bb\u200cc\u200dd",
    "a\ufeffb\u2060c", "a\u0085b", "a\u001cb\u001dc\u001ed\u001ff", "a\u000bb\u000cc", "a\u007fb\u0080c\u009fd",
    "\u202ertl\u202c \u2066x\u2069", "\ue000\uf8ff\U000f0000\U0010fffd", "\u0378\u0379 \U0001ffff \ufdd0",
    "x\ufe0fy\ufe0ez", "\U000e0041\U000e007f", "\u00ad\u00ad\u00ad",
]

MOTION_SUBJ = ["a person", "the man", "a woman", "someone", "A PERSON", "the figure", "he", "she", "a child",
               "the dancer", "an old man", "a boxer", "person", "the athlete", "a soldier"]
MOTION_VERB = ["walks forward", "runs in a circle", "jumps up and down", "waves with the right hand",
               "kicks with the left leg", "sits down on a chair", "stands up", "turns around", "crouches",
               "throws a ball", "does a cartwheel", "dances the waltz", "climbs stairs", "stumbles backwards",
               "raises both arms", "bows", "spins counter-clockwise", "jogs in place", "lunges forward",
               "picks something up", "stretches", "hops on one foot", "side-steps to the left", "claps",
               "punches the air", "swims breaststroke", "balances on a beam", "crawls", "limps", "skips"]
MOTION_MOD = ["slowly", "quickly", "twice", "3 times", "then stops", "while looking around", "and then sits",
              "with arms raised", "happily", "in a zig-zag", "for 10 steps", "at a 45° angle", "very fast!!!",
              "(carefully)", "— then freezes", "and waves...", "then walks back; then rests", "x2", "again?"]
WORDS = ["motion", "rotation", "walking", "zigzag", "pirouette", "somersault", "backflip", "moonwalk",
         "naïve", "café", "résumé", "Zürich", "Ångström", "façade", "jalapeño", "crème brûlée", "Øresund",
         "Łódź", "İzmir", "Straße", "Αθήνα", "Москва", "Київ", "القاهرة", "مَرْحَبًا", "שָׁלוֹם", "नमस्ते",
         "हिन्दी", "ภาษาไทย", "สวัสดีครับ", "தமிழ்", "ქართული", "Հայերեն", "한국어", "안녕하세요", "こんにちは",
         "カタカナ", "東京", "北京市", "漢字", "ｆｕｌｌｗｉｄｔｈ", "ＡＢＣ１２３", "！？＃", "😀", "👍🏽",
         "👨‍👩‍👧‍👦", "🇺🇸", "❤️", "🥱", "📷🤏", "🦾", "✨", "☃", "½", "²³", "①", "∑∫√", "→←↑↓", "©®™",
         "§¶†‡", "«»", "„“”", "‘’", "‹›", "¿¡", "…", "–—", "•·", "°", "€$£¥₹₣₱", "%‰", "&", "@", "~^`|\\"]
PUNCT = list("!\"#$%&'()*+,-./:;<=>?@[\\]^_`{|}~") + ["…", "—", "–", "«", "»", "¿", "¡", "、", "。", "・",
                                                    "‼", "⁉", "※", "§", "¶", "‧", "〜", "～", "＂", "＇"]
MARKS = [chr(c) for c in range(0x300, 0x370)] + ["\u0483", "\u0591", "\u05b4", "\u064b", "\u0650", "\u0670",
                                                "\u093c", "\u094d", "\u0e31", "\u0e48", "\u20d7", "\u20dd",
                                                "\u302a", "\u3099", "\ufe20", "\U0001d167", "\U0001d165",
                                                "\u0903", "\u0f39", "\u1ab0", "\u1dc0", "\U0001e8d0"]
ODD = ["\u0000", "\ufffd", "\u0001", "\u0007", "\u001b", "\u007f", "\u0085", "\u00a0", "\u200b", "\u200d",
       "\u2028", "\ufeff", "\u180e", "\u3000", "\ue123", "\U0010fffd", "\u0378", "\U000e0020", "\t", "\r",
       "\n", "\u000b", "\u000c", "\u00ad", "\u061c", "\u2066", "\U0001bca0"]


def rand_char(rng):
    r = rng.random()
    if r < 0.25:
        return chr(rng.randint(0x20, 0x7E))
    if r < 0.35:
        return chr(rng.randint(0xA0, 0x24F))
    if r < 0.45:
        return rng.choice(MARKS)
    if r < 0.52:
        return rng.choice(ODD)
    if r < 0.60:
        return chr(rng.choice([rng.randint(0x4E00, 0x9FFF), rng.randint(0x3400, 0x4DBF),
                               rng.randint(0xF900, 0xFAFF), rng.randint(0x20000, 0x2FA1F)]))
    if r < 0.70:
        return chr(rng.randint(0x370, 0x1FFF))
    if r < 0.80:
        return chr(rng.randint(0x2000, 0x33FF))
    if r < 0.88:
        return chr(rng.randint(0xAC00, 0xD7A3)) if rng.random() < 0.5 else chr(rng.randint(0xFF00, 0xFFEF))
    c = rng.randint(0x10000, 0x10FFFF)
    if rng.random() < 0.5:
        c = rng.randint(0x10000, 0x1FAFF)
    return chr(c)


def make_corpus():
    rng = random.Random(20240601)
    vocab = open(VOCAB, encoding="utf-8").read().split("\n")[:-1]
    words = [v for v in vocab[999:] if not v.startswith("##")]
    conts = [v[2:] for v in vocab if v.startswith("##")]
    out = list(HAND)
    for _ in range(900):  # HumanML3D-style prompts
        s = "%s %s %s" % (rng.choice(MOTION_SUBJ), rng.choice(MOTION_VERB), rng.choice(MOTION_MOD))
        if rng.random() < 0.3:
            s += rng.choice([".", "", ", ", "!", " and " + rng.choice(MOTION_VERB), "\n" + rng.choice(MOTION_VERB)])
        if rng.random() < 0.2:
            s = s.upper() if rng.random() < 0.5 else s.title()
        if rng.random() < 0.25:
            s = s.replace(" ", rng.choice(["  ", "\t", " \u00a0", "\u3000", "\n"]), rng.randint(1, 3))
        if rng.random() < 0.2:
            i = rng.randint(0, len(s))
            s = s[:i] + rng.choice(WORDS) + s[i:]
        out.append(s)
    for _ in range(500):  # real-vocab words, glued continuations, punctuation runs, digits
        parts = []
        for _ in range(rng.randint(1, 12)):
            r = rng.random()
            if r < 0.45:
                w = rng.choice(words)
            elif r < 0.6:
                w = rng.choice(words) + "".join(rng.choice(conts) for _ in range(rng.randint(1, 4)))
            elif r < 0.7:
                w = "".join(rng.choice(PUNCT) for _ in range(rng.randint(1, 8)))
            elif r < 0.8:
                w = str(rng.randint(0, 10 ** rng.randint(1, 12)))
                if rng.random() < 0.3:
                    w += rng.choice([".5", ",000", "%", "th", "km/h", "°C", "x"])
            elif r < 0.9:
                w = rng.choice(WORDS)
            else:
                w = rng.choice(["[MASK]", "[CLS]", "[SEP]", "[PAD]", "[UNK]", "[mask]", "[unused5]", "##s"])
            if rng.random() < 0.2:
                w = w.upper()
            parts.append(w)
        out.append(rng.choice([" ", " ", "", "  ", "\n"]).join(parts))
    for _ in range(450):  # character soup
        out.append("".join(rand_char(rng) for _ in range(rng.randint(1, 30))))
    for _ in range(150):  # combining-mark stacks (canonical reordering, Mn stripping)
        base = rng.choice("aeiouAEIOUnNcCzZqx" + "αΩиЖ" + "ह" + "ก")
        out.append(" ".join(base + "".join(rng.choice(MARKS) for _ in range(rng.randint(1, 6)))
                            for _ in range(rng.randint(1, 4))))
    for _ in range(80):  # long words around the 100-char limit
        n = rng.choice([98, 99, 100, 101, 102, 150, 300, rng.randint(50, 400)])
        alphabet = rng.choice(["ab", "abcdefghij", "é", "ä", "日", "ßx", "e\u0301", "ab\u200b", "Σ", "😀"])
        w = "".join(rng.choice(alphabet) for _ in range(n))
        out.append(rng.choice(["", "go ", "the word "]) + w + rng.choice(["", " end", "!", " " + w[:50]]))
    for _ in range(60):  # long prompts
        out.append(" ".join(rng.choice(words) for _ in range(rng.randint(100, 400))))
    seen, uniq = set(), []
    for s in out:
        s = "".join(ch for ch in s if not 0xD800 <= ord(ch) <= 0xDFFF)
        if s not in seen:
            seen.add(s)
            uniq.append(s)
    os.makedirs(os.path.dirname(CORPUS), exist_ok=True)
    with open(CORPUS, "w", encoding="utf-8", newline="\n") as f:
        for s in uniq:
            line = escape_line(s)
            assert json.loads(line) == s
            f.write(line + "\n")
    print("gen_tokenizer: wrote %d strings to %s" % (len(uniq), CORPUS))


# ---------------------------------------------------------------- fixtures
def save(out, name, arr):
    np.save(os.path.join(out, name), arr)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    ap.add_argument("--make-corpus", action="store_true")
    args = ap.parse_args()
    if args.make_corpus:
        make_corpus()
        if not args.out:
            return
    if not args.out:
        sys.exit("gen_tokenizer: --out DIR needed")
    os.makedirs(args.out, exist_ok=True)
    env = node_env()
    script = os.path.join(ROOT, "test", "ref", "tokenizer_ref.js")

    texts = [json.loads(l) for l in open(CORPUS, encoding="utf-8").read().split("\n") if l]
    ref_path = os.path.join(args.out, "corpus_ref.jsonl")
    subprocess.run(["node", script, "corpus", VOCAB, CORPUS, ref_path], check=True, env=env)
    refs = [json.loads(l) for l in open(ref_path, encoding="utf-8").read().split("\n") if l]
    if len(refs) != len(texts):
        sys.exit("gen_tokenizer: %d strings but %d reference encodings" % (len(texts), len(refs)))
    blobs = [t.encode("utf-8") for t in texts]
    save(args.out, "corpus_utf8.npy", np.frombuffer(b"".join(blobs), dtype=np.uint8))
    save(args.out, "corpus_off.npy", np.cumsum([0] + [len(b) for b in blobs]).astype(np.int64))
    save(args.out, "ids.npy", np.array([i for r in refs for i in r["ids"]], dtype=np.int32))
    save(args.out, "words.npy", np.array([w for r in refs for w in r["words"]], dtype=np.int32))
    save(args.out, "ids_off.npy", np.cumsum([0] + [len(r["ids"]) for r in refs]).astype(np.int64))

    bin_path = os.path.join(args.out, "codepoints.bin")
    subprocess.run(["node", script, "codepoints", VOCAB, bin_path], check=True, env=env)
    data = open(bin_path, "rb").read()
    os.remove(bin_path)
    cls = np.full(0x110000, 255, dtype=np.uint8)
    offs = np.zeros(0x110001, dtype=np.int64)
    norm = []
    p = 0
    for c in range(0x110000):
        if 0xD800 <= c <= 0xDFFF:
            offs[c + 1] = len(norm)
            continue
        cls[c] = data[p]
        n = data[p + 1]
        norm.extend(struct.unpack_from("<%dI" % n, data, p + 2))
        p += 2 + 4 * n
        offs[c + 1] = len(norm)
    if p != len(data):
        sys.exit("gen_tokenizer: code point table has %d trailing bytes" % (len(data) - p))
    save(args.out, "cp_class.npy", cls)
    save(args.out, "cp_norm.npy", np.array(norm, dtype=np.int32))
    save(args.out, "cp_off.npy", offs)
    print("gen_tokenizer: %d corpus strings, %d ids; %d code points" % (len(texts), sum(len(r["ids"]) for r in refs),
                                                                    int((cls != 255).sum())))


if __name__ == "__main__":
    main()
