"""Caption grammar of the demo world (HumanML3D-like phrasing, synonyms), a lexicon giving each
word its lemma and POS tag the way HumanML3D's spaCy processing would (for the evaluator's
word/POS tokens), and a small BERT-uncased WordPiece tokenizer to check captions against the vocab.
"""
import os

import primitives as P

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VOCAB = os.path.join(ROOT, "models", "vocab", "bert-base-uncased-vocab.txt")

SUBJECTS = [("a person", "his"), ("a person", "their"), ("a man", "his"), ("someone", "his"),
            ("the person", "his"), ("a woman", "her"), ("a figure", "its"), ("the man", "his")]

# locomotion: (present, gerund) templates; {p} = possessive, {side} = left/right, {dir} = direction
LOCO = {
    "stand": [("stands still", "standing still"), ("stands in place", "standing in place")],
    "walk_fwd": [("walks forward", "walking forward"), ("walks straight forward", "walking straight forward"),
                 ("moves forward", "moving forward"), ("walks ahead", "walking ahead")],
    "walk_bwd": [("walks backward", "walking backward"), ("walks backwards", "walking backwards"),
                 ("moves backward", "moving backward"), ("steps backward", "stepping backward")],
    "side_left": [("steps to the left", "stepping to the left"), ("side steps to {p} left", "side stepping to {p} left"),
                  ("walks sideways to the left", "walking sideways to the left"),
                  ("shuffles to the left", "shuffling to the left")],
    "side_right": [("steps to the right", "stepping to the right"),
                   ("side steps to {p} right", "side stepping to {p} right"),
                   ("walks sideways to the right", "walking sideways to the right"),
                   ("shuffles to the right", "shuffling to the right")],
    "jog": [("jogs forward", "jogging forward"), ("jogs", "jogging"), ("runs forward", "running forward")],
    "jog_in_place": [("jogs in place", "jogging in place"), ("runs in place", "running in place")],
    "hop": [("hops on {p} {side} foot", "hopping on {p} {side} foot"), ("hops on one leg", "hopping on one leg"),
            ("hops on one foot", "hopping on one foot")],
    "hop_fwd": [("hops forward on one leg", "hopping forward on one leg"),
                ("hops forward on {p} {side} foot", "hopping forward on {p} {side} foot")],
    "jump": [("jumps in place", "jumping in place"), ("jumps up and down", "jumping up and down"),
             ("jumps up", "jumping up")],
    "turn_left": [("turns left", "turning left"), ("turns to the left", "turning to the left"),
                  ("turns to {p} left", "turning to {p} left")],
    "turn_right": [("turns right", "turning right"), ("turns to the right", "turning to the right"),
                   ("turns to {p} right", "turning to {p} right")],
    "turn_around": [("turns around", "turning around"), ("turns all the way around", "turning all the way around")],
    "circle": [("walks in a circle", "walking in a circle"), ("walks around in a circle", "walking around in a circle"),
               ("walks in a {dir} circle", "walking in a {dir} circle")],
    "crouch": [("crouches down", "crouching down"), ("squats down", "squatting down"), ("crouches", "crouching")],
}
UPPER = {
    "wave_one": [("waves {p} {side} hand", "waving {p} {side} hand"), ("waves with {p} {side} hand",
                 "waving with {p} {side} hand"), ("waves {p} {side} arm", "waving {p} {side} arm")],
    "wave_both": [("waves both hands", "waving both hands"), ("waves with both arms", "waving with both arms"),
                  ("waves both arms above {p} head", "waving both arms above {p} head")],
    "raise_one": [("raises {p} {side} arm", "raising {p} {side} arm"), ("lifts {p} {side} arm up",
                  "lifting {p} {side} arm up"), ("raises {p} {side} hand", "raising {p} {side} hand")],
    "raise_both": [("raises both arms", "raising both arms"), ("raises {p} arms over {p} head",
                   "raising {p} arms over {p} head"), ("puts both hands up", "putting both hands up")],
    "punch": [("punches with {p} {side} hand", "punching with {p} {side} hand"), ("throws punches", "throwing punches"),
              ("punches forward with {p} {side} fist", "punching forward with {p} {side} fist")],
    "clap": [("claps", "clapping"), ("claps {p} hands", "clapping {p} hands")],
    "point": [("points forward", "pointing forward"), ("points forward with {p} {side} hand",
              "pointing forward with {p} {side} hand"), ("points straight ahead", "pointing straight ahead")],
    "arms_out": [("holds {p} arms out", "holding {p} arms out"), ("stretches {p} arms out to the sides",
                 "stretching {p} arms out to the sides"), ("holds both arms out to the side",
                 "holding both arms out to the side")],
    "dribble": [("dribbles a ball with {p} {side} hand", "dribbling a ball with {p} {side} hand"),
                ("bounces a basketball", "bouncing a basketball"), ("dribbles a basketball", "dribbling a basketball")],
    "drink": [("drinks from a cup", "drinking from a cup"), ("takes a drink with {p} {side} hand",
              "taking a drink with {p} {side} hand"), ("drinks something", "drinking something")],
    "scratch_head": [("scratches {p} head", "scratching {p} head"), ("scratches {p} head with {p} {side} hand",
                     "scratching {p} head with {p} {side} hand")],
}
STYLE_ADV = {"slowly": ["slowly"], "quickly": ["quickly", "fast"], "happy": ["happily"], "sneaky": ["sneakily"]}
DRUNK_LOCO = {"walk_fwd": ["stumbles forward", "staggers forward", "walks forward like a drunk"],
              "circle": ["stumbles around in a circle", "staggers in a circle"],
              "stand": ["sways from side to side", "stands and sways like a drunk"]}
