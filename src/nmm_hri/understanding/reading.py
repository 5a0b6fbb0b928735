"""Read an utterance as structure: words -> typed tokens, with repairs, cancels and dangers.

The steps, in order:
1. phrases and vocabulary words become typed tokens (longest phrase first): "can I have"
   -> action pass, "away from me" -> direction away, "next to" -> a relation;
2. numbers become amounts ("forty five degrees"); a sound-alike becomes the word it sounds
   like only when that is the single reading that fits the scene ("read cup" -> red cup);
3. restarts collapse ("pick, pick this, this cup" -> pick this cup);
4. a cancel drops everything before it; a negation drops what it negates;
5. a repair ("sorry", "no wait", "I mean") replaces the part it matches: an object, a
   colour, a target, an amount, a direction or the action.
Every word must be explained: a word no table knows is reported as unknown, and fusion
asks about it instead of guessing.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace

from nmm_hri.messages import SceneObject, Word
from nmm_hri.understanding.lexicon import Lexicon, Phrase, default_lexicon
from nmm_hri.vocabulary import (
    Vocabulary,
    default_vocabulary,
    is_number_word,
    normalise_token,
    parse_number,
    split_tokens,
)

NP_KINDS = frozenset(("pronoun", "colour", "class", "one", "ordinal", "superlative", "relation"))
CONNECTORS = frozenset(("and", "then", "after", "afterwards", "also", "plus"))
PREPOSITIONS = frozenset(("in", "into", "onto", "on", "inside", "over"))
_SUBORDINATORS = frozenset(("because", "cause", "cos", "'cause", "since", "before", "while",
                           "whilst", "as", "so", "though", "although", "unless", "until",
                           "where", "when"))
_LIGHT_VERBS = frozenset(("give", "gives", "giving", "do", "have", "take", "gie"))
# who "knows" ("you know the blue one"); after anything else "know the" is a misheard "no"
_KNOWERS = frozenset(("i", "you", "we", "they", "don't", "dont", "didn't", "do", "to", "let",
                      "who", "ya", "y'know", "you'll", "he", "she", "might", "may"))
_POSSESSIVES = frozenset(("my", "her", "his", "your", "their", "our", "me"))
_AIMED_AT = frozenset(("my", "your", "his", "her", "him", "them", "us", "ma'am", "mam",
                       "aunty", "auntie"))  # "throw it to him"
_AT_TIMES = frozenset(("once", "all", "last", "least", "first"))  # "at once" aims at no one
_DROPPED_CLAUSES = frozenset(("because", "cause", "cos", "'cause", "since", "before", "whilst",
                             "till", "unless", "although", "though", "where", "when"))
# who a statement is about: "my mother embroidered that" tells, it asks for nothing
_SUBJECTS = frozenset(("my", "our", "his", "her", "their", "we", "he", "she", "they", "i",
                       "we've", "i've", "i'd", "he's", "she's", "they're", "we're",
                       "somebody", "someone", "nobody", "everybody", "grandad's", "grandma's",
                       "nan's", "mum's", "dad's", "it's", "we'll", "they'll", "he'll",
                       "she'll"))
_REPORTING = frozenset(("says", "said", "means", "meant", "wants", "wanted"))
# a hesitation after one of these is a search for the next word: no phrase ends there
_OPEN_ENDS = frozenset(("from", "of", "to", "towards", "toward"))
_DETERMINERS = frozenset(("the", "a", "an", "this", "that", "these", "those", "some", "any"))
_STORY_SUBJECTS = frozenset(("i", "we", "he", "she", "they", "my", "his", "our", "their",
                             "i'm", "i've", "we've", "he's", "she's", "they're", "we're",
                             "i'll", "we'll", "she'll", "he'll"))
# after these an action word says what something is or has ("it's clean", "it has dust")
_DESCRIBED_BY = frozenset(("it's", "its", "is", "was", "looks", "seems", "that's", "has",
                           "had"))
_DEGREE_WORDS = frozenset(("a", "bit", "little", "too", "so", "quite", "very", "rather",
                           "awfully", "really", "pretty", "kinda", "tad", "wee"))
_COPULAS = frozenset(("is", "are", "was", "were", "be", "been", "gone", "got", "looks", "look",
                      "feels", "seems", "getting", "it's", "that's", "all", "so", "very", "too",
                      "bit", "really", "quite", "a bit", "rather"))
# "give the table a wipe": an action said as a noun after one of these makes "give" light
_NOMINAL = frozenset(("a", "an", "another", "quick", "good", "little", "proper", "wee"))
_POURED_AMOUNTS = frozenset(("a splash", "a drop", "a dash", "a drizzle", "a little splash"))
_UNIT_GROUPS = frozenset(("degrees", "centimetres", "inches", "seconds", "passes"))
_DIRECTIONS = frozenset(("left", "right", "away", "toward_user"))
# cancels that, with a new object or place after them, correct instead ("actually no, in the
# green bowl")
_CORRECTING_CANCELS = frozenset(("actually no", "no actually"))
_FORGET = frozenset(("forget", "forget about", "never mind", "never you mind"))
# markers that announce a change; said last, the change is still to come ("sorry" alone
# after a request is an apology)
_CHANGE_MARKERS = frozenset(("no", "nope", "wait", "no wait", "hang on", "hold on", "no no",
                             "nah", "nay", "no man", "scratch that", "oh no", "um no",
                             "make that", "or rather",
                             "let me rephrase", "correction", "i mean to say", "sorry i mean"))


@dataclass(frozen=True)
class Token:
    """One understood piece of the utterance. value's meaning depends on kind:
    action/class/colour: a name; control: a vocabulary word group; amount: "<number>" with
    unit (a unit group or None); connector: the word; the rest as in understanding.toml."""

    kind: str  # ... or "open": a part the speaker took back without saying another
    value: str
    word: Word
    unit: str | None = None
    amount: float | None = None
    said: str = ""  # the words of a phrase token ("a drop"), for questions about it


@dataclass(frozen=True)
class Reading:
    tokens: tuple[Token, ...]
    cancelled: str = ""  # the cancel phrase, when the command was called off
    stopped: bool = False  # "stop": halt now
    danger: str = ""  # a phrase that makes the request unsafe
    unknown: tuple[str, ...] = ()  # words nothing explains
    left_open: str = ""  # a change announced last, with nothing after it ("throw it, no wait")
    notes: tuple[str, ...] = field(default=())  # what was repaired, for the record
    # words taken for an action by how they sound alone (no table lists them: "tout" as
    # "tidy"), as the action word they were taken for: a program resting on one is read back
    guessed: tuple[Word, ...] = ()


@dataclass
class _Raw:
    text: str
    word: Word


def _raw_tokens(words: Sequence[Word], vocab: Vocabulary,
                respell: Mapping[str, tuple[str, ...]]) -> list[_Raw]:
    """The words as tokens. A word broken off ("the gr- the green cup", "b-") says nothing:
    it is left out; "t'table" (Yorkshire) is "the table"; a dialect spelling becomes the
    words it stands for (lexicon [respell]: "inna di bowl" -> "into the bowl")."""
    out: list[_Raw] = []
    for n, w in enumerate(words):
        said = _unstammered(w.text.strip())
        if said.lower() == "un" and n + 1 < len(words) and words[n + 1].text.lower().startswith(
                ("po", "peu")):
            out.append(_Raw("un", w))  # "un po'", "un peu": a little (not the dialect "un")
            continue
        if said.endswith("-") and said[:-1].isalpha() and len(said) <= 5 and \
                _typed(said[:-1].lower(), vocab) is None and said[:-1].lower() not in CONNECTORS:
            continue
        letters = said.rstrip(".…,").lower()
        if said.endswith(("...", "…")) and len(letters) == 1 and letters not in ("a", "i"):
            continue  # "the m-m... the milk": a sound, not a word
        if said.startswith("'") and len(said) > 2:
            h_said = "h" + normalise_token(said[1:])
            if _typed(h_said, vocab) is not None or h_said in ("halfway", "hand"):
                said = h_said  # "'and us the green one", "'alfway": the h dropped
        if said.rstrip(",.").lower() == "o'" or (said.lower() == "o" and out and out[-1].text in (
                "left", "right", "front", "back", "side", "middle", "top")):
            said = "of"  # "to the left o' the rubbish" (the apostrophe may be lost)
        for t in split_tokens(said):
            if t.startswith("t'") and len(t) > 2:
                out += [_Raw("the", w), _Raw(t[2:], w)]
            elif t in respell:
                said_it = [_Raw(x, w) for x in respell[t]]
                if said_it and said_it[0].text == "it" and out and (
                        out[-1].text in _DETERMINERS or out[-1].text.endswith("est")
                        or (_typed(out[-1].text, vocab) or ("", ""))[0] == "colour"):
                    said_it[0].text = "one"  # "the red un", "t'tallest un": a noun's place
                out += said_it
            elif (halves := _run_together(t, vocab)) is not None:
                out += [_Raw(x, w) for x in halves]  # "the bluecup": the recogniser ran on
            else:
                out.append(_Raw(t, w))
    return out


_SAYS_OR_WANTS = frozenset(("wants", "want", "wanted", "says", "say", "said", "needs", "need",
                            "needed", "would", "likes", "like", "loves", "is", "asks", "asked",
                            "no", "can't", "cannot", "will", "wan", "don", "dey", "doesn't",
                            "has", "had", "have"))


def _people_as_pronouns(raw: list[_Raw], people: frozenset[str]) -> list[_Raw]:
    """"mama wants her cup", "bring it for my nan", "nan's cup": the person served, named
    (lexicon [people]), is "she" before a verb, "her" anywhere else."""
    out: list[_Raw] = []
    for k, r in enumerate(raw):
        name = r.text[:-2] if r.text.endswith("'s") else r.text
        if name not in people:
            out.append(r)
            continue
        if out and out[-1].text in ("my", "our", "the", "your", "his", "her") and \
                out[-1].word is not r.word:
            out.pop()  # "for my nan": her
        nxt = raw[k + 1].text if k + 1 < len(raw) else ""
        subject = name == r.text and nxt in _SAYS_OR_WANTS
        out.append(_Raw("she" if subject else "her", r.word))
    return out


def _unstammered(said: str) -> str:
    """"p-p-put" -> "put", "th-that" -> "that", "b-b-bowl" -> "bowl": the repeated first
    sounds of a stammer (never "forty-five" or "right-hand")."""
    parts = said.split("-")
    while len(parts) > 1 and parts[0] and len(parts[0]) <= 3 and parts[0].isalpha() and \
            parts[-1].lower().startswith(parts[0].lower()):
        parts.pop(0)
    return "-".join(parts)


def _run_together(text: str, vocab: Vocabulary) -> tuple[str, str] | None:
    """"bluecup" -> ("blue", "cup"): an unknown word that is a colour and a noun run
    together, or None."""
    if len(text) < 6 or _typed(text, vocab) is not None:
        return None
    for k in range(3, len(text) - 2):
        first, second = _typed(text[:k], vocab), _typed(text[k:], vocab)
        if first is not None and second is not None and first[0] == "colour" and \
                second[0] == "class":
            return text[:k], text[k:]
    return None


# words said inside a phrase that leave it the same phrase ("could I possibly have")
_INSIDE_PHRASES = frozenset(("possibly", "please", "just", "kindly", "perhaps", "maybe"))


def _key(said: list[str], table: Collection[Phrase]) -> Phrase:
    """The phrase of table that the words said stand for (polite words inside left out)."""
    exact = tuple(said)
    if exact in table:
        return exact
    return tuple(t for k, t in enumerate(said) if k == 0 or t not in _INSIDE_PHRASES)


_INDEX: dict[int, tuple[Collection[Phrase], dict[str, tuple[int, ...]]]] = {}


def _index(table: Collection[Phrase]) -> dict[str, tuple[int, ...]]:
    """first word -> the lengths of the phrases of table that start with it, longest first;
    worked out once per table (fusion reads the utterance again after every word)."""
    cached = _INDEX.get(id(table))
    if cached is None or cached[0] is not table:
        lengths: dict[str, set[int]] = {}
        for p in table:
            if p:
                lengths.setdefault(p[0], set()).add(len(p))
        cached = _INDEX[id(table)] = (table, {w: tuple(sorted(n, reverse=True))
                                              for w, n in lengths.items()})
    return cached[1]


def _match(texts: list[str], i: int, table: Collection[Phrase], longest: int,
           end: int | None = None) -> int:
    """How many words the longest phrase of table starting at texts[i] takes (ending by
    texts[end]), 0 if none; a polite word inside it ("could I possibly have") is taken with
    it."""
    end = len(texts) if end is None else end
    sizes = _index(table).get(texts[i]) if i < len(texts) else None
    if not sizes:
        return 0
    for n in sizes:
        if n <= end - i and tuple(texts[i:i + n]) in table:
            return n
    if not any(t in _INSIDE_PHRASES for t in texts[i + 1:min(end, i + longest + 2)]):
        return 0
    kept: list[str] = []
    for n in range(i, min(end, i + longest + 2)):
        if n > i and texts[n] in _INSIDE_PHRASES:
            continue
        kept.append(texts[n])
        if len(kept) > 1 and tuple(kept) in table and n + 1 - i > len(kept):
            best = n + 1 - i
            for m in range(n + 1, min(end, i + longest + 2)):  # a longer one
                if texts[m] in _INSIDE_PHRASES:
                    continue
                kept.append(texts[m])
                if tuple(kept) in table:
                    best = m + 1 - i
            return best
    return 0


def _scene_words(objects: Sequence[SceneObject]) -> tuple[set[str], set[str]]:
    return {o.cls for o in objects}, {o.colour for o in objects}


def _typed(text: str, vocab: Vocabulary) -> tuple[str, str] | None:
    kind = vocab.classify(text)
    if text in vocab.control.get("pronouns", ()):
        return ("pronoun", text)
    if kind is None:
        return None
    if kind[0] == "control":
        return ("control", kind[1])
    return kind


_COMMAND_WORDS: dict[int, tuple[Vocabulary, tuple[str, ...]]] = {}


def _command_words(vocab: Vocabulary) -> tuple[str, ...]:
    """The action, class and colour words of a vocabulary (for one-letter-off repair),
    worked out once per vocabulary: fusion reads the utterance again after every word."""
    cached = _COMMAND_WORDS.get(id(vocab))
    if cached is None or cached[0] is not vocab:
        words = tuple(w for w in vocab.known_words() if len(w) >= 3
                      and (vocab.classify(w) or ("", ""))[0] in ("action", "class", "colour"))
        cached = _COMMAND_WORDS[id(vocab)] = (vocab, words)
    return cached[1]


def _edits(a: str, b: str) -> int:
    """Levenshtein distance, stopping at 2 (rapidfuzz, loaded when first needed)."""
    from rapidfuzz.distance import Levenshtein

    return int(Levenshtein.distance(a, b, score_cutoff=1))


_METAPHONES: dict[int, tuple[Vocabulary, tuple[tuple[str, str], ...]]] = {}


def _metaphones(vocab: Vocabulary) -> tuple[tuple[str, str], ...]:
    """(word, Metaphone key) of the command words, worked out once per vocabulary."""
    cached = _METAPHONES.get(id(vocab))
    if cached is None or cached[0] is not vocab:
        import jellyfish  # (only when a word needs repair: a fast start for every command)

        keys = tuple((w, jellyfish.metaphone(w)) for w in _command_words(vocab) if w.isalpha())
        cached = _METAPHONES[id(vocab)] = (vocab, keys)
    return cached[1]


class _Reader:
    def __init__(self, words: Sequence[Word], objects: Sequence[SceneObject],
                 vocab: Vocabulary, lexicon: Lexicon) -> None:
        self.raw = _people_as_pronouns(_raw_tokens(words, vocab, lexicon.respell),
                                       lexicon.people)
        self.texts = [r.text for r in self.raw]
        self.vocab, self.lex = vocab, lexicon
        self.classes, self.colours = _scene_words(objects)
        self._coloured = {(o.colour, o.cls) for o in objects}
        self.unknown: list[str] = []
        self._described: set[int] = set()  # unknown words read as a description
        self._unknown_at: list[int] = []  # the raw index of each unknown word
        self.guessed: list[Word] = []  # action words guessed by sound (Reading.guessed)
        self.notes: list[str] = []
        self.danger = ""
        self.stopped = False
        self._repair_sounds()
        self.clause = self._clauses()  # the clause of each raw token
        self._clause_size = Counter(self.clause)
        self._command_clauses: set[int] | None = None  # clauses with command words
        self._first_raw: dict[int, int] = {}  # id(word) -> its first raw token
        for n, r in enumerate(self.raw):
            self._first_raw.setdefault(id(r.word), n)

    def _repair_sounds(self) -> None:
        """Before phrases are matched: a word nothing knows becomes the word it sounds like,
        when that fits ("all the weigh" -> "all the way", "the read cup" -> "the red cup")."""
        lex = self.lex
        phrase_words = lex.phrase_words
        said_actions = {i for i, t in enumerate(self.texts)
                        if (_typed(t, self.vocab) or ("", ""))[0] == "action"}
        for i, text in enumerate(self.texts):
            nxt = self.texts[i + 1] if i + 1 < len(self.texts) else ""
            if text == "know" and i > 0 and self.texts[i - 1] not in _KNOWERS \
                    and nxt in _DETERMINERS:
                # "pick up the read cup know the blue cup": a recogniser's "no"
                self.notes.append("heard 'know' as 'no'")
                self.texts[i] = self.raw[i].text = "no"
                continue
            if text == "than" and ((_typed(nxt, self.vocab) or ("", ""))[0] == "action"
                                   or nxt in lex.action_starts):
                self.texts[i] = self.raw[i].text = "then"  # "... on the plate than go home"
                continue
            colour = "white" if text == "wait" else lex.soundalike.get(text, "")
            if i > 0 and self.texts[i - 1] in _DETERMINERS and colour in self.colours and (
                    colour, (_typed(nxt, self.vocab) or ("", ""))[1]) in self._coloured:
                # "pass me the wait cup", "the hello bowl": between "the" and a noun it is a
                # colour (one of that colour is on the table), not a marker or a greeting
                self.notes.append(f"heard {text!r} as {colour!r}")
                self.texts[i] = self.raw[i].text = colour
                continue
            verb_place = (i == 0 or self.texts[i - 1] in CONNECTORS) and nxt in _DETERMINERS
            before_noun = i > 0 and self.texts[i - 1] in _DETERMINERS and (
                _typed(nxt, self.vocab) or ("", ""))[0] == "class"  # ("the rid cup": no "get rid")
            if _typed(text, self.vocab) is not None or text in lex.fillers \
                    or (text in phrase_words and not (before_noun and (text,) not in lex.phrases)) \
                    or text in CONNECTORS \
                    or text in PREPOSITIONS \
                    or (is_number_word(text) and not (verb_place and text in lex.soundalike)) \
                    or text in lex.soundalike.values():
                continue
            listed = lex.soundalike.get(text)
            target = listed or self._one_letter_off(text) or self._sounds_like(i)
            if target is None:
                continue
            clause_start = i == 0 or self.texts[i - 1] in CONNECTORS  # "... and poor it"
            typed = self._known(target)
            if typed:
                kind, value = typed[0]
                prev = _typed(self.texts[i - 1], self.vocab) if i > 0 else None
                fits = ((kind == "class" and value in self.classes
                         and (prev is None or prev[0] != "colour"  # ("the blue yin": no blue bin)
                              or (prev[1], value) in self._coloured))
                        or (kind == "colour" and value in self.colours and not (
                            clause_start and nxt in _DETERMINERS | {"me", "it", "us", "out"}))
                        # ("read me what's written on the box": a verb where a step starts)
                        or (kind == "action" and (not said_actions or clause_start)
                            and not (i > 0 and self.texts[i - 1] in _DETERMINERS | _SUBJECTS
                                     and nxt not in _DETERMINERS | {"it"}))  # ("the wife")
                        or kind in ("control", "superlative", "quantity"))
            else:
                fits = target in phrase_words
            if fits:
                self.notes.append(f"heard {text!r} as {target!r}")
                if listed is None and typed and typed[0][0] == "action":
                    w = self.raw[i].word
                    self.guessed.append(Word(target, w.t_start, w.t_end, w.confidence,
                                             raw=w.text))
                self.texts[i] = target
                self.raw[i].text = target

    def _sounds_like(self, i: int) -> str | None:
        """The one action, class or colour word the misheard word texts[i] sounds like (the
        same Metaphone key: "pig up" -> pick up, "the grin bowl" -> the green bowl, "the
        cereal bocks" -> box), or None. Only where such a word goes: a noun or colour after
        "the" or before a noun, an action where a step starts ("pause, pause" stays)."""
        text = self.texts[i]
        lex = self.lex
        if len(text) < 3 or not text.isalpha() or any(
                text in phrase for table in (lex.repair, lex.cancel, lex.negation)
                for phrase in table):
            return None  # ("the cup, wait, ...": a marker, not "white")
        prev = self.texts[i - 1] if i > 0 else ""
        nxt = self.texts[i + 1] if i + 1 < len(self.texts) else ""
        noun_place = prev in _DETERMINERS or (_typed(nxt, self.vocab) or ("", ""))[0] == "class" \
            or (_typed(prev, self.vocab) or ("", ""))[0] in ("class", "colour")  # "cereal bocks"
        verb_place = (i == 0 or prev in CONNECTORS or self.raw[i - 1].word.text.rstrip(
            ).endswith((",", ".", "!", "?", "-"))) and nxt in _DETERMINERS | {"up", "it", "me"}
        import jellyfish

        key = jellyfish.metaphone(text)
        same = set()
        for word, k in _metaphones(self.vocab):
            if k != key or word[0] != text[0]:
                continue  # (the same first letter too: "the door" is no "tray")
            kind = (_typed(word, self.vocab) or ("", ""))[0]
            if (kind in ("class", "colour") and noun_place) or (kind == "action" and verb_place):
                same.add(word)
        return same.pop() if len(same) == 1 else None

    def _one_letter_off(self, text: str) -> str | None:
        """The one action, class or colour word a misheard word is one edit away from
        ("bick" -> pick, "paur" -> pour, "cupp" -> cup), or None (none, or several)."""
        if len(text) < 3 or not text.isalpha():
            return None
        close = {w for w in _command_words(self.vocab)
                 if _edits(text, w) <= 1}
        if len(close) > 1:  # "the yellow bow": a bowl is on the table, no box
            close = {w for w in close if self._on_table(w)}
        return close.pop() if len(close) == 1 else None

    def _on_table(self, word: str) -> bool:
        """word is an action, or names a class or colour of something on the table."""
        kind, value = _typed(word, self.vocab) or ("", "")
        return kind == "action" or (kind == "class" and value in self.classes) or (
            kind == "colour" and value in self.colours)

    # -------------------------------------------------------------- 1 + 2: typed tokens
    def tokens(self) -> list[Token]:
        lex, texts = self.lex, self.texts
        longest = lex.longest
        danger_len = max((len(p) for p in lex.danger), default=1)
        out: list[Token] = []
        clause = self.clause
        ends = self._phrase_ends()
        i = 0
        while i < len(texts):
            word = self.raw[i].word
            if i == 0 and texts[i] in ("right", "ok", "okay", "alright", "now") and \
                    word.text.rstrip().endswith((",", "...", "…", "-", ".", "!")):
                i += 1  # "right, um... put the blue cup": a start, not a direction
                continue
            if (texts[i] in ("hand", "hands") and i > 0 and texts[i - 1] in _POSSESSIVES) or \
                    texts[i] == "hand's":  # ("hand's a bit wobbly")
                i += 1  # "stop! my hand is in the way": a body part, never a hand-over
                continue
            if texts[i] == "tidy" and i == len(texts) - 1 and i > 0 and self._alone(i):
                i += 1  # "..., it's due tomorrow, tidy": Welsh for "great", no wipe
                continue
            if texts[i] == "bit" and i > 0 and self._alone(i):
                out.append(Token("quantity", "little", word, said="a bit"))
                i += 1  # "Towards me. Bit.": a bit, said on its own
                continue
            if word.text.lower().strip(",.!?") == "tak" and (
                    i == len(texts) - 1 or word.text.rstrip().endswith(("?", ",", "."))):
                i += 1  # "..., red kubek, tak?": Polish "yes", a tag (else Scots "take")
                continue
            if texts[i:i + 2] == ["make", "it"] and i + 2 < len(texts) and \
                    is_number_word(texts[i + 2]) and any(t.kind == "amount" for t in out):
                # "at 60 make it 30 degrees": the recogniser's words carry no pause, the
                # amount said again is a correction of the first
                out.append(Token("repair", "make it", self.raw[i + 1].word))
                i += 2
                continue
            if i + 1 < len(texts) and len(texts[i + 1]) > len(texts[i]) and \
                    texts[i + 1].startswith(texts[i]) and \
                    word.text.rstrip().endswith(("-", "...", "…")) and \
                    self.raw[i + 1].word is not word and (
                        "-" in word.text or (_typed(texts[i], self.vocab) is None
                                             and (texts[i],) not in lex.phrases)):
                self.notes.append(f"'{texts[i]}' was cut off")
                i += 1  # "r-rub... rubbish": the word begun, then said whole (no "rub")
                continue
            if texts[i].endswith("ing") and i > 0 and (
                    texts[i - 1] in ("been", "is", "was", "are", "were", "keeps")
                    or texts[i - 1].endswith(("'s", "'re", "'m"))) and any(
                    k == "action" for k, _ in (self._stem(texts[i]) or ()) + (
                        lex.phrases.get((texts[i],), ()))):
                self.notes.append(f"'{texts[i - 1]} {texts[i]}' tells what someone does")
                i += 1  # "she's been picking at it": a story, no step
                continue
            if texts[i:i + 2] in (["that", "there"], ["this", "here"], ["that", "here"]) and (
                    i + 2 == len(texts) or ((_typed(texts[i + 2], self.vocab) or ("", ""))[0]
                                            not in ("class", "colour")
                                            and texts[i + 2] not in ("one", "un", "yin"))):
                # "put that there": the thing, then the place (Bolt's command), not the
                # dialect "that there cup"
                out += [Token("pronoun", texts[i], word),
                        Token("pronoun", texts[i + 1], self.raw[i + 1].word)]
                i += 2
                continue
            if texts[i] == "small" and out and out[-1].kind in ("class", "one", "pronoun") and \
                    texts[i - 1] not in _DETERMINERS and texts[i + 1:i + 2] != ["small"] and \
                    any((t.kind, t.value) == ("action", "push") for t in out) and (
                        i + 1 == len(texts) or (
                            (_typed(texts[i + 1], self.vocab) or ("", ""))[0] != "class"
                            and texts[i + 1] != "one")):
                out.append(Token("quantity", "little", word, said="small"))
                i += 1  # "push the plate small": a little (West African, Ghanaian English)
                continue
            far = self._said_where_or_how(i)
            if far:  # "that plate's a bit far, push it toward me": where it is, not how far
                self.notes.append(f"'{' '.join(texts[i:i + far])}' says where or how it is")
                i += far
                continue
            purpose = texts[i] in ("so", "so that") and 0 < i < len(texts) - 1 and \
                texts[i + 1] in _SUBJECTS | {"it", "it's", "she's", "he's", "you", "i"}
            if (texts[i] in _DROPPED_CLAUSES or purpose) and i > 0:
                # ("... so she doesn't knock it over", "... so it's not so far away": why)
                # "wipe the bowl before I put my cereal in": a reason or a time, not a step
                end = i
                while end < len(texts) and (clause[end] == clause[i] or (
                        purpose and not self.raw[end - 1].word.text.rstrip().endswith(
                            (",", ".", "!", "?", ";")))):
                    end += 1  # (a purpose runs to the pause: "so it's not so far away")
                acted = any(self._action_word(t) for t in texts[:i])
                if not purpose or acted:  # ("it's chipped, so it's going in the bin": the ask)
                    self.notes.append(f"'{' '.join(texts[i:end])}' is not a step")
                    i = end
                    continue
            sizes = {
                "cancel": _match(texts, i, lex.cancel, longest),
                "repair": _match(texts, i, lex.repair, longest),
                "negation": _match(texts, i, lex.negation, longest),
                "phrase": _match(texts, i, lex.phrases, longest, ends[i]),
            }
            n = _match(texts, i, lex.danger, danger_len)
            if n and not self.danger and sizes["phrase"] <= n:
                # (a longer phrase reads the words otherwise: "the one on me right")
                self.danger = " ".join(texts[i:i + n])
            best = max(sizes.values())
            if best > 1 or (best == 1 and (sizes["phrase"] == 1
                                           or _typed(texts[i], self.vocab) is None)):
                kind = next(k for k in ("cancel", "repair", "negation", "phrase")
                            if sizes[k] == best)
                phrase = _key(texts[i:i + best], lex.phrases)
                if kind == "phrase" and best == 1 and i > 0 and texts[i - 1] in _DESCRIBED_BY \
                        and [k for k, _ in lex.phrases[phrase]] == ["action"]:
                    self.notes.append(f"'{texts[i - 1]} {texts[i]}' describes, it asks "
                                      "for nothing")
                    i += 1  # "wipe the green bowl for me, it has dust"
                    continue
                if kind == "phrase":
                    out.extend(Token(k, v, word, said=" ".join(phrase))
                               for k, v in lex.phrases[phrase])
                else:  # (the last word: its punctuation says where the phrase ends)
                    out.append(Token(kind, " ".join(phrase), self.raw[i + best - 1].word))
                i += best
                continue
            text = texts[i]
            if is_number_word(text) and text not in ("a", "and", "half", "oh"):
                j = i
                while j < len(texts) and is_number_word(texts[j]) and texts[j] != "half":
                    j += 1
                while j > i and texts[j - 1] in ("a", "and"):
                    j -= 1
                value = parse_number(texts[i:j])
                counted = j < len(texts) and ((_typed(texts[j], self.vocab) or ("", ""))[0]
                                              == "class" or texts[j] == "of")
                if counted and text != "one":  # "the two bowls", "both of": a count
                    i = j
                    continue
                if text == "one" and j - i > 1 and self._one_is_head(i, j):
                    out.append(Token("one", "one", word))
                    i += 1
                    continue
                if value is not None and not (text == "one" and self._one_is_head(i, j)):
                    unit = None
                    if j < len(texts):
                        nxt = _typed(texts[j], self.vocab)
                        if nxt is not None and nxt[0] == "control" and nxt[1] in _UNIT_GROUPS:
                            unit = nxt[1]
                    out.append(Token("amount", " ".join(texts[i:j]), word, unit, value))
                    i = j + (1 if unit else 0)
                    continue
            if text in ("it", "them"):
                out.append(Token("it", text, word))  # the held or last-named object
                i += 1
                continue
            if text in ("one", "one's"):  # ("the big one's better")
                out.append(Token("one", "one", word))
                i += 1
                continue
            if (text not in lex.fillers and _typed(text, self.vocab) is None and len(text) <= 3
                    and i + 1 < len(texts) and texts[i + 1].startswith(text)
                    and texts[i + 1] != text):
                i += 1  # a false start: "th- throw"
                continue
            typed = _typed(text, self.vocab)
            if typed is None and text not in lex.fillers and text not in CONNECTORS \
                    and text not in PREPOSITIONS:
                found = self._stem(text)
                if found is not None:
                    out.extend(Token(k, v, word) for k, v in found)
                    i += 1
                    continue
            if typed is not None and typed[0] == "action" and word.text.rstrip().endswith("?") \
                    and texts[self._clause_start(i)] in ("is", "are", "was", "were", "does"):
                self.notes.append(f"'{text}?' asks about it, it asks for nothing")
                i += 1  # "is the cup empty? then put it in the bowl"
                continue
            if typed is not None and typed[0] == "action" and i > 0 and \
                    texts[i - 1] in _DETERMINERS and i + 1 < len(texts) and \
                    (_typed(texts[i + 1], self.vocab) or ("", ""))[0] in ("class", "colour"):
                self.notes.append(f"'{text}' describes the {texts[i + 1]}")
                i += 1  # "that empty box, bin it", "the clean cup": a describing word
                continue
            if typed is not None and (typed[0] == "action" or typed == ("control", "finish")) \
                    and i > 0 and texts[i - 1] in _DESCRIBED_BY:
                self.notes.append(f"'{texts[i - 1]} {text}' describes, it asks for nothing")
                i += 1
                continue
            if typed is not None:
                if typed == ("control", "stop"):
                    self.stopped = True
                if typed[0] == "control" and typed[1] == "cancel":
                    out.append(Token("cancel", text, word))
                else:
                    out.append(Token(typed[0], typed[1], word))
            elif text == "also" and out and out[-1].kind in NP_KINDS and \
                    i + 1 < len(texts) and texts[i + 1] in PREPOSITIONS:
                pass  # "then the right cup also on the plate": not a new step
            elif text == "also" and out and out[-1].kind in NP_KINDS and i + 1 < len(texts) \
                    and (_typed(texts[i + 1], self.vocab) or ("", ""))[0] == "action":
                pass  # "after that the small bowl also put on the plate": its own step
            elif text in CONNECTORS and not (text == "also" and _sentence_ends(word)):
                out.append(Token("connector", text, word))
            elif text in ("too", "aswell", "also") and out and out[-1].kind in NP_KINDS:
                # "put the yellow cup in the bowl. the white cup too" ("... the blue also."):
                # the same again
                start = max((k + 1 for k, t in enumerate(out[:-1])
                             if t.word.text.rstrip().endswith((",", ".", ";", "!", "?"))),
                            default=0)
                said = [(t.kind, t.value) for t in out[start:]]
                if start >= len(said) and [(t.kind, t.value) for t in
                                           out[start - len(said):start]] == said:
                    start -= len(said)  # "and the right one... the right one too": a restart
                opened = any(t.kind == "connector" for t in out[start:])
                if start > 0 and not opened:  # ("..., then the milk too": opened already)
                    out.insert(start, Token("connector", text, word))
            elif text == "over" and out and out[-1].kind in ("superlative", "ordinal"):
                pass  # "the cup furthest over on the right": where it is, no place
            elif text in PREPOSITIONS:
                out.append(Token("prep", text, word))  # ends a noun phrase: "cup in the bowl"
            elif text not in lex.fillers and not self._harmless(i):
                self.unknown.append(text)
                self._unknown_at.append(i)
            i += 1
        if not self.danger:  # (a phrase of [danger] names it better: "at me")
            self.danger = next((d for k in range(len(texts)) if (d := self._thrown_at(k))), "")
        return self._without_statements(self._there_after_place(self._keep_hold(self._for_me(
            self._side_words(self._bin_verb(self._light_verbs(self._size_said_alone(
                self._passive_get(out)))))))))

    def _alone(self, n: int) -> bool:
        """raw[n] is a word said on its own: a pause or a full stop on each side."""
        ends = (",", ".", "!", "?", "…", "-")
        return (n == len(self.raw) - 1 or self.raw[n].word.text.rstrip().endswith(ends)) and (
            n == 0 or self.raw[n - 1].word.text.rstrip().endswith(ends))

    def _passive_get(self, tokens: list[Token]) -> list[Token]:
        """"it's gonnae get knocked": "get" before a past participle is no pick."""
        def passive(tok: Token) -> bool:
            n = self._first_raw.get(id(tok.word))
            if n is None or n + 1 >= len(self.raw) or self.raw[n].text not in (
                    "get", "gets", "getting", "got"):
                return False
            nxt = self.raw[n + 1].text
            return nxt.endswith(("ed", "en")) and _typed(nxt, self.vocab) is None
        return [t for t in tokens if not (t.kind == "action" and passive(t))]

    def _size_said_alone(self, tokens: list[Token]) -> list[Token]:
        """"pour. little. green bowl", "plate push little to me": a size word said on its
        own, or describing no noun, right after a pour or a push (or its "it") is how much,
        not which ("the little green bowl")."""
        out = list(tokens)
        for k in range(1, len(out)):
            tok, prev = out[k], out[k - 1]
            nxt = out[k + 1] if k + 1 < len(out) else None
            actor = out[k - 2] if prev.kind == "it" and k > 1 else prev
            if (tok.kind, tok.value) != ("superlative", "smallest") or \
                    (actor.kind, actor.value) not in (("action", "pour"), ("action", "push")):
                continue
            n = self._first_raw.get(id(tok.word))
            after_the = n is not None and n > 0 and self.raw[n - 1].text in _DETERMINERS
            alone = tok.word.text.rstrip().endswith((".", ",", "!", ";")) and actor is prev \
                and not after_the  # ("push ... the ... small - bowl": which bowl)
            no_noun = tok.word.text.lower().strip(",.!?") in ("little", "small") and (
                nxt is None or nxt.kind not in ("class", "colour", "one", "superlative",
                                                "ordinal", "relation"))
            if alone or no_noun:
                out[k] = Token("quantity", "little", tok.word, said=tok.word.text)
        return out

    def _thrown_at(self, i: int) -> str:
        """"toss the bottle at my grandson", "chuck the box over to my husband": a throw
        aimed at someone (anything after "at" but the bin, or "to my / your / his / her"),
        in the same step, is never a throw into the bin."""
        texts = self.texts
        said = (_typed(texts[i], self.vocab) or ("", ""))[1] or next(
            (v for k, v in self.lex.phrases.get((texts[i],), ()) if k == "action"), "")
        if said != "throw":
            return ""
        for k in range(i + 1, min(i + 9, len(texts))):
            if texts[k] in CONNECTORS or (_typed(texts[k], self.vocab) or ("", ""))[0] \
                    == "action" or texts[k] in _STORY_SUBJECTS - _POSSESSIVES or \
                    texts[k] in ("it's", "that's"):
                return ""  # (a new clause: "..., she's been picking at it", "it's doing me")
            after = texts[k + 1:k + 3]
            aimed = (texts[k] == "at" and after and after[0] not in _AT_TIMES and not (
                (_typed(after[-1], self.vocab) or ("", ""))[1] == "bin"
                or (_typed(after[0], self.vocab) or ("", ""))[1] == "bin")) or (
                texts[k] == "to" and after[:1] and after[0] in _AIMED_AT)
            if aimed:
                return " ".join(texts[i:k + 3])
        return ""

    def _without_statements(self, tokens: list[Token]) -> list[Token]:
        """"..., my mother embroidered that", "..., we got those at the market": a clause
        after something of the command that starts with someone other than the robot as its
        subject, and holds no action, marker or measure, tells; it asks for nothing, so it is
        left out (its unknown words too)."""
        def where(tok: Token) -> int | None:
            n = self._first_raw.get(id(tok.word))
            return None if n is None else self.clause[n]

        first = min((c for t in tokens if t.kind == "action" or t.kind in NP_KINDS
                     if (c := where(t)) is not None), default=None)
        if first is None or not any(t.kind == "action" for t in tokens):
            return tokens
        starts: dict[int, str] = {}  # clause -> its first word
        seconds: dict[int, str] = {}  # clause -> its second word
        for n, r in enumerate(self.raw):
            if self.clause[n] in starts:
                seconds.setdefault(self.clause[n], r.text)
            starts.setdefault(self.clause[n], r.text)
        described = {self.clause[n] for n in range(1, len(self.raw))
                     if self._says_what_it_is_like(n)}
        told = set()
        for clause, text in starts.items():
            it_is = text == "it" and seconds.get(clause) in (
                "has", "have", "had", "got", "is", "was", "looks", "smells")  # "it have juice"
            if clause <= first or (text not in _SUBJECTS and clause not in described
                                   and not it_is) or seconds.get(clause) in _REPORTING:
                continue  # ("..., sorry, he says the cereal": his words, said for him)
            inside = [t for t in tokens if where(t) == clause]
            second_word = seconds.get(clause, "")
            acts = [t for t in inside if t.kind == "action"
                    and second_word not in split_tokens(t.said or "")]  # (not "i need" itself)
            mine = text == "i" and len(acts) == 1 and all(
                t.kind in ("it", "pronoun", "action") for t in inside) and (
                (_typed(second_word, self.vocab) or ("", ""))[0] == "action"
                or (second_word in ("need", "want", "have", "will", "can", "must")
                    and acts[0].word.text.lower().strip(",.!?") != second_word))
            # ("..., I clean", "..., I clean with it", "..., I need to clean here")
            said_no = second_word in ("no", "nuh", "na") and text in _SUBJECTS and \
                not any(self.clause[n] == clause and r.text in ("want", "wants", "wan", "need",
                                                                "needs")
                        and self.raw[n - 1].text in ("no", "nuh", "na")
                        for n, r in enumerate(self.raw) if n > 0)  # ("she no want it": off)
            kinds = ("action", "cancel", "negation", "quantity", "amount", "control") + (
                () if said_no else ("repair",))  # ("..., mama no like dirty": her "no")
            ours = text in ("we'll", "we") and self._action_word(second_word)
            # ("..., we'll wash the cup after": their own job)
            if mine or ours or not any(t.kind in kinds for t in inside):
                told.add(clause)
        if not told:
            return tokens
        self.notes.append("a statement after the command was left out")
        self._keep_unknown(lambda n: self.clause[n] not in told)
        return [t for t in tokens if where(t) not in told]

    def _keep_unknown(self, keep: Callable[[int], bool]) -> None:
        """Keep the unknown words whose raw index passes `keep` (the rest were left out)."""
        kept = [(w, n) for w, n in zip(self.unknown, self._unknown_at, strict=True) if keep(n)]
        self.unknown = [w for w, _ in kept]
        self._unknown_at = [n for _, n in kept]

    def addressed_to_the_robot(self, tokens: list[Token]) -> list[Token]:
        """"Okay nana, you say give me, and then the thing. Robot, give nana the red cup.":
        when the robot is called by name to start a sentence, what came before was said to
        someone else (it is dropped, with its unknown words, if a command follows)."""
        raw = self.raw
        called = [n for n, r in enumerate(raw) if n > 0 and r.text in _ROBOT_NAMES
                  and r.word.text.rstrip().endswith((",", ":", "!", "."))
                  and raw[n - 1].word is not r.word
                  and raw[n - 1].word.text.rstrip().endswith((".", "!", "?", ";"))]
        if not called:
            return tokens
        cut = called[-1]
        after = {id(r.word) for r in raw[cut + 1:]}
        rest = [t for t in tokens if id(t.word) in after]
        if not any(t.kind == "action" for t in rest) or len(rest) == len(tokens):
            return tokens
        self.notes.append("what was said before 'Robot,' was for someone else")
        self._keep_unknown(lambda n: n > cut)
        return rest

    def says_where_it_is(self) -> bool:
        """"... is in / on ...": the words describe where something is."""
        def copula(raw: _Raw) -> bool:
            said = raw.word.text.lower().strip(",.!?")
            return said in ("is", "are") or said.endswith("'s")

        return any(copula(a) and b.text in PREPOSITIONS and a.word is not b.word
                   for a, b in itertools.pairwise(self.raw))

    def _says_what_it_is_like(self, n: int) -> bool:
        """raw[n] says what a thing is like: "the red one's cracked", "the bowl is dirty"."""
        def thing(text: str) -> bool:
            return text == "one" or (_typed(text, self.vocab) or ("", ""))[0] == "class"

        said = self.raw[n].word.text.lower().strip(",.!?…-")
        if said in ("is", "are", "was", "were", "looks", "seems"):
            return thing(self.raw[n - 1].text)
        return said.endswith("'s") and thing(said[:-2])

    @staticmethod
    def _there_after_place(tokens: list[Token]) -> list[Token]:
        """"put it into the cup there", "pour it in the bowl there": a place named after
        "in" / "on" and then "there" is one place; "there" says no second one."""
        out: list[Token] = []
        for k, tok in enumerate(tokens):
            if tok.kind == "pronoun" and tok.value in ("there", "here") and k >= 2 and \
                    tokens[k - 1].kind in ("class", "one") and not tokens[k - 1].word.text.rstrip(
                    ).endswith((",", ".", ";", "!", "?", "-")):
                start = k - 1
                while start > 0 and tokens[start - 1].kind in ("colour", "superlative",
                                                               "ordinal"):
                    start -= 1
                if start > 0 and tokens[start - 1].kind == "prep":
                    continue
            out.append(tok)
        return out

    def _keep_hold(self, tokens: list[Token]) -> list[Token]:
        """"dump out the blue cup in the bin, but hang on to it": only the contents go, the
        cup stays in the gripper (an empty, not a throw)."""
        if not any(t.kind == "control" and t.value == "keep" for t in tokens):
            return tokens
        self.notes.append("the object is kept: its contents go")
        k = next(n for n, t in enumerate(tokens) if (t.kind, t.value) == ("control", "keep"))
        last_action = max((n for n, t in enumerate(tokens[:k]) if t.kind == "action"),
                          default=None)
        kept = set()
        if last_action is not None:  # "..., but cup you keep", "..., keep the cup": kept
            spans = _np_spans(tokens)
            kept = {n for a, b in spans if (b == k and a > last_action + 1 and tokens[a - 1]
                                            .kind != "prep") or (a == k + 1 and b == len(tokens))
                    for n in range(a, b)}
        return [Token("action", "flush", t.word) if (t.kind, t.value) == ("action", "throw")
                else t for n, t in enumerate(tokens)
                if (t.kind, t.value) != ("control", "keep") and n not in kept]

    @staticmethod
    def _side_words(tokens: list[Token]) -> list[Token]:
        """"left cup on the plate, right cup in the small bowl": left / right right before a
        noun say which one (the leftmost from the person's side), not where to go."""
        out = list(tokens)
        for k, tok in enumerate(out[:-1]):
            if tok.kind == "control" and tok.value in ("left", "right") and not tok.said and \
                    out[k + 1].kind in ("class", "one") and \
                    not tok.word.text.rstrip().endswith((",", ".", "!", "?", "-", ";")):
                out[k] = Token("ordinal", "leftmost" if tok.value == "left" else "rightmost",
                               tok.word)
        return out

    def _for_me(self, tokens: list[Token]) -> list[Token]:
        """"grab the milk for me", "snag the pink cup for me": a pick for the person is a
        hand-over."""
        ends = [n for n in range(len(self.texts) - 1)
                if self.texts[n] == "for" and self.texts[n + 1] == "me"]
        if not ends:
            return tokens
        out = list(tokens)
        for end in ends:
            word = self.raw[end].word
            before = [k for k, t in enumerate(out) if t.kind == "action"
                      and t.word.t_start <= word.t_start]
            pick = out[before[-1]] if before else None
            said = pick.word.text.lower().strip(",.!?") if pick is not None else ""
            if pick is not None and pick.value == "pick" and \
                    said in ("grab", "get", "snag", "nab", "take") and not any(
                    t.kind == "action" and t.word.t_start > pick.word.t_start
                    and t.word.t_start <= word.t_start for t in out):
                out[before[-1]] = Token("action", "pass", pick.word)
                self.notes.append("a pick 'for me' is a hand-over")
        return out

    @staticmethod
    def _bin_verb(tokens: list[Token]) -> list[Token]:
        """"bin that", "... and then bin the rubbish": the class word said where a step
        starts, before the thing, as a verb, is a throw."""
        out = list(tokens)
        for k, tok in enumerate(out[:-1]):
            starts = k == 0 or out[k - 1].kind in ("connector", "repair") or out[
                k - 1].word.text.rstrip().endswith((",", ".", ";", "!"))  # "..., bin it"
            if tok.kind == "class" and tok.value == "bin" and starts and \
                    out[k + 1].kind in ("pronoun", "colour", "class", "one", "it"):
                out[k] = Token("action", "throw", tok.word)
        return out

    def _light_verbs(self, tokens: list[Token]) -> list[Token]:
        """"give the table a wipe" is a wipe: the action said as a noun replaces "give";
        "give the blue cup a splash" is a little poured into it."""
        for k, tok in enumerate(tokens):
            if tok.kind == "quantity" and tok.said in _POURED_AMOUNTS and k >= 2 and \
                    tokens[0].kind == "action" and tokens[0].word.text.lower().strip(
                        ",.!?") in _LIGHT_VERBS and all(t.kind in NP_KINDS
                                                        for t in tokens[1:k]):
                self.notes.append(f"'{tokens[0].word.text} ... {tok.said}' is a pour")
                return [Token("action", "pour", tokens[0].word),
                        Token("prep", "into", tokens[1].word), *tokens[1:]]
            if tok.kind != "action" or k == 0:
                continue
            pos = self._first_raw.get(id(tok.word))
            if pos is None or pos == 0 or self.raw[pos - 1].text not in _NOMINAL:
                continue
            light = next((m for m in range(k - 1, -1, -1) if tokens[m].kind in (
                "action", "connector")), None)  # ("take the cloth and give it a wipe")
            if light is not None and tokens[light].kind == "action" and \
                    tokens[light].value != tok.value and \
                    tokens[light].word.text.lower().strip(",.!?") in _LIGHT_VERBS:
                self.notes.append(f"'{tokens[light].word.text} ... a {tok.word.text}' is "
                                  f"a {tok.value}")
                moved = tokens[k]
                return self._light_verbs(tokens[:light] + [moved] + tokens[light + 1:k]
                                         + tokens[k + 1:])
        return tokens

    def _phrase_ends(self) -> list[int]:
        """Where a phrase starting at each raw token must end: at the first word the
        recogniser closed with punctuation ("the rubbish, bin it" holds no "rubbish bin";
        the markers "no, don't" and "wait, no" may run over a comma). One backward pass:
        fusion reads the utterance again after every word."""
        ends = [len(self.raw)] * len(self.raw)
        end = len(self.raw)
        for n in range(len(self.raw) - 1, -1, -1):
            last_of_word = n + 1 == len(self.raw) or self.raw[n + 1].word is not self.raw[n].word
            if last_of_word and self.raw[n].word.text.rstrip().endswith(
                    (",", ".", ";", ":", "!", "?", "…", "-")) and not (
                    self.raw[n].text in _OPEN_ENDS
                    and self.raw[n].word.text.rstrip().endswith(("...", "…", "-"))):
                end = n + 1  # ("away from... me": a search for the word, the phrase goes on)
            ends[n] = end
        return ends

    def _clauses(self) -> list[int]:
        """The clause of each raw token: a clause ends at punctuation (the recogniser's
        comma, full stop, dash) and before a word that opens a subordinate clause."""
        ids, k = [], 0
        for n, r in enumerate(self.raw):
            if r.text in _SUBORDINATORS and n > 0:
                k += 1
            ids.append(k)
            last_of_word = n + 1 == len(self.raw) or self.raw[n + 1].word is not r.word
            if last_of_word and r.word.text.rstrip().endswith((",", ".", ";", ":", "!", "?",
                                                               "…", "-")):
                k += 1
        return ids

    def _commands_in(self, clause: int, ids: list[int]) -> bool:
        """Whether a clause holds anything a command is made of (worked out once for all
        clauses: a long utterance full of unknown words asks this for every word)."""
        if self._command_clauses is None:
            found: set[int] = set()
            for n, r in enumerate(self.raw):
                if ids[n] in found:
                    continue
                for kind, _ in self._known(r.text) or ():
                    if kind in ("action", "class", "colour", "pronoun", "quantity", "relation",
                                "superlative", "ordinal") or (kind == "control" and r.text
                                                              not in ("me", "back")):
                        found.add(ids[n])
                        break
            self._command_clauses = found
        return clause in self._command_clauses

    def _in_a_story(self, i: int) -> bool:
        """Word i is in something the speaker tells before asking ("my late husband always
        used that blue cup, ..., would you put it on the plate"): its clause has a subject
        before it (my, I, she...) and no action word, and a later clause has one."""
        ids = self.clause
        here = ids[i]
        start = self._clause_start(i)
        if not any(t in _STORY_SUBJECTS for t in self.texts[start:i + 1]):
            return False
        acted = [ids[n] for n, r in enumerate(self.raw)
                 if any(kind == "action" for kind, _ in self._known(r.text) or ())]
        return here not in acted and any(c > here for c in acted)

    def _clause_start(self, i: int) -> int:
        """The first raw token of token i's clause."""
        here = self.clause[i]
        return next(n for n in range(i + 1) if self.clause[n] == here)

    def _action_word(self, text: str) -> bool:
        """text alone says an action (a verb of the vocabulary, or a one-word phrase)."""
        return (_typed(text, self.vocab) or ("", ""))[0] == "action" or any(
            k == "action" for k, _ in self.lex.phrases.get((text,), ()))

    def _said_where_or_how(self, i: int) -> int:
        """How many words from i say where or how something is ("the plate's a bit far", "it
        is a bit close to me", "my hand's a bit wobbly"): after "is" or a "'s", a few degree
        words, then "far", "close to me" or a word the robot does not know; else 0."""
        prev = self.texts[i - 1] if i > 0 else ""
        if not (prev in ("is", "are", "was", "looks") or prev.endswith("'s")):
            return 0
        for n, text in enumerate(self.texts[i:i + 4]):
            if text in ("far", "faraway"):
                return n + 1
            if text in ("close", "near") and self.texts[i + n + 1:i + n + 3] in (
                    ["to", "me"], ["me"]):  # "it is a bit close to me"
                return n + 1 + self.texts[i + n + 1:i + n + 3].index("me") + 1
            if n > 0 and _typed(text, self.vocab) is None and \
                    text not in self.lex.phrase_words and text.isalpha():
                return n + 1  # "my hand's a bit wobbly", "the plate's a bit sticky"
            if text not in _DEGREE_WORDS:
                return 0
        return 0

    def _harmless(self, i: int) -> bool:
        """An unknown word that cannot change the program: an adverb ("awfully"), a
        describing word right before a known noun ("the dirty plate", "the lovely cup") or
        after "is" ("it's gone cold", "the plate's sticky"), or a word in an aside that holds
        nothing of a command ("..., I'm having toast on it"). A word after "the", "a",
        "this" may be the object itself ("the banana"): never harmless."""
        text = self.texts[i]
        if len(text) <= 4 and self.raw[i].word.text.rstrip(",.!? ").endswith("-") and (
                i + 1 == len(self.raw) or self.raw[i + 1].word is not self.raw[i].word):
            self.notes.append(f"'{text}-' was cut off")
            return True  # "the cu-, the cup", "on the pl- no, in the box": a word begun again
        if text in self.lex.soundalike:
            return False  # a known mishearing that does not fit here: ask
        prev = self.texts[i - 1] if i > 0 else ""
        if prev not in _DETERMINERS and (prev in _COPULAS or prev.endswith("'s")):
            self.notes.append(f"'{text}' taken as a description")
            return True
        if prev not in _DETERMINERS and self._in_a_story(i):
            self.notes.append(f"'{text}' is in a story told before the command")
            return True
        for n in (1, 2, 3):  # "the spoon - no - cup": the word is taken back at once
            after = self.texts[i + 1 + n] if i + 1 + n < len(self.texts) else ""
            if tuple(self.texts[i + 1:i + 1 + n]) in self.lex.repair and (
                    after in _DETERMINERS or (_typed(after, self.vocab) or ("", ""))[0] in (
                    "class", "colour")):
                self.notes.append(f"'{text}' was corrected")
                return True
        ends_clause = i + 1 == len(self.texts) or self.clause[i + 1] != self.clause[i]
        if prev == "you" and ends_clause:  # "the white cup, you genius.": a name for the robot
            self.notes.append(f"'you {text}' is a way of calling the robot")
            return True
        before = self.texts[i - 2] if i > 1 else ""
        if (prev in ("a", "an") and (before in _COPULAS or before.endswith("'s") or before in (
                "they're", "you're", "we're"))) or (i - 1 in self._described and prev not in
                                                    _DETERMINERS):
            # "the yellow one was a wedding present", "they're a pair": what it is, not which
            self._described.add(i)
            self.notes.append(f"'{text}' taken as a description")
            return True
        ids = self.clause
        size = self._clause_size[ids[i]]
        if not self._commands_in(ids[i], ids) and (prev not in _DETERMINERS or size >= 4):
            # (a bare "..., the banana" may be the object itself: asked about)
            self.notes.append(f"'{text}' is in an aside")
            return True
        if text.endswith("ly") and len(text) > 4:
            self.notes.append(f"'{text}' taken as a manner word")
            return True
        nxt = self.texts[i + 1] if i + 1 < len(self.texts) else None  # right before it
        if nxt is not None and (nxt == "one" or (_typed(nxt, self.vocab) or ("", ""))[0]
                                == "class"):
            self.notes.append(f"'{text}' taken as describing the {nxt}")
            return True
        return False

    def _one_is_head(self, i: int, j: int) -> bool:
        """"one" names a thing ("the blue one"), not a number, unless a unit follows; after a
        colour or "that" it names a thing even before a number ("that red one sixty")."""
        prev = self.texts[i - 1] if i > 0 else ""
        if (_typed(prev, self.vocab) or ("", ""))[0] in ("colour", "pronoun") or prev in (
                "the", "big", "small", "other", "left", "right"):
            return True
        if set(self.texts[i:j]) == {"one"}:
            return True  # "oops. one, one, that one": said again, not "one one"
        if j < len(self.texts):
            nxt = _typed(self.texts[j], self.vocab)
            if nxt is not None and nxt[0] == "control" and nxt[1] in _UNIT_GROUPS:
                return False
        return j - i == 1

    def _known(self, text: str) -> tuple[tuple[str, str], ...] | None:
        """The typed tokens a single known word stands for (vocabulary or phrase table)."""
        phrase = self.lex.phrases.get((text,))
        if phrase is not None:
            return phrase
        typed = _typed(text, self.vocab)
        return None if typed is None else (typed,)

    def _stem(self, text: str) -> tuple[tuple[str, str], ...] | None:
        """"putting" -> put, "pours" -> pour, "wiped" -> wipe, "bowl's" -> bowl, "pourin'"
        -> pour (the g dropped)."""
        options: list[str] = []
        if text.endswith("'s"):
            options.append(text[:-2])
        if text.endswith("in") and len(text) > 4:
            text += "g"
        if text.endswith("ing") and len(text) > 5:
            base = text[:-3]
            options += [base, base + "e"]
            if len(base) > 2 and base[-1] == base[-2]:
                options.append(base[:-1])  # putting -> put
        if text.endswith("ed") and len(text) > 4:
            options += [text[:-2], text[:-1]]
        if text.endswith("s") and len(text) > 3:
            options.append(text[:-1])
        for option in options:
            found = self._known(option)
            if found and all(k != "pronoun" for k, _ in found):
                return found
        return None


# ------------------------------------------------------------------ 3-5: structure
def _same(a: Token, b: Token) -> bool:
    return a.kind == b.kind and a.value == b.value


_MOVES = frozenset(("put", "push"))


def collapse_restarts(tokens: list[Token]) -> list[Token]:
    """"pick, pick this, this cup" -> "pick this cup"; "put, um, pick this" -> "pick this";
    "move the plate, push it, away" -> "push the plate away"; "sling the box over to me" ->
    a hand-over; "on... on my left" -> "on my left"."""
    out: list[Token] = []
    for k, tok in enumerate(tokens):
        if out and out[-1].kind == "prep" and tok.said.split()[:1] == [out[-1].word.text.lower(
                ).strip(",.!?…-")] and tok.kind in ("ordinal", "superlative", "relation"):
            out[-1] = tok  # "the one on... on my left"
            continue
        if tok.kind == "action" and out:
            start = next((n for n in range(len(out) - 1, -1, -1) if out[n].kind == "action"),
                         None)
            negated = start is not None and start > 0 and out[start - 1].kind == "negation"
            if start is not None and not negated and not any(
                    t.kind in ("connector", "repair", "cancel") for t in out[start:]):
                # (not "don't put it on the plate, put it in the bowl": the second is the step)
                said = out[start + 1:]
                nxt = tokens[k + 1] if k + 1 < len(tokens) else None
                if out[start].value in _MOVES | {"pass"} and tok.value in _MOVES and \
                        nxt is not None and nxt.kind == "it" and said and \
                        not any(t.kind == "prep" for t in said):
                    # "move the plate, push it": the second verb says the first again
                    out[start] = tok
                    continue
                if out[start].value == tok.value and nxt is not None and nxt.kind == "it" \
                        and said:
                    continue  # "pour it into the white cup, tilt it about seventy degrees"
                if out[start].value == "throw" and tok.value == "pass" and said:
                    out[start] = tok  # "sling the box over to me": to a person is a hand-over
                    continue
        if out and _same(out[-1], tok) and tok.kind in ("action", "pronoun", "class", "colour"):
            continue
        if out and out[-1].kind == "action" and tok.kind == "action" and not (
                len(out) >= 2 and out[-2].kind == "negation") and not (
                out[-1].value == "put_down" and len(out[-1].said.split()) > 1):
            # ("don't put it down. bring"; "Put it down. Home." is two steps, but "return
            # to your starting position" one)
            out[-1] = tok  # an action abandoned at once for another
            continue
        if (len(out) >= 2 and tok.kind == "action" and out[-1].kind in ("it", "prep")
                and out[-2].kind == "action" and out[-2].value in (tok.value, "put")):
            del out[-2:]  # "put it... put it back down"
            out.append(tok)
            continue
        out.append(tok)
        # a repeated pair: "pick this, pick this cup"
        if (len(out) >= 4 and _same(out[-1], out[-3]) and _same(out[-2], out[-4])
                and out[-4].kind in NP_KINDS | {"action"}
                and not (out[-1].kind == out[-2].kind == "pronoun")):  # ("that there, that
            # there": each pointed at something else)
            del out[-2:]
    return out


def _sentence_ends(word: Word) -> bool:
    text = word.text.rstrip()
    return text.endswith((".", "!", "?")) and not text.endswith(("..", "…"))


def np_end(tokens: Sequence[Token], i: int) -> int:
    """End (exclusive) of the noun phrase starting at tokens[i]: it runs over NP tokens until
    a second head ("the cup the bowl") or a new determiner-like word after its head ("the cup
    that bowl"); a relation carries its landmark with it."""
    j, head, in_landmark = i, False, False
    while j < len(tokens) and tokens[j].kind in NP_KINDS:
        kind = tokens[j].kind
        if j > i and _sentence_ends(tokens[j - 1].word):
            break  # "that. Bin.": a full stop ends the phrase
        if kind == "relation":
            in_landmark, head = True, False
        elif head and not in_landmark:
            break  # a new phrase starts after this one's noun
        elif head and in_landmark:
            break
        elif kind in ("class", "one"):
            head = True
        elif kind == "colour" and j > i and tokens[j - 1].kind == "colour":
            break  # "not the blue, the green": two colours are two phrases
        j += 1
    return max(j, i + 1)


def _np_spans(tokens: list[Token]) -> list[tuple[int, int]]:
    """[start, end) of each noun phrase; a relation joins its landmark to the phrase."""
    spans: list[tuple[int, int]] = []
    i = 0
    while i < len(tokens):
        if tokens[i].kind in NP_KINDS:
            j = np_end(tokens, i)
            spans.append((i, j))
            i = j
        else:
            i += 1
    return spans


def _apply_repair(before: list[Token], repair: list[Token], notes: list[str],
                  negated: Collection[str] = ()) -> list[Token]:
    content = [t for t in repair if t.kind not in ("connector", "prep")
               and (t.kind, t.value) != ("control", "finish")]
    if not content:
        preps = [k for k, t in enumerate(before) if t.kind == "prep"]
        if any(t.kind == "prep" for t in repair) and preps:
            # "on the plate - no, on the - hmm, I don't know": the place is taken back
            notes.append("the place was taken back")
            end = next((sp[1] for sp in _np_spans(before) if sp[0] > preps[-1]), len(before))
            # (an "open" token: the step has lost its place, so the robot asks where)
            return [*before[:preps[-1]], Token("open", "place", before[preps[-1]].word),
                    *before[end:]]
        return before
    first = content[0]
    sides = {"left": "leftmost", "right": "rightmost"}
    said_sides = [t for t in before if t.kind == "control" and t.value in sides]
    if first.kind == "ordinal" and first.value in sides.values() and said_sides and (
            len(content) == 1 or content[1].kind not in NP_KINDS):
        # "push the red cup to the left... er no, the right": the side the push goes to
        first = Token("control", next(k for k, v in sides.items() if v == first.value),
                      first.word)
        content = [first, *content[1:]]
    elif first.kind == "control" and first.value in sides and not said_sides and any(
            t.kind == "ordinal" and t.value in sides.values() for t in before):
        # "the cup on the right, no, left": the side of the cup
        side_at = max(i for i, t in enumerate(before)
                      if t.kind == "ordinal" and t.value in sides.values())
        notes.append("the side was corrected")
        rest = content[1:]
        if rest and rest[0].kind == "ordinal" and rest[0].value == sides[first.value]:
            rest = [t for t in rest[1:] if t.kind != "one"]  # "..., left, the left one"
        return [*before[:side_at], Token("ordinal", sides[first.value], first.word),
                *before[side_at + 1:], *rest]
    if first.kind == "action":
        last = max((i for i, t in enumerate(before) if t.kind == "action"), default=None)
        if last is None:
            return before + repair
        dropped = before[last + 1:]
        # the objects said with the old action carry over, not its place ("put it on the
        # plate, no, give it here": the plate was where, not what)
        targets = {k for sp in _np_spans(dropped) if sp[0] > 0 and dropped[sp[0] - 1].kind
                   == "prep" for k in range(*sp)} if first.value != before[last].value else set()
        kept_np = [t for k, t in enumerate(dropped) if t.kind in NP_KINDS and k not in targets]
        notes.append(f"the action was corrected to {first.value!r}")
        rest = list(repair)
        place_at = next((k for k, t in enumerate(rest) if t.kind == "prep"), len(rest))
        places = {k for sp in _np_spans(dropped) if sp[0] > 0 and dropped[sp[0] - 1].kind
                  == "prep" for k in range(*sp)}
        moved = [t for k, t in enumerate(dropped) if t.kind in NP_KINDS and k not in places]
        it_at = next((k for k, t in enumerate(rest[:place_at]) if t.kind == "it"), None)
        if not any(t.kind in NP_KINDS for t in rest) and kept_np:
            rest = rest[:1] + kept_np + rest[1:]
        elif it_at is not None and moved and place_at < len(rest) and not any(
                t.kind in NP_KINDS for t in rest[:place_at]):
            # "throw the box out, ah no, put it on the plate": it is the box
            rest = rest[:it_at] + moved + rest[it_at + 1:]
        return before[:last] + rest
    if first.kind in ("amount", "quantity"):
        last = max((i for i, t in enumerate(before) if t.kind in ("amount", "quantity")),
                   default=None)
        notes.append("the amount was corrected")
        if last is None:
            return before + repair
        return before[:last] + [first] + before[last + 1:] + content[1:]
    if first.kind == "control" and first.value in _DIRECTIONS | {"near"}:
        # "push it away... sorry, I mean toward the bottle": near replaces the direction
        last = max((i for i, t in enumerate(before)
                    if t.kind == "control" and t.value in _DIRECTIONS | {"near"}), default=None)
        notes.append("the direction was corrected")
        if last is None:
            return before + repair
        after = [t for t in before[last + 1:] if (t.kind, t.value) != ("control", "opposite")]
        return before[:last] + [first] + after + content[1:]  # ("the other way, I mean ...")
    if first.kind in NP_KINDS:
        spans = _np_spans(before)
        content = [t for t in repair if t.kind != "connector"]  # ("the red cup, on the plate")
        while content and content[0].kind == "prep":
            content = content[1:]
        new_spans = _np_spans(content)
        if not spans or not new_spans:
            return before + repair
        n0, n1 = new_spans[0]
        new_np = content[n0:n1]
        new_cls = {t.value for t in new_np if t.kind == "class"}
        same = [sp for sp in spans
                if new_cls & {t.value for t in before[sp[0]:sp[1]] if t.kind == "class"}]
        if not new_cls and len(spans) > 1 and any(
                (t.kind, t.value) == ("class", "bin") for t in before[spans[-1][0]:spans[-1][1]]):
            # "throw the red cup in the bin, no wait, the pink one": the bin has no colour
            spans = spans[:-1]
        last_action = max((k for k, t in enumerate(before) if t.kind == "action"), default=-1)
        own = [sp for sp in spans if sp[0] > last_action and before[sp[0] - 1].kind not in (
            "prep", "relation") and not any(t.kind == "it" for t in before[sp[0]:sp[1]])]
        said_as_place = next((t.kind for t in repair if t.kind != "connector"), "") == "prep"
        if same and own and same[-1][0] < last_action and not said_as_place and any(
                t.kind == "action" for t in before[:same[-1][0]]):
            # "put the red cup in the green bowl and then give me the plate... no, the blue
            # cup": the last step's own object is corrected, not a cup of an earlier step
            same = [own[-1]]
        if not new_cls and not same:
            # "small bowl on the plate. big one, I mean": a size corrects the one said with
            # a size, a colour the one said with a colour
            mods = {t.kind for t in new_np if t.kind in ("colour", "superlative", "ordinal")}
            same = [sp for sp in spans if mods & {t.kind for t in before[sp[0]:sp[1]]}]
        s0, s1 = same[-1] if same else spans[-1]
        old_np = before[s0:s1]
        beside_it = bool(new_np) and new_np[-1].kind == "relation" and n1 < len(content) and \
            content[n1].kind == "it"
        if beside_it:
            # "the red cup, no, the one next to it": it is the red cup, the landmark
            new_np = [*new_np, *(t for t in old_np if t.kind in ("colour", "class"))]
            n1 += 1
            after = content[n1:np_end(content, n1)] if n1 < len(content) and content[
                n1].kind in NP_KINDS else []
            if after and all(t.kind in ("colour", "one", "class") for t in after):
                # "..., the one next to it, the yellow one": the yellow one is the one
                new_np = [*(t for t in after if t.kind == "colour"), *new_np]
                n1 += len(after)
        if not any(t.kind == "class" for t in new_np[:next(
                (k for k, t in enumerate(new_np) if t.kind == "relation"), len(new_np))]) \
                and not all(t.kind == "pronoun" for t in new_np):  # (a bare "no, that")
            cls = [t for t in old_np if t.kind == "class" and t.value not in negated]
            if cls and (beside_it or not any(t.kind == "relation" for t in new_np)):
                # "the blue one": the one is the class said before
                heads = [k for k, t in enumerate(new_np) if t.kind == "one"]
                if heads:
                    new_np = new_np[:heads[0]] + cls[:1] + new_np[heads[0] + 1:]
                else:
                    new_np = new_np + cls[:1]
        notes.append("the object was corrected")
        return before[:s0] + new_np + before[s1:] + content[n1:]
    return before + repair


def _contradicts(a: Sequence[Token], b: Sequence[Token]) -> bool:
    """Two noun phrases name different things ("the red one" / "the blue cup")."""
    if any(t.kind == "superlative" and t.value == "other" for t in (*a, *b)):
        return True  # "this cup, not the other one": the other is another thing
    for kind in ("class", "colour", "superlative", "ordinal"):
        # ("the small bowl, ..., not the big one": the big one is another bowl)
        va = {t.value for t in a if t.kind == kind}
        vb = {t.value for t in b if t.kind == kind}
        if va and vb and not va & vb:
            return True
    return False


def _index_of(word: Word, words: Sequence[Word]) -> int | None:
    """Where the very word object stands in the utterance (None if it is not there)."""
    return next((n for n, w in enumerate(words) if w is word), None)


def _before_connectors(tokens: Sequence[Token], k: int) -> int:
    """The start of step k with the connectors said before it ("..., and then set it")."""
    while k > 0 and tokens[k - 1].kind == "connector":
        k -= 1
    return k


def _pause_between(first: Token, second: Token, words: Sequence[Word]) -> bool:
    """A comma or a full stop falls between two tokens' words ("if it is not problem, the
    plate you wipe": the "not" ends before the plate)."""
    a, b = _index_of(first.word, words), _index_of(second.word, words)
    if a is None or b is None or b <= a:
        return False
    return any(w.text.rstrip().endswith((",", ".", "!", "?", ";")) for w in words[a:b])


def _take_back(out: list[Token], negated: Sequence[Token], rest: Sequence[Token],
               notes: list[str]) -> bool:
    """"pick it up - no, not that one" with nothing said instead: the object it matches
    (the last one said that it does not contradict) is taken back, so the step has no object
    and the robot asks. False when something replaces it ("not the red one, the blue one")
    or nothing matches ("the cup, not the bowl")."""
    end = next((k for k, t in enumerate(rest) if t.kind in ("action", "connector", "cancel")),
               len(rest))
    if any(t.kind in NP_KINDS for t in rest[:end]):
        return False
    spans = [sp for sp in _np_spans(out) if not _contradicts(out[sp[0]:sp[1]], negated)]
    if not spans:
        return False
    a, b = spans[-1]
    if all(t.kind == "repair" for t in out[b:]):
        while a > 0 and out[a - 1].kind in ("prep", "connector"):
            a -= 1  # "..., and the blue one": the "and" goes with it
    del out[a:b]
    notes.append("an object was taken back")
    return True


def _opens_clause(tok: Token, words: Sequence[Word]) -> bool:
    """"actually, don't": the word starts what is said (not "I don't want it swimming")."""
    k = _index_of(tok.word, words)
    if k is None or k == 0:
        return True
    before = words[k - 1].text.strip().lower()
    return before.endswith((",", ".", "!", "?", "-", "…")) or before.strip(",.!?") in (
        "no", "oh", "actually", "please", "just", "wait", "and", "but", "so", "now")


_CAUTIONS = frozenset(("spill", "drown", "overfill", "flood", "splash", "slop", "drip",
                       "rush", "hurry", "overdo", "knock"))


def _a_caution(tok: Token, words: Sequence[Word]) -> bool:
    """"bowl, twenty degrees, don't drown it", "don't spill it": how to do it, no cancel."""
    k = _index_of(tok.word, words)
    if k is None or k + 1 >= len(words):
        return False
    return words[k + 1].text.lower().strip(",.!?") in _CAUTIONS and k > 0


def apply_structure(tokens: list[Token], notes: list[str],
                    words: Sequence[Word] = ()) -> tuple[list[Token], str]:
    """Cancels, negations and repairs applied; returns the tokens and the cancel phrase (or
    "")."""
    # a cancel drops everything before it; an object after it (no action) is a correction
    cancelled = ""
    for i in range(len(tokens) - 1, -1, -1):
        if tokens[i].kind == "cancel":
            after = tokens[i + 1:]
            if after and after[0].kind in NP_KINDS and tokens[i].value in _FORGET:
                # "and the blue one... no, forget the blue one": that object is taken back
                tokens = tokens[:i] + [Token("negation", "not", tokens[i].word)] + after
            elif any(t.kind == "action" for t in after):
                notes.append(f"{tokens[i].value!r}: what came before was called off")
                before = tokens[:i]
                if any(t.kind == "it" for t in after) and not any(
                        t.kind in NP_KINDS for t in after):
                    # "clean the big bowl, no, don't do that. push it towards me": it = the bowl
                    last = max((k for k, t in enumerate(before) if t.kind == "action"),
                               default=None)
                    if last is not None:
                        after = _apply_repair(before[last:], after, notes)
                tokens = after
            elif (any(t.kind in NP_KINDS for t in after) and (
                    not tokens[i].word.text.rstrip().endswith((",", ".", "!", "?", "-", "…"))
                    or tokens[i].value in _CORRECTING_CANCELS)) or (
                    tokens[i].value in _CORRECTING_CANCELS and any(
                        t.kind == "control" and t.value in _DIRECTIONS for t in after)):
                # ("slide the bottle towards me, actually no, to my left": the direction)
                # "no, forget the bottle, the towel": a correction, not a cancel
                tokens = tokens[:i] + [Token("repair", tokens[i].value, tokens[i].word)] + after
            else:
                cancelled = tokens[i].value
                tokens = tokens[:i]
            break
    # negation: "don't pour it" drops that step, "not the red one" drops that object
    out: list[Token] = []
    skip_until_break = False
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        if tok.kind == "negation" and tok.word.text.rstrip().endswith(("...", "…", "-")):
            i += 1  # "I don't... just put it back": a thought trailing off negates nothing
            continue
        if tok.kind == "negation":
            nxt = tokens[i + 1] if i + 1 < len(tokens) else None
            if tok.value != "not" and out and tok.word.text.rstrip().endswith(
                    (",", "-", ".", "!")) and any(t.kind == "action" for t in tokens[i + 1:]):
                # "throw the towel away - no no, don't, just wipe the bowl": that step is off
                notes.append(f"{tok.value!r}: what came before was called off")
                out = []
                i += 1
                continue
            if nxt is not None and nxt.kind == "action":
                skip_until_break = True
                notes.append(f"not {nxt.value}: that step was left out")
                i += 2  # the negated action and what follows it, to the next step
                continue
            if nxt is not None and nxt.kind in NP_KINDS and _pause_between(tok, nxt, words):
                notes.append("a 'not' that ends before the next thing said negates nothing")
                i += 1
                continue
            if nxt is not None and nxt.kind in NP_KINDS:
                j = np_end(tokens, i + 1)
                if _take_back(out, tokens[i + 1:j], tokens[j:], notes):
                    i = j
                    continue
                out.append(Token("repair", "not", tok.word, said=" ".join(
                    t.value for t in tokens[i + 1:j] if t.kind == "class")))
                notes.append("an object said with 'not' was left out")
                i = j
                continue
            if nxt is not None and nxt.kind == "control" and nxt.value in _DIRECTIONS:
                # "push it left, no, not left": that direction is taken back
                last = max((k for k, t in enumerate(out)
                            if t.kind == "control" and t.value == nxt.value), default=None)
                if last is not None:
                    del out[last]
                notes.append(f"not {nxt.value}: taken back")
                i += 2
                continue
            if nxt is not None and nxt.kind in ("quantity", "amount"):
                out.append(Token("repair", "not", tok.word))  # "not all of it, just a bit"
                i += 2
                continue
            if _a_caution(tok, words):
                notes.append("'don't spill it': a caution, not a cancel")
                i += 1
                continue
            if tok.value != "not" and not any(t.kind in NP_KINDS or t.kind == "action"
                                              for t in tokens[i + 1:]) and \
                    _opens_clause(tok, words):
                cancelled = tok.value  # "wipe the table, actually, don't"
                out = []
                break
            i += 1
            continue
        if skip_until_break:
            if tok.kind in ("connector", "repair", "action"):
                skip_until_break = False
            else:
                i += 1
                continue
        out.append(tok)
        i += 1
    if not any(t.kind != "repair" for t in out) and not cancelled and any(
            t.kind == "negation" for t in tokens) and not any(t.kind == "action" for t in out):
        cancelled = "don't"
    if len(out) >= 2 and out[-1].kind == "repair" and out[-1].value != "not":
        spans = _np_spans(out[:-1])
        if len(spans) >= 2 and spans[-1][1] == len(out) - 1 and spans[-2][1] == spans[-1][0]:
            # "give me the small bowl, the big one, sorry": the marker said after the fix
            s0 = spans[-1][0]
            out = [*out[:s0], out[-1], *out[s0:-1]]
    # repairs, left to right
    result: list[Token] = []
    segment: list[Token] | None = None
    negated: set[str] = set()  # "not the bottle, the white one": no white bottle
    for tok in out:
        if tok.kind == "repair":
            if segment is not None:
                result = _apply_repair(result, segment, notes, negated)
                negated = set()
            negated |= set(tok.said.split()) if tok.value == "not" else set()
            segment = []
            continue
        if segment is None:
            result.append(tok)
        else:
            segment.append(tok)
    if segment is not None:
        result = _apply_repair(result, segment, notes, negated)
    return result, cancelled


def merge_appositions(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"the mug, the blue one": a phrase headed by "one" right after a noun refines it."""
    spans = _np_spans(tokens)
    for (a0, a1), (b0, b1) in itertools.pairwise(spans):
        if a1 != b0:
            continue
        first, second = tokens[a0:a1], tokens[b0:b1]
        if tokens[a1 - 1].word.text.rstrip().endswith((".", "!", "?")) and [
                t.kind for t in second] == ["class"] and not any(t.kind == "action"
                                                                 for t in tokens):
            continue  # "Grey one. Bin.": the thing, then where it goes
        if a0 > 0 and tokens[a0 - 1].kind == "negation":
            continue  # "not the bottle, the white one": the second is another thing
        if any(t.kind == "one" for t in first) and not any(
                t.kind in ("class", "pronoun") for t in first) and [
                t.kind for t in second] == ["class"]:
            # "wipe the one on the right, the cup": the noun said after names the one
            notes.append("a second description of the same object")
            merged = [*tokens[:a0], *(t if t.kind != "one" else second[0] for t in first),
                      *tokens[b1:]]
            return merge_appositions(merged, notes)
        if [t.kind for t in second[:2]] == ["one", "relation"] and not any(
                t.kind in ("relation", "pronoun") for t in first) and any(
                t.kind == "class" for t in first):
            # "in the bowl, the one by the bin": the bowl by the bin
            notes.append("a second description of the same object")
            return merge_appositions([*tokens[:a1], *second[1:], *tokens[b1:]], notes)
        if [t.kind for t in first] == ["class"] and not any(
                t.kind in ("pronoun", "relation") for t in second) and any(
                (t.kind, t.value) == ("class", first[0].value) for t in second):
            # "the cup, the red cup": the same thing said again, more exactly
            notes.append("a second description of the same object")
            return merge_appositions([*tokens[:a0], *tokens[b0:]], notes)
        heads = [t for t in second if t.kind in ("class", "pronoun", "relation")]
        if heads or not any(t.kind == "one" for t in second) or not any(
                t.kind == "class" for t in first):
            continue
        mods = list({(t.kind, t.value): t for t in second
                     if t.kind in ("colour", "superlative", "ordinal")}.values())
        if any(t.kind == m.kind for t in first for m in mods):
            continue  # "the red cup, the blue one": a correction without its marker
        notes.append("a second description of the same object")
        merged = tokens[:a0] + mods + first + tokens[b1:]
        return merge_appositions(merged, notes)
    return tokens


def _past_colours(tokens: list[Token], k: int) -> int:
    while k < len(tokens) and tokens[k].kind == "colour":
        k += 1
    return k


def one_named_after(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"wipe the one on the right, the cup": a "one" whose noun follows it after its
    place or size (nothing else between) is that noun's thing, not another."""
    for k, tok in enumerate(tokens):
        if tok.kind != "one":
            continue
        n = k + 1
        while n < len(tokens) and tokens[n].kind in ("ordinal", "superlative", "colour"):
            n += 1
        if n > k + 1 and n < len(tokens) and tokens[n].kind == "class":
            notes.append("a second description of the same object")
            return one_named_after([*tokens[:k], *tokens[k + 1:]], notes)
    for k, tok in enumerate(tokens):
        if tok.kind != "relation" or (k > 0 and tokens[k - 1].kind not in ("action",
                                                                         "connector")):
            continue
        # "the thing next to my cup, the bottle": a relation with no noun before it, its
        # landmark closed by a pause, then the noun: the bottle next to my cup
        landmark = _past_colours(tokens, k + 1)
        noun = _past_colours(tokens, landmark + 1)
        if noun < len(tokens) and tokens[landmark].kind == "class" and \
                tokens[noun].kind == "class" and \
                tokens[landmark].word.text.rstrip().endswith(","):
            notes.append("a second description of the same object")
            return [*tokens[:k], *tokens[landmark + 1:noun + 1], *tokens[k:landmark + 1],
                    *tokens[noun + 1:]]
    return tokens


def _rest_of_step(tokens: list[Token], k: int) -> list[Token]:
    """The tokens after tokens[k] up to the next action or connector."""
    step = []
    for t in tokens[k + 1:]:
        if t.kind in ("action", "connector"):
            break
        step.append(t)
    return step


def taken_to_a_place(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"get t'rubbish in t'bin", "carry that trash over to the garbage can": a thing taken
    into the bin is put there (a throw); nothing else is said to be in the bin. "liftin'
    that cup onto the plate": "onto" / "into" say where it goes, not where it is."""
    out = list(tokens)
    for k, tok in enumerate(out):
        if (tok.kind, tok.value) == ("action", "push"):
            step = _rest_of_step(out, k)
            at = next((n for n, t in enumerate(step) if t.kind == "prep"), None)
            if at is not None and step[at].value in ("in", "into") and any(
                    t.kind == "class" for t in step[at + 1:]) and not any(
                    t.kind == "relation" for t in step):
                # "shove the rubbish in the bin", "shove it in the bowl": into it, a put
                notes.append("pushed into a place: put there")
                out[k] = Token("action", "put", tok.word)
            continue
        if (tok.kind, tok.value) != ("action", "pick"):
            continue
        step = _rest_of_step(out, k)
        prep = next((n for n, t in enumerate(step) if t.kind == "prep"), None)
        spans = _np_spans(step)
        named_before = len(spans) >= 2 or (len(spans) == 1 and spans[0][0] > 0 and any(
            t.kind == "it" for t in step[:spans[0][0]]) and any(
            t.kind in NP_KINDS for t in out[:k]))  # "the rubbish, take it to the bin"
        last_np = step[spans[-1][0]:spans[-1][1]] if spans else []
        if prep is None and named_before and (step[spans[-1][1] - 1].kind, step[
                spans[-1][1] - 1].value) == ("class", "bin") and not any(
                t.kind == "relation" for t in last_np):  # ("the one by the bin": which one)
            # "take the rubbish (which is in the middle) to the bin"
            notes.append("taken to the bin: thrown away")
            out[k] = Token("action", "put", tok.word)
            continue
        if prep is None or not any(t.kind in NP_KINDS for t in step[:prep]):
            continue
        place = step[_past_colours(step, prep + 1):]
        if place and ((place[0].kind, place[0].value) == ("class", "bin") or (
                step[prep].value in ("onto", "into") and place[0].kind in NP_KINDS)):
            notes.append("taken to a place: put there")
            out[k] = Token("action", "put", tok.word)
    return out


_SPILT = frozenset(("spilled", "spilt", "spill", "spills", "spilling", "dripped", "splashed"))


def where_it_spilt(tokens: list[Token], notes: list[str], words: Sequence[Word]) -> list[Token]:
    """"there's milk spilled on the table, can you wipe it": what was spilt is no object
    (the milk is not the bottle); the place it is on is what to wipe."""
    said = [w.text.lower().strip(",.!?") for w in words]
    spilt = any(w in _SPILT for w in said) or any(
        a == "all" and b == "over" for a, b in itertools.pairwise(said))  # "milk all over"
    if not spilt or not any((t.kind, t.value) == ("action", "clean") for t in tokens):
        return tokens
    for k, tok in enumerate(tokens[:-2]):
        if tok.kind == "class" and tokens[k + 1].kind == "prep" and \
                tokens[k + 1].value in ("on", "over", "onto") and \
                tokens[_past_colours(tokens, k + 2)].kind == "class":
            start = k
            while start > 0 and tokens[start - 1].kind == "colour":
                start -= 1
            notes.append("what was spilt is no object: its place is wiped")
            return [*tokens[:start], *tokens[k + 2:]]
    return tokens


def into_the_landmark(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"put the cup behind the grey bowl into it": "it" after "into" is the landmark just
    named (the cup is what is put, so it cannot go into itself)."""
    for k in range(1, len(tokens)):
        if tokens[k].kind != "it" or tokens[k - 1].kind != "prep":
            continue
        rel = max((n for n in range(k - 1) if tokens[n].kind == "relation"), default=None)
        if rel is None or any(t.kind in ("action", "connector") for t in tokens[rel:k]):
            continue
        landmark = [t for t in tokens[rel + 1:k - 1] if t.kind in ("colour", "class")]
        if not landmark or landmark[-1].kind != "class":
            continue
        notes.append("'into it' is the landmark just named")
        return [*tokens[:k], *landmark, *tokens[k + 1:]]
    return tokens


def between_two(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"the bowl between the box and the cup": the "and" joins the two landmarks of one
    relation; it starts no new step."""
    for k, tok in enumerate(tokens):
        if (tok.kind, tok.value) != ("relation", "between"):
            continue
        n = k + 1
        while n < len(tokens) and tokens[n].kind in ("colour", "superlative", "ordinal"):
            n += 1
        if n + 1 < len(tokens) and tokens[n].kind in ("class", "one") and \
                (tokens[n + 1].kind, tokens[n + 1].value) == ("connector", "and") and \
                n + 2 < len(tokens) and tokens[n + 2].kind in ("colour", "class", "superlative",
                                                                "ordinal"):
            notes.append("'between' two things")
            return [*tokens[:n + 1], Token("relation", "and_between", tokens[n + 1].word),
                    *tokens[n + 2:]]
    return tokens


def landmark_it(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"pour the first cup into the bowl nearest to it": "it" after a relation is the thing
    the step named first; its noun and colour become the landmark (a question follows if
    they fit several). Never a relation with nothing to be relative to."""
    for k, tok in enumerate(tokens[:-1]):
        if tok.kind != "relation" or tokens[k + 1].kind != "it":
            continue
        start = max((n + 1 for n in range(k) if tokens[n].kind in ("action", "connector")),
                    default=0)
        spans = [sp for sp in _np_spans(tokens[start:k]) if sp[1] < k - start]
        if not spans:
            continue
        a, b = spans[0]
        named = [t for t in tokens[start + a:start + b] if t.kind in ("colour", "class")]
        if not named:
            continue
        notes.append("'it' after a relation is the thing named first")
        return landmark_it([*tokens[:k + 1], *named, *tokens[k + 2:]], notes)
    return tokens


def by_how_much(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"toward me by some eight centimetres": "by" before a measure says how far, it is no
    "next to"."""
    out = [t for k, t in enumerate(tokens)
           if not ((t.kind, t.value) == ("relation", "near") and k + 1 < len(tokens)
                   and tokens[k + 1].kind == "amount"
                   and t.word.text.lower().strip(",.!?…-") == "by")]
    if len(out) < len(tokens):
        notes.append("'by' a measure is how far")
    return out


_MOVE_WORDS = frozenset(("move", "moving", "relocate", "transfer"))


def moved_next_to(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"move the pink cup next to the grey bowl": a thing moved beside another, with no
    "in" or "on" or a direction ("the cup next to the milk closer to me" is the cup by the milk),
    is slid there (a push near it); nothing is put on the landmark."""
    out = list(tokens)
    for k, tok in enumerate(out):
        if (tok.kind, tok.value) != ("action", "put") or \
                tok.word.text.lower().strip(",.!?…-") not in _MOVE_WORDS:
            continue
        step = _rest_of_step(out, k)
        near = next((n for n, t in enumerate(step) if (t.kind, t.value) == ("relation", "near")),
                    None)
        if near and not any(t.kind in ("prep", "control") for t in step) and any(
                t.kind in ("class", "colour", "pronoun", "one", "it") for t in step[:near]):
            notes.append("moved next to something: a push beside it")
            out[k] = Token("action", "push", tok.word)
    return out


_SAME_PLACE = {("first", "leftmost"), ("leftmost", "first"), ("leftmost", "leftmost"),
               ("rightmost", "rightmost"), ("last", "rightmost"), ("rightmost", "last")}


def restated_place(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"the first cup, the one on the far left": the same place said again after the noun
    is one object, not a second one ("the leftmost thing")."""
    for k in range(2, len(tokens)):
        a, noun, b = tokens[k - 2], tokens[k - 1], tokens[k]
        if a.kind == b.kind == "ordinal" and noun.kind == "class" and \
                (a.value, b.value) in _SAME_PLACE:
            notes.append("the same place said again")
            return restated_place([*tokens[:k], *tokens[k + 1:]], notes)
    return tokens


def restated_object(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"and then the milk, just a splash of milk": the same noun said again at once, with
    only a size between, is one object (not a second one to pour it into)."""
    for k, tok in enumerate(tokens):
        if tok.kind != "class":
            continue
        n = k + 1
        while n < len(tokens) and tokens[n].kind in ("quantity", "amount"):
            n += 1
        if n > k + 1 and n < len(tokens) and (tokens[n].kind, tokens[n].value) == (
                "class", tok.value) and (n + 1 == len(tokens) or tokens[n + 1].kind != "relation"):
            notes.append("the same object said again")
            return restated_object([*tokens[:n], *tokens[n + 1:]], notes)
    return tokens


_WANTS = frozenset(("she wants", "he wants", "she'd like", "he'd like", "she would like",
                    "he would like"))


def wanted_restated(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"tip the bottle into the red cup, sorry, blue cup, she wants the blue one": a carer's
    "she wants X" after a step that already has X says why, it is no hand-over of X."""
    last = max((k for k, t in enumerate(tokens) if t.kind == "action"), default=None)
    if last is None or tokens[last].said not in _WANTS or not any(
            t.kind == "action" for t in tokens[:last]):
        return tokens
    wanted = tokens[last + 1:]
    said = {(t.kind, t.value) for t in wanted if t.kind in ("class", "colour")}
    before = {(t.kind, t.value) for t in tokens[:last] if t.kind in ("class", "colour")}
    if said and said <= before and all(t.kind in NP_KINDS | {"connector"} for t in wanted):
        notes.append("'she wants ...' restates the step's object")
        return tokens[:_before_connectors(tokens, last)]
    return tokens


_BY_MY_HAND = frozenset(("by my left hand", "by my right hand", "next to my left hand",
                         "next to my right hand"))


def set_down_by_my_hand(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"set it down right by my right hand, where I can grab it": put down by the person's
    hand is handing it over (after "bring the blue cup over and ..." it is that hand-over
    said again). Elsewhere "the cup by my left hand" is which cup (a corner of the table)."""
    at = next((k for k, t in enumerate(tokens) if t.said in _BY_MY_HAND), None)
    if at is None:
        return tokens
    act = max((n for n in range(at) if tokens[n].kind == "action"), default=None)
    if act is None or tokens[act].value not in ("put_down", "put") or any(
            t.kind in NP_KINDS - {"superlative", "ordinal"} for t in tokens[act + 1:at]):
        return tokens
    corner = [k for k in range(at, len(tokens)) if tokens[k].said == tokens[at].said]
    rest = [t for k, t in enumerate(tokens) if k > act and k not in corner]
    earlier = [t for t in tokens[:act] if t.kind == "action"]
    if earlier and earlier[-1].value == "pass":
        start = _before_connectors(tokens, act)
        notes.append("'set it down by my hand': the hand-over said again")
        return [*tokens[:start], *(t for t in rest if t.kind not in ("it",))]
    notes.append("'set it down by my hand': a hand-over")
    return [*tokens[:act], Token("action", "pass", tokens[act].word, said=tokens[act].said),
            *rest]


_ROBOT_NAMES = frozenset(("robot", "robbie", "robby"))


def lone_ones_restarted(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"oops, one, one, that one": a "one" said on its own and then again with more is a
    restart of the same phrase, not an object of its own."""
    out = [t for k, t in enumerate(tokens) if not (
        t.kind == "one" and (k == 0 or tokens[k - 1].kind not in NP_KINDS - {"one"})
        and k + 1 < len(tokens) and tokens[k + 1].kind in ("one", "pronoun"))]
    if len(out) < len(tokens):
        notes.append("'one, one, that one': a restart")
    return out


def list_markers(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"First, take the bottle. Second, pour into the red cup.": an ordinal said on its own
    before an action counts the steps; it picks no object."""
    out = [t for k, t in enumerate(tokens) if not (
        t.kind == "ordinal" and t.value in ("first", "second", "third", "fourth", "fifth")
        and t.word.text.rstrip().endswith((",", ".", ":", ";")) and k + 1 < len(tokens)
        and (tokens[k + 1].kind == "action" or (
            (k == 0 or tokens[k - 1].word.text.rstrip().endswith((".", ";", "!")))
            and tokens[k + 1].kind in NP_KINDS)))]  # ("First, the left cup into the bowl")
    if len(out) < len(tokens):
        notes.append("'first, second...' count the steps")
    return out


def pushed_over_to_me(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"push the plate... push it over to me": in a push, "over to me" is where it goes,
    not a hand-over."""
    out = list(tokens)
    for k, tok in enumerate(out):
        if (tok.kind, tok.value) != ("action", "pass") or k == 0 or \
                tok.word.text.lower().strip(",.!?") not in ("over", "to", "across"):
            continue
        before = next((t for t in reversed(out[:k]) if t.kind in ("action", "connector")), None)
        if before is not None and (before.kind, before.value) == ("action", "push"):
            notes.append("'over to me' after a push is its direction")
            out[k] = Token("control", "toward_user", tok.word)
    return out


def postposed_colour(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"you give me cup red", "cup near bowl grey": a colour right after its noun (as in
    Vietnamese, Spanish, French...), with no noun of its own, is that noun's colour."""
    out = list(tokens)
    changed = False
    for k in range(len(out) - 1):
        a, b = out[k], out[k + 1]
        after = out[k + 2] if k + 2 < len(out) else None
        if a.kind == "class" and a.value != "table" and b.kind == "colour" and (
                k == 0 or out[k - 1].kind != "colour") \
                and (after is None or after.kind not in ("class", "one", "colour")):
            out[k], out[k + 1] = b, a
            changed = True
    if changed:
        notes.append("a colour said after its noun")
    return out


def put_back_where_it_was(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"then put the cup back where it was": the put and its object are the putting back
    (of what is held), not a put on the cup."""
    for k, tok in enumerate(tokens):
        if (tok.kind, tok.value) != ("action", "put"):
            continue
        n = k + 1
        while n < len(tokens) and tokens[n].kind in NP_KINDS | {"it"}:
            n += 1
        if n > k + 1 and n < len(tokens) and (tokens[n].kind, tokens[n].value) == (
                "action", "put_down"):
            notes.append("'put ... back where it was' is the putting back")
            return put_back_where_it_was([*tokens[:k], *tokens[n:]], notes)
    return tokens


def empty_after_pour(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"tilt it all the way into the green bowl, empty it completely": emptying it, said
    right after a pour, says how far that pour goes; it is no second step into the bin."""
    for k, tok in enumerate(tokens):
        if (tok.kind, tok.value) != ("action", "flush"):
            continue
        pour = next((m for m in range(k - 1, -1, -1) if tokens[m].kind in ("action",
                                                                           "connector")), None)
        if pour is None or (tokens[pour].kind, tokens[pour].value) != ("action", "pour"):
            continue
        rest = tokens[k + 1:]
        n = 0
        while n < len(rest) and rest[n].kind in ("it", "quantity", "amount"):
            n += 1
        if n < len(rest) and rest[n].kind not in ("action", "connector"):
            continue  # "..., empty the bottle into the bin": a step of its own
        sizes = [t for t in rest[:n] if t.kind in ("quantity", "amount")]
        if any(t.kind in ("quantity", "amount") for t in tokens[pour:k]):
            sizes = []
        notes.append("emptying it, said after the pour, is that pour")
        return empty_after_pour([*tokens[:k], *sizes, *rest[n:]], notes)
    return tokens


_PLACE_PREPS = frozenset(("in", "into", "inside"))


_SIDE_OF = {"leftmost": "left", "rightmost": "right"}


def repeated_direction(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"push the little bowl to the left! the left! a bit": a side said again straight after
    the direction is the direction again, not a second object (the leftmost one)."""
    out: list[Token] = []
    for k, tok in enumerate(tokens):
        nxt = tokens[k + 1] if k + 1 < len(tokens) else None
        if tok.kind == "ordinal" and out and (out[-1].kind, out[-1].value) == (
                "control", _SIDE_OF.get(tok.value)) and (
                nxt is None or nxt.kind not in ("class", "colour", "one", "relation")):
            notes.append("the direction said twice")
            continue
        out.append(tok)
    return out


def side_as_direction(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"Blue cup. Push. Left side.": a side that describes no noun, in a push whose object
    is already said and that has no direction yet, is where it goes (not the leftmost thing
    to push it near)."""
    out = list(tokens)
    for k, tok in enumerate(out):
        if tok.kind != "ordinal" or tok.value not in _SIDE_OF:
            continue
        nxt = out[k + 1] if k + 1 < len(out) else None
        if nxt is not None and nxt.kind in ("class", "colour", "one", "relation", "superlative"):
            continue
        act = max((n for n in range(k) if out[n].kind == "action"), default=None)
        if act is None or out[act].value != "push" or any(
                t.kind == "action" for t in out[k + 1:k + 2]):
            continue
        step = out[act + 1:k]
        fronted = out[:act] if not any(t.kind == "action" for t in out[:act]) else []
        has_object = any(t.kind in NP_KINDS | {"it"} for t in [*step, *fronted])
        has_direction = any(t.kind == "control" and t.value in _DIRECTIONS | {"near"}
                            for t in out[act + 1:])
        if has_object and not has_direction and (not step or step[-1].kind not in (
                "colour", "superlative", "prep")):
            notes.append(f"'{tok.word.text.strip(',.!?')}' after a push is where it goes")
            out[k] = Token("control", _SIDE_OF[tok.value], tok.word)
    return out


def repeated_place(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"put it in the bin. In the bin, love.": the same place said again at once is said
    once (not a second target)."""
    def place(k: int) -> tuple[str, ...] | None:
        if k >= len(tokens) or tokens[k].kind != "prep":
            return None
        n = k + 1
        while n < len(tokens) and tokens[n].kind == "colour":
            n += 1
        if n >= len(tokens) or tokens[n].kind != "class":
            return None
        prep = "in" if tokens[k].value in _PLACE_PREPS else tokens[k].value
        return (prep, *(f"{t.kind}:{t.value}" for t in tokens[k + 1:n + 1]))

    for k in range(len(tokens) - 2):
        # "take the rubbish... bin. In the bin.": the bare noun, then the same with "in"
        if tokens[k].kind == "class" and (k == 0 or tokens[k - 1].kind != "prep") and \
                place(k + 1) == ("in", f"class:{tokens[k].value}") and \
                tokens[k].word.text.rstrip().endswith((".", "...", "…", ",")):
            notes.append("the same place said twice")
            return repeated_place([*tokens[:k], *tokens[k + 1:]], notes)
    for k in range(len(tokens)):
        first = place(k)
        if first is None:
            continue
        second = place(k + len(first))
        if second == first:
            notes.append("the same place said twice")
            return repeated_place([*tokens[:k + len(first)], *tokens[k + 2 * len(first):]],
                                  notes)
    return tokens


def taken_to_me(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"take this to me", "pick up the cup and over to me": a pick that goes to the person
    is a hand-over ("me" alone, "take it for me", stays a pick)."""
    out = list(tokens)
    for k, tok in enumerate(out):
        if (tok.kind, tok.value) != ("action", "pick"):
            continue
        for n in range(k + 1, len(out)):
            later = out[n]
            if later.kind in ("action", "connector", "repair"):
                break
            if (later.kind, later.value) == ("control", "toward_user") and \
                    split_tokens(later.said or "")[:1] in (["to"], ["towards"], ["toward"]):
                notes.append("taken to the person: a hand-over")
                out[k] = replace(tok, value="pass")
                break
    return out


def action_first(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"the blue cup into the yellow bowl, pour it": the objects and the target said first,
    the action last. The action moves to the front so it takes both."""
    first = next((k for k, t in enumerate(tokens) if t.kind == "action"), None)
    if first is None or first == 0:
        return tokens
    before = tokens[:first]
    spans = _np_spans(before)
    binned = len(spans) == 2 and tokens[first].value == "throw" and [
        (t.kind, t.value) for t in before[spans[1][0]:spans[1][1]]] == [("class", "bin")]
    if len(spans) == 2 and (tokens[first].value in ("pour", "put") or binned) and not any(
            t.kind in ("prep", "connector") for t in before) and all(
            before[end - 1].word.text.rstrip().endswith((".", ",")) for _, end in spans) and \
            (tokens[first].word.text.rstrip().endswith(".")
             or tokens[first].word is tokens[-1].word) and all(
            any(t.kind == "class" for t in before[a:b]) for a, b in spans):
        # "Milk. Bowl. Pour.", "Cup, bowl, pour.", "rubbish... bin... chuck": each said
        # alone, the thing first, then where it goes
        before = [*before[:spans[1][0]], Token("prep", "into", before[spans[1][0]].word),
                  *before[spans[1][0]:]]
    if len(spans) < 2 or not any(t.kind == "prep" for t in before) or any(
            t.kind == "connector" for t in before):
        return tokens
    notes.append("the objects came before the action")
    return [tokens[first], *before, *tokens[first + 1:]]


def back_said_last(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"Bottle. Pour into the blue cup. Then back.": a lone "back" after a step that was not
    a push is the putting back of what is held."""
    if len(tokens) < 2 or tokens[-1].kind != "control" \
            or tokens[-1].word.text.lower().strip(",.!?…-") != "back":
        return tokens
    actions = [t.value for t in tokens if t.kind == "action"]
    if not actions or actions[-1] in ("push", "put_down", "home") or not (
            tokens[-2].kind == "connector" or _said_alone(tokens, len(tokens) - 1)):
        return tokens
    notes.append("'back' said last: put it back")
    word = tokens[-1].word
    lead = [] if tokens[-2].kind == "connector" else [Token("connector", "then", word)]
    return [*tokens[:-1], *lead, Token("action", "put_down", word, said="back")]


def _said_alone(tokens: Sequence[Token], k: int) -> bool:
    """tokens[k] was said on its own: a pause before it (or it starts) and one after it (or
    it ends): "Bottle... me", "Me... cup"."""
    before = k == 0 or tokens[k - 1].word.text.rstrip().endswith((",", ".", "!", "?", "…", "-"))
    after = k == len(tokens) - 1 or tokens[k].word.text.rstrip().endswith(
        (",", ".", "!", "?", "…", "-"))
    return before and after


def _to_places(tokens: list[Token], words: Sequence[Word]) -> list[Token]:
    """"red cup to green bowl, blue cup to yellow bowl": with no action said, a "to" before
    a thing (not "to me") names where the thing before it goes."""
    spans = _np_spans(tokens)
    out = list(tokens)
    for a, _ in reversed(spans[1:]):
        k = _index_of(tokens[a].word, words)
        if k is not None and k > 0 and words[k - 1].text.lower().strip(",.!?") == "to" and \
                tokens[a - 1].kind in NP_KINDS and tokens[a].kind in ("colour", "class"):
            out.insert(a, Token("prep", "in", words[k - 1]))
    return out


def implied_action(tokens: list[Token], notes: list[str],
                   says_where_it_is: bool = False, words: Sequence[Word] = ()) -> list[Token]:
    """No action said: "the red cup in the green bowl" is a put ("... halfway" a pour),
    "red cup to me" a hand-over. Anything else stays without an action (a question), and
    so does a place said after "is" ("the water is on the left of the rubbish": where
    something is, not where to put it)."""
    first_action = next((k for k, t in enumerate(tokens) if t.kind == "action"), None)
    if not tokens or first_action == 0:
        return tokens
    if first_action is not None:
        # "first the rubbish in the bin, after that wipe the table": a leading step of its own
        end = next((k for k, t in enumerate(tokens[:first_action]) if t.kind == "connector"),
                   None)
        if end is None:
            return tokens
        segment = tokens[:end]
    else:
        segment = tokens
    if first_action is None and words and not any(t.kind == "prep" for t in tokens):
        tokens = segment = _to_places(tokens, words)
    if first_action is None:
        # "that@rubbish, bin": the thing pointed at, then where it goes (not "that bin")
        for k in range(len(tokens) - 1):
            if tokens[k].kind == "pronoun" and (tokens[k + 1].kind, tokens[k + 1].value) == (
                    "class", "bin") and tokens[k].word.text.rstrip().endswith((",", ".", "-")):
                tokens = [*tokens[:k + 1], Token("prep", "in", tokens[k + 1].word),
                          *tokens[k + 1:]]
                segment = tokens
                break
    has_np = any(t.kind in NP_KINDS for t in segment)
    target = any(t.kind == "prep" and k + 1 < len(segment) and segment[k + 1].kind in NP_KINDS
                 and (first_action is None or any(u.kind in NP_KINDS for u in segment[:k])
                      or any(u.kind == "it" for u in segment))
                 for k, t in enumerate(segment))  # (before "then ...", the thing itself too)
    amount = any(t.kind in ("quantity", "amount") for t in segment)
    to_me = any(t.kind == "control" and t.value == "toward_user"
                and t.word.text.lower().strip(",.!?") != "me" for t in segment)  # "to me"
    first = tokens[0].word
    spans = _np_spans(segment)
    last = segment[spans[-1][0]:spans[-1][1]] if spans else []
    here = bool(segment) and (segment[-1].kind, segment[-1].value) == ("pronoun", "here")
    me_alone = first_action is None and any(
        (t.kind, t.value) == ("control", "toward_user") and _said_alone(segment, k)
        and t.word.text.lower().strip(",.!?…-") == "me" for k, t in enumerate(segment))
    pour_amount = first_action is None and len(spans) == 1 and not target and any(
        t.kind == "quantity" and t.value in ("half", "full") for t in segment)
    towards = any(t.kind == "control" and t.value == "toward_user" and split_tokens(
        t.said or t.word.text)[:1] in (["towards"], ["toward"], ["closer"], ["nearer"])
        for t in segment)  # "the grey one, towards me, a little": slid, not handed over
    kinds = [(t.kind, t.value) for t in tokens if (t.kind, t.value) != ("class", "bin")]
    pairs = first_action is None and len(kinds) >= 2 and len(kinds) % 2 == 0 and all(
        kinds[k][0] == "pronoun" and kinds[k][1] in ("this", "that") and
        kinds[k + 1] == ("pronoun", "there") for k in range(0, len(kinds), 2))
    if says_where_it_is:
        return tokens  # "water is in the left of the rubbish": no step is implied
    if pairs:
        # "that@cup_left there@bowl_big, that@cup_right there@bowl_small": pointed, each
        # thing and then its place
        out: list[Token] = []
        for tok in tokens:
            if tok.kind == "pronoun" and tok.value in ("this", "that") and out:
                out.append(Token("connector", "and", tok.word))
            out.append(tok)
        notes.append("no action said: each thing pointed at, then its place: put")
        return [Token("action", "put", first), *out]
    if first_action is None and has_np and not target and towards and amount and len(
            spans) == 1:
        action = "push"
    elif has_np and target:
        action = "pour" if amount else "put"
    elif has_np and (to_me or me_alone):
        action = "pass"  # "Bottle... me.": bring it to me
    elif first_action is None and not has_np and to_me:
        action = "pass"  # "Now to me.": what is held
    elif first_action is None and [(t.kind, t.value) for t in segment] == [("class", "bin")]:
        action = "throw"  # "Bin.": what is held goes in the bin
        tokens = []
    elif pour_amount:
        # "Cup. Half.": pour that much into it (held: the bottle)
        a0 = spans[0][0]
        tokens = [*tokens[:a0], Token("prep", "into", tokens[a0].word), *tokens[a0:]]
        action = "pour"
    elif first_action is None and len(spans) == 1 and not any(
            t.kind in ("connector", "it") for t in segment) and any(
            t.kind == "control" and t.value in ("left", "right", "away")
            for t in segment[1:]):  # (a "right" said first opens a sentence, no direction)
        action = "push"  # "Bottle. Back a bit.": moved along the table, that way
    elif first_action is None and len(spans) >= 2 and here:
        action = "pass"  # "Cup. Blue one. Here.": bring it here
        tokens = tokens[:-1]
    elif len(spans) == 2 and [t.kind for t in last] == ["class"] \
            and (last[0].word.text.rstrip().endswith((".", "!")) or last[0] is tokens[-1]) and \
            segment[spans[0][1] - 1].word.text.rstrip().endswith((".", ",", "!")):
        # "Rubbish. Bin." / "Cup by the bottle. Plate.": the thing, then where it goes (also
        # before "then ...": "Rubbish. Bin. Then. Wipe table.")
        a1 = spans[1][0]
        tokens = [*tokens[:a1], Token("prep", "in", last[0].word), *tokens[a1:]]
        action = "put"
    else:
        return tokens
    notes.append(f"no action said: read as {action}")
    return [Token("action", action, first), *tokens]


def shared_place(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"the green, then the blue, in the grey": one place said after a list of things is
    where each of them goes."""
    if len(tokens) < 6 or (tokens[0].kind, tokens[0].value) not in (("action", "put"),
                                                                     ("action", "pour")):
        return tokens
    spans = _np_spans(tokens)
    if len(spans) != 3 or spans[0][0] != 1:
        return tokens
    (a0, a1), (b0, b1), (c0, c1) = spans
    between = tokens[a1:b0]
    if not between or any(t.kind != "connector" for t in between) or b1 != c0 - 1 or \
            tokens[b1].kind != "prep" or c1 != len(tokens):
        return tokens
    notes.append("one place for each thing said before it")
    return [*tokens[:a1], *tokens[b1:c1], *tokens[a1:]]


def repeat_steps(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"empty the red cup, put it back, and do the same with the green one": the steps said
    before the repeat, again, with the new object in place of the first step's object. A
    repeat with no object after it stays open (the robot asks)."""
    at = next((k for k, t in enumerate(tokens) if t.kind == "repeat"), None)
    if at is None:
        return tokens
    before = tokens[:at]
    while before and before[-1].kind == "connector":
        before = before[:-1]
    rest = tokens[at + 1:]
    new_spans = _np_spans(rest)
    old_spans = _np_spans(before)
    if not new_spans or new_spans[0][0] != 0 or not old_spans or not any(
            t.kind == "action" for t in before):
        return [*before, Token("open", "repeat", tokens[at].word), *rest]
    n1 = new_spans[0][1]
    first_action = next(k for k, t in enumerate(before) if t.kind == "action")
    # (not "cereal first, love:" said before the action; a second repeat repeats the steps
    # said, not the first repeat's copy of them)
    copied = next((k for k, t in enumerate(before) if t.kind == "connector" and
                   t.said == _REPEATED), len(before))
    steps = before[first_action:copied]
    # the object of the steps, not their place ("empty it into the bin, ... the same with
    # the blue one": the blue one takes the place of "it", not of the bin)
    spans = [sp for sp in _np_spans(steps) if steps[sp[0] - 1].kind != "prep"]
    it_at = next((k for k, t in enumerate(steps) if t.kind == "it"), None)
    if not spans and it_at is not None and (
            not _np_spans(steps) or it_at < _np_spans(steps)[0][0]):
        spans = [(it_at, it_at + 1)]
    if not spans:
        return [*before, Token("open", "repeat", tokens[at].word), *rest]
    s0, s1 = spans[0]
    new_np = rest[:n1]
    old_cls = [t for t in steps[s0:s1] if t.kind == "class"]
    if old_cls and not any(t.kind == "class" for t in new_np):
        # "... with the other one": the one is the kind of thing it replaces
        heads = [k for k, t in enumerate(new_np) if t.kind == "one"]
        new_np = (new_np[:heads[0]] + old_cls[:1] + new_np[heads[0] + 1:] if heads
                  else new_np + old_cls[:1])
    template = [*steps[:s0], *new_np, *steps[s1:]]
    after_np = rest[n1:]
    if after_np and after_np[0].kind == "prep" and len(after_np) > 1 and \
            after_np[1].kind in NP_KINDS:
        # "... the same with the other one but into the small bowl": a new place
        p1 = np_end(after_np, 1)
        old_place = next((k for k, t in enumerate(template) if k > s0 + len(new_np) - 1
                          and t.kind == "prep"), None)
        if old_place is not None:
            e = np_end(template, old_place + 1) if old_place + 1 < len(template) and \
                template[old_place + 1].kind in NP_KINDS else old_place + 1
            template = [*template[:old_place], *after_np[:p1], *template[e:]]
            rest = [*rest[:n1], *after_np[p1:]]
    while len(template) > 2:  # "the same" is the main step, not the putting back
        last = max(k for k, t in enumerate(template) if t.kind == "action")
        after = template[last + 1:]
        back = template[last].value == "put" and after and after[-1].kind == "control" and \
            "back" in split_tokens(after[-1].word.text)  # "put the box back"
        if last == 0 or not (template[last].value in ("put_down", "home") or back) or any(
                t.kind not in NP_KINDS | {"it"} for t in (after[:-1] if back else after)):
            break  # (its object goes too)
        template = template[:last]
        while template and template[-1].kind == "connector":
            template = template[:-1]
    notes.append("the same steps again with another object")
    joined = [*before, Token("connector", "then", tokens[at].word, said=_REPEATED),
              *template, *rest[n1:]]
    return repeat_steps(joined, notes)


_REPEATED = "(the same again)"


def postposed_same(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"Pick red, put it in grey. Pick blue, same.": the action and a thing, then "same" at
    the end of the sentence, is "the same with the blue one". Anywhere else "same" says
    nothing ("the same cup")."""
    out: list[Token] = []
    for k, tok in enumerate(tokens):
        if (tok.kind, tok.value) != ("repeat", "after"):
            out.append(tok)
            continue
        start = next((n for n in range(len(out) - 1, -1, -1) if out[n].kind == "action"), None)
        ends = k + 1 == len(tokens) or tok.word.text.rstrip().endswith((".", "!", ",", ";"))
        if start is not None and start > 0 and ends and out[start + 1:] and all(
                t.kind in NP_KINDS for t in out[start + 1:]) and any(
                t.kind == "action" for t in out[:start]):
            notes.append("'same' after a thing: the same steps with it")
            out = [*out[:start], Token("repeat", "same", tok.word), *out[start + 1:]]
    return out


def _thrown_at_someone(tokens: list[Token]) -> str:
    """"throw the cup to me", "chuck it over here": a throw with a direction is a throw at
    a person or across the room, never into the bin."""
    for k, tok in enumerate(tokens):
        if (tok.kind, tok.value) != ("action", "throw"):
            continue
        for nxt in tokens[k + 1:]:
            if nxt.kind in ("action", "connector"):
                break
            said = nxt.said or nxt.word.text
            if nxt.kind == "control" and (nxt.value == "toward_user" or (
                    nxt.value in ("left", "right") and said.lower().startswith("to "))):
                # (not "throw away", not "the thing right behind the plate")
                return f"{tok.word.text} ... {said}".lower().replace(",", "").strip(".!?")
    return ""


def nah_as_a_tag(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"Bring de yellow cup give me, nah." / "... for me nah": a last "nah" straight after
    the command (no hesitation before it) softens it, as in Caribbean and London speech, and
    so does a last ", no?" asked straight after it (Sri Lankan and Indian English);
    "pour it in the cup... nah." (a pause to think first) is still a change of mind."""
    last = tokens[-1] if tokens else None
    tag = last is not None and last.kind == "repair" and (
        last.word.text.lower().strip(",.!?") == "nah" or (  # "..., put it in the bin, no?"
            last.word.text.lower().rstrip() == "no?" and len(tokens) >= 2
            and tokens[-2].word.text.rstrip().endswith(",")))
    if len(tokens) < 2 or not tag or tokens[-2].word.text.rstrip().endswith(
            ("...", "…", "-")) or not any(t.kind == "action" for t in tokens):
        return tokens
    notes.append(f"a last '{tokens[-1].word.text.strip(',.!?')}' is a tag")
    return tokens[:-1]


def trailing_repair(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"Small bowl on the plate. Big one, I mean.": a marker said after its correction
    belongs before it (the sentence it ends is the repair)."""
    if len(tokens) < 3 or tokens[-1].kind != "repair" or tokens[-2].kind == "repair":
        return tokens
    start = max((k + 1 for k, t in enumerate(tokens[:-2])
                 if t.word.text.rstrip().endswith((".", "!", "?", ";"))), default=None)
    if start is None or tokens[start].kind not in NP_KINDS | {"amount", "quantity"}:
        return tokens
    notes.append("the marker after its correction")
    return [*tokens[:start], tokens[-1], *tokens[start:-1]]


def measure_of_the_step(tokens: list[Token], notes: list[str]) -> list[Token]:
    """"pour into the big bowl, tilt one hundred and ten degrees": the same action said
    again with only a measure is the measure of the step, not a step of its own."""
    actions = [k for k, t in enumerate(tokens) if t.kind == "action"]
    for p, k in itertools.pairwise(actions):
        body = tokens[k + 1:next((a for a in actions if a > k), len(tokens))]
        if tokens[p].value == tokens[k].value and body and any(
                t.kind in ("amount", "quantity") for t in body) and all(
                t.kind in ("amount", "quantity", "it") for t in body) and all(
                t.kind != "connector" for t in tokens[p:k]):
            notes.append(f"'{tokens[k].word.text}' with only a measure: the step's measure")
            return measure_of_the_step([*tokens[:k], *[t for t in body if t.kind != "it"],
                                        *tokens[k + 1 + len(body):]], notes)
    return tokens


def understand(words: Sequence[Word], objects: Sequence[SceneObject] = (),
               vocabulary: Vocabulary | None = None, lexicon: Lexicon | None = None) -> Reading:
    """The structured reading of an utterance (see the module's docstring)."""
    reader = _Reader(words, objects, vocabulary or default_vocabulary(),
                     lexicon or default_lexicon())
    tokens = reader.addressed_to_the_robot(reader.tokens())
    tokens = pushed_over_to_me(list_markers(postposed_colour(tokens, reader.notes),
                                            reader.notes), reader.notes)
    tokens = lone_ones_restarted(tokens, reader.notes)
    tokens = collapse_restarts(tokens)
    tokens = trailing_repair(nah_as_a_tag(tokens, reader.notes), reader.notes)
    tokens = merge_appositions(tokens, reader.notes)
    left_open = tokens[-1].value if tokens and tokens[-1].kind == "repair" and \
        tokens[-1].value in _CHANGE_MARKERS and any(t.kind == "action" for t in tokens) else ""
    tokens, cancelled = apply_structure(tokens, reader.notes, words)
    tokens = one_named_after(tokens, reader.notes)
    tokens = into_the_landmark(tokens, reader.notes)
    tokens = moved_next_to(by_how_much(landmark_it(between_two(tokens, reader.notes),
                                                   reader.notes), reader.notes), reader.notes)
    tokens = where_it_spilt(tokens, reader.notes, words)
    tokens = taken_to_a_place(tokens, reader.notes)
    tokens = action_first(taken_to_me(tokens, reader.notes), reader.notes)
    tokens = side_as_direction(repeated_direction(repeated_place(tokens, reader.notes),
                                                  reader.notes), reader.notes)
    tokens = put_back_where_it_was(tokens, reader.notes)
    tokens = empty_after_pour(restated_object(restated_place(tokens, reader.notes),
                                              reader.notes), reader.notes)
    tokens = shared_place(implied_action(tokens, reader.notes, reader.says_where_it_is(),
                                         words), reader.notes)
    tokens = wanted_restated(repeat_steps(postposed_same(tokens, reader.notes), reader.notes),
                             reader.notes)
    tokens = set_down_by_my_hand(tokens, reader.notes)
    tokens = measure_of_the_step(tokens, reader.notes)
    tokens = back_said_last(tokens, reader.notes)
    reader.danger = reader.danger or _thrown_at_someone(tokens)
    return Reading(tokens=tuple(tokens), cancelled=cancelled, stopped=reader.stopped,
                   left_open=left_open,
                   danger=reader.danger, unknown=tuple(dict.fromkeys(reader.unknown)),
                   guessed=tuple(reader.guessed),
                   notes=tuple(reader.notes))
