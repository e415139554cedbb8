// tokenizer_ref.js — reference ids from Hugging Face's own `tokenizers` (the
// Rust library behind BertTokenizerFast, via its Node bindings), configured as
// transformers' BertConverter writes bert-base-uncased's tokenizer.json.
//   node tokenizer_ref.js corpus VOCAB CORPUS_JSONL OUT_JSONL
//       one line per corpus string: {"ids":[...],"words":[...]} (words: -1 for null)
//   node tokenizer_ref.js codepoints VOCAB OUT_BIN
//       for every scalar value c (surrogates skipped): the normalizer's output for
//       the one-char string, and the pre-tokenizer's class of the raw char
//       (0 plain, 1 whitespace, 2 punctuation). Binary: per c, u8 class, u8 count,
//       then count u32 code points (little-endian).
'use strict';
const fs = require('fs');
const tk = require('tokenizers');

function build(vocabPath) {
  const lines = fs.readFileSync(vocabPath, 'utf8').split('\n');
  if (lines[lines.length - 1] === '') lines.pop();
  const vocab = {};
  lines.forEach((t, i) => { vocab[t] = i; });
  const special = ['[PAD]', '[UNK]', '[CLS]', '[SEP]', '[MASK]'];
  const json = {
    version: '1.0', truncation: null, padding: null,
    added_tokens: special.map((t) => ({
      id: vocab[t], content: t, single_word: false, lstrip: false, rstrip: false,
      normalized: false, special: true })),
    normalizer: { type: 'BertNormalizer', clean_text: true, handle_chinese_chars: true,
                  strip_accents: null, lowercase: true },
    pre_tokenizer: { type: 'BertPreTokenizer' },
    post_processor: {
      type: 'TemplateProcessing',
      single: [{ SpecialToken: { id: '[CLS]', type_id: 0 } }, { Sequence: { id: 'A', type_id: 0 } },
               { SpecialToken: { id: '[SEP]', type_id: 0 } }],
      pair: [{ SpecialToken: { id: '[CLS]', type_id: 0 } }, { Sequence: { id: 'A', type_id: 0 } },
             { SpecialToken: { id: '[SEP]', type_id: 0 } }, { Sequence: { id: 'B', type_id: 1 } },
             { SpecialToken: { id: '[SEP]', type_id: 1 } }],
      special_tokens: {
        '[CLS]': { id: '[CLS]', ids: [vocab['[CLS]']], tokens: ['[CLS]'] },
        '[SEP]': { id: '[SEP]', ids: [vocab['[SEP]']], tokens: ['[SEP]'] },
      },
    },
    decoder: { type: 'WordPiece', prefix: '##', cleanup: true },
    model: { type: 'WordPiece', unk_token: '[UNK]', continuing_subword_prefix: '##',
             max_input_chars_per_word: 100, vocab },
  };
  return tk.Tokenizer.fromString(JSON.stringify(json));
}

async function corpus(vocabPath, inPath, outPath) {
  const tok = build(vocabPath);
  const texts = fs.readFileSync(inPath, 'utf8').split('\n').filter((l) => l.length > 0)
    .map((l) => JSON.parse(l));
  const out = [];
  for (const t of texts) {
    const e = await tok.encode(t);
    out.push(JSON.stringify({ ids: e.getIds(), words: e.getWordIds().map((w) => (w == null ? -1 : w)) }));
  }
  fs.writeFileSync(outPath, out.join('\n') + '\n');
  console.log(`tokenizer_ref: ${texts.length} strings encoded`);
}

function codepoints(vocabPath, outPath) {
  const tok = build(vocabPath);
  const norm = tok.getNormalizer();
  const pre = tok.getPreTokenizer();
  const chunks = [];
  let buf = Buffer.alloc(1 << 20), pos = 0;
  const flush = () => { chunks.push(Buffer.from(buf.subarray(0, pos))); pos = 0; };
  for (let c = 0; c <= 0x10ffff; c++) {
    if (c >= 0xd800 && c <= 0xdfff) continue;
    const s = String.fromCodePoint(c);
    const n = Array.from(norm.normalizeString(s)).map((x) => x.codePointAt(0));
    const parts = pre.preTokenizeString('a' + s + 'a').length;
    const cls = parts === 2 ? 1 : parts === 3 ? 2 : 0;
    if (pos + 2 + 4 * n.length > buf.length) flush();
    buf[pos++] = cls;
    buf[pos++] = n.length;
    for (const x of n) { buf.writeUInt32LE(x, pos); pos += 4; }
  }
  flush();
  fs.writeFileSync(outPath, Buffer.concat(chunks));
  console.log('tokenizer_ref: code point table written');
}

const [mode, ...args] = process.argv.slice(2);
if (mode === 'corpus') corpus(...args).catch((e) => { console.error(e); process.exit(1); });
else if (mode === 'codepoints') codepoints(...args);
else { console.error('usage: tokenizer_ref.js corpus|codepoints ...'); process.exit(2); }