SNEAKY_LOCO = {"walk_fwd": ["sneaks forward", "tiptoes forward"], "walk_bwd": ["sneaks backward"],
               "side_left": ["sneaks to the left"], "side_right": ["sneaks to the right"]}
HAPPY_LOCO = {"walk_fwd": ["walks forward with a happy bounce", "bounces happily forward"],
              "jog": ["jogs happily", "jogs with a happy bounce"]}

# Lemma and POS of every word the grammar uses (spaCy-like; docs/evaluator.md §5.3 tokens word/POS).
_POS = {
    "DET": "a the his her their its both",
    "NOUN": "person man woman someone figure foot leg hand arm head fist ball basketball cup drink circle side sides "
            "place punch punches bounce drunk way",
    "PRON": "something one",
    "ADP": "to in on with from over above like",
    "ADV": "forward backward backwards straight ahead sideways still around slowly quickly fast happily sneakily "
           "away up down out",
    "ADJ": "left right clockwise counterclockwise happy all",
    "CCONJ": "and",
    "SCONJ": "while",
}
_VERBS = {
    "stand": "stands standing", "walk": "walks walking", "move": "moves moving", "step": "steps stepping",
    "shuffle": "shuffles shuffling", "jog": "jogs jogging", "run": "runs running", "hop": "hops hopping",
    "jump": "jumps jumping", "turn": "turns turning", "crouch": "crouches crouching", "squat": "squats squatting",
    "wave": "waves waving", "raise": "raises raising", "lift": "lifts lifting", "put": "puts putting",
    "throw": "throws throwing", "clap": "claps clapping", "point": "points pointing", "hold": "holds holding",
    "stretch": "stretches stretching", "dribble": "dribbles dribbling", "bounce": "bounces bouncing",
    "take": "takes taking", "scratch": "scratches scratching", "stumble": "stumbles stumbling",
    "stagger": "staggers staggering", "sneak": "sneaks sneaking", "tiptoe": "tiptoes tiptoeing",
    "sway": "sways swaying",
}
_VERB_DRINK = "drinks drinking"
LEXICON = {}
for pos, words in _POS.items():
    for w in words.split():
        LEXICON[w] = (w, pos)
for lemma, forms in _VERBS.items():
    for w in forms.split():
        LEXICON[w] = (lemma, "VERB")
for w in _VERB_DRINK.split():
    LEXICON[w] = ("drink", "VERB")
LEXICON["side"] = ("side", "NOUN")
LEXICON["punches"] = ("punch", "VERB")
LEXICON["punching"] = ("punch", "VERB")
LEXICON["hands"] = ("hand", "NOUN")
LEXICON["arms"] = ("arm", "NOUN")
LEXICON["sides"] = ("side", "NOUN")
LEXICON["backwards"] = ("backwards", "ADV")


def _fill(s, rng, poss, side, clockwise):
    return s.format(p=poss, side=("left" if side == 0 else "right"),
                    dir=("clockwise" if clockwise else "counterclockwise"))


def _loco_key(spec, params):
    lo = spec["loco"]
    lp = params["loco"]
    if lo == "jog" and lp.get("in_place"):
        return "jog_in_place"
    if lo == "hop" and lp.get("forward"):
        return "hop_fwd"
    return lo


def caption(spec, params, rng):
    """One caption for a synthesized clip (spec and the params compose.synthesize returned)."""
    subj, poss = SUBJECTS[int(rng.integers(len(SUBJECTS)))]
    lo, up, st = spec["loco"], spec.get("upper"), spec.get("style")
    lp = params["loco"]
    hop_side = lp.get("side", 0)
    cw = lp.get("clockwise", False)
    key = _loco_key(spec, params)
    pres, ger = LOCO[key][int(rng.integers(len(LOCO[key])))]
    pres, ger = _fill(pres, rng, poss, hop_side, cw), _fill(ger, rng, poss, hop_side, cw)
    if st == "drunk":
        if rng.uniform() < 0.5:
            subj = {"a person": "a drunk person", "a man": "a drunk man", "a woman": "a drunk woman",
                    "the man": "the drunk man", "the person": "the drunk person"}.get(subj, "a drunk man")
        alts = DRUNK_LOCO[lo]
        pres = alts[int(rng.integers(len(alts)))]
        ger = None
    elif st == "sneaky" and rng.uniform() < 0.6:
        alts = SNEAKY_LOCO[lo]
        pres, ger = alts[int(rng.integers(len(alts)))], None
    elif st == "happy" and lo in HAPPY_LOCO and rng.uniform() < 0.5:
        alts = HAPPY_LOCO[lo]
        pres, ger = alts[int(rng.integers(len(alts)))], None
    elif st:
        adv = STYLE_ADV[st][int(rng.integers(len(STYLE_ADV[st])))]
        if rng.uniform() < 0.5:
            pres, ger = adv + " " + pres, adv + " " + ger
        else:
            pres, ger = pres + " " + adv, ger + " " + adv
    if up is None:
        return "%s %s" % (subj, pres)
    upres, uger = UPPER[up][int(rng.integers(len(UPPER[up])))]
    side = spec.get("side", 1)
    upres, uger = _fill(upres, rng, poss, side, cw), _fill(uger, rng, poss, side, cw)
    if lo == "stand" and st is None:
        form = int(rng.integers(3))
        if form == 0:
            return "%s %s" % (subj, upres)
        if form == 1:
            return "%s stands and %s" % (subj, upres)
        return "%s %s while standing" % (subj, upres)
    form = int(rng.integers(4)) if ger is not None else int(rng.integers(2))
    if form == 0:
        return "%s %s while %s" % (subj, pres, uger)
    if form == 1:
        return "%s %s and %s" % (subj, pres, upres)
    if form == 2:
        return "%s %s while %s" % (subj, upres, ger)
    return "while %s, %s %s" % (ger, subj, upres)


def split_prompt(p):
    """The deviation measure's split (docs/method.md §3): first " while ", else " as ", else " and "."""
    for c in (" while ", " as ", " and "):
        i = p.find(c)
        if i >= 0:
            return p[:i], p[i + len(c):]
    return None


def words(text):
    return text.replace(",", " ").replace(".", " ").split()


def pos_tokens(text):
    """HumanML3D-style 'lemma/POS' tokens of a caption (punctuation dropped)."""
    return ["%s/%s" % LEXICON[w] for w in words(text)]


class WordPiece:
    """BERT uncased tokenization for the world's plain lowercase ASCII captions: split on
    whitespace and punctuation, greedy longest-match-first WordPiece with '##' continuations."""

    def __init__(self, path=VOCAB):
        with open(path, encoding="utf-8") as f:
            self.vocab = [ln.rstrip("\r\n").rstrip() for ln in f.read().split("\n")]
        if self.vocab and self.vocab[-1] == "":
            self.vocab.pop()
        self.ids = {w: i for i, w in enumerate(self.vocab)}
        self.unk, self.cls, self.sep, self.pad, self.mask = (self.ids[t] for t in
                                                              ("[UNK]", "[CLS]", "[SEP]", "[PAD]", "[MASK]"))

    def basic(self, text):
        out, cur = [], ""
        for ch in text.lower():
            if ch.isspace():
                if cur:
                    out.append(cur)
                cur = ""
            elif not ch.isalnum():
                if cur:
                    out.append(cur)
                out.append(ch)
                cur = ""
            else:
                cur += ch
        if cur:
            out.append(cur)
        return out

    def encode(self, text):
        ids = [self.cls]
        for w in self.basic(text):
            start, pieces = 0, []
            while start < len(w):
                end = len(w)
                while end > start:
                    sub = w[start:end] if start == 0 else "##" + w[start:end]
                    if sub in self.ids:
                        pieces.append(self.ids[sub])
                        break
                    end -= 1
                if end == start:
                    pieces = [self.unk]
                    break
                start = end
            ids += pieces
        return ids + [self.sep]
