# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Vocabulary as configuration: the words that name the teacher's behaviours (issue 17).

The behaviours stay ``go``, ``pick`` and ``lift`` (:data:`mirrorbot_teacher.behaviours.WORDS`:
their rules and success criteria); the *words* that name them are configuration.  A
:class:`Vocabulary` maps each behaviour to one or more words, with a rule for which word an
episode uses:

``fixed``
    always the behaviour's first word;
``alternate``
    its words in turn, one per episode of that behaviour (the n-th ``go`` episode says
    ``words[n % len(words)]``);
``random``
    a word drawn uniformly per episode from a generator of the vocabulary's own (its ``seed``
    combined with the stream's seed, see :meth:`Vocabulary.rng`), so the teacher's loop --
    poses, actions, restarts -- is the same stream whatever the words are.

The default vocabulary (:data:`DEFAULT`) is ``go=go; pick=pick; lift=lift``, fixed: today's
three words, and every figure obtained without a vocabulary.

Every word must be codable (:func:`mirrorbot_student.codes.language_code`: in the CMU
Pronouncing Dictionary, at most 4 phonemes) and no two words may share a code; a bad
vocabulary is refused when it is made, with a one-line :class:`VocabularyError` naming the
word and the reason.

Written forms (``mirrorbot train --vocabulary``, the experiment):

* a spec string ``'go=go,run;pick=pick,fetch;lift=lift,raise'`` with an optional rule
  suffix ``'...@random'``, ``'...@random:7'`` (seed 7) or ``'...@alternate'``
  (:meth:`Vocabulary.from_spec`);
* a YAML file (:meth:`Vocabulary.from_yaml`)::

      rule: random        # fixed | alternate | random
      seed: 0             # random only (optional)
      words:
        go: [go, run]
        pick: [pick, fetch]
        lift: [lift, raise]
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mirrorbot_teacher.behaviours import WORDS as BEHAVIOURS

#: Rules for which word of a behaviour an episode uses.
RULES = ("fixed", "alternate", "random")


class VocabularyError(ValueError):
    """A vocabulary that cannot be used (one line: what is wrong and where)."""


def _codes():
    from . import codes
    return codes


@dataclass(frozen=True)
class Vocabulary:
    """Behaviour -> words, and the rule choosing an episode's word.

    Parameters
    ----------
    words : mapping str -> sequence of str
        For each behaviour of :data:`BEHAVIOURS` (all three, in any order) its words, the
        first being the one ``fixed`` uses.  Words are lower-cased and stripped.
    rule : {'fixed', 'alternate', 'random'}
    seed : int, optional
        ``random`` only: combined with the stream's seed in :meth:`rng`.

    Raises
    ------
    VocabularyError
        Unknown or missing behaviour, no word, a word used twice, an uncodable word, two
        words with the same code, an unknown rule or a bad seed.
    """

    words: dict = field(default_factory=lambda: {b: (b,) for b in BEHAVIOURS})
    rule: str = "fixed"
    seed: int | None = None

    def __post_init__(self):
        if not isinstance(self.words, dict) or not self.words:
            raise VocabularyError(f"vocabulary: expected a mapping behaviour -> words, "
                                  f"got {self.words!r}")
        unknown = [b for b in self.words if b not in BEHAVIOURS]
        if unknown:
            raise VocabularyError(f"vocabulary: unknown behaviour {unknown[0]!r} "
                                  f"(the behaviours are {', '.join(BEHAVIOURS)})")
        missing = [b for b in BEHAVIOURS if b not in self.words]
        if missing:
            raise VocabularyError(f"vocabulary: no words for behaviour {missing[0]!r} "
                                  f"(every one of {', '.join(BEHAVIOURS)} needs at least one)")
        if self.rule not in RULES:
            raise VocabularyError(f"vocabulary: unknown rule {self.rule!r} "
                                  f"(expected one of {', '.join(RULES)})")
        if self.seed is not None and (isinstance(self.seed, bool)
                                      or not isinstance(self.seed, (int, np.integer))
                                      or self.seed < 0):
            raise VocabularyError(f"vocabulary: seed must be a non-negative integer, "
                                  f"got {self.seed!r}")
        codes = _codes()
        clean, owner = {}, {}
        for b in BEHAVIOURS:                       # canonical order: go, pick, lift
            ws = self.words[b]
            if isinstance(ws, str):
                ws = (ws,)
            if not ws:
                raise VocabularyError(f"vocabulary: behaviour {b!r} has no word")
            out = []
            for w in ws:
                try:
                    w = codes.normalise_word(w)
                    codes.language_code(w)
                except ValueError as exc:
                    raise VocabularyError(f"vocabulary: word {w!r} of {b!r} is uncodable: "
                                          f"{exc}") from None
                if w in owner:
                    raise VocabularyError(f"vocabulary: word {w!r} is used twice "
                                          f"({owner[w]!r} and {b!r})")
                owner[w] = b
                out.append(w)
            clean[b] = tuple(out)
        all_words = [w for b in BEHAVIOURS for w in clean[b]]
        seen = {}
        for w in all_words:
            key = np.asarray(codes.language_code(w)).tobytes()
            if key in seen:
                raise VocabularyError(f"vocabulary: words {seen[key]!r} and {w!r} have the same "
                                      "phoneme code (the student could not tell them apart)")
            seen[key] = w
        object.__setattr__(self, "words", clean)
        object.__setattr__(self, "seed", None if self.seed is None else int(self.seed))
        object.__setattr__(self, "_owner", owner)

    # -- construction ------------------------------------------------------------
    @classmethod
    def from_spec(cls, spec, rule=None, seed=None):
        """From ``'go=go,run;pick=pick,fetch;lift=lift,raise[@rule[:seed]]'``.

        A behaviour left out keeps its own name as its only word (``'go=go,run'`` is
        go: [go, run], pick: [pick], lift: [lift]).  ``rule``/``seed`` given here win
        over the suffix.
        """
        if isinstance(spec, Vocabulary):
            return spec
        if not isinstance(spec, str) or not spec.strip():
            raise VocabularyError(f"vocabulary: expected a spec such as "
                                  f"'go=go,run;pick=pick,fetch;lift=lift,raise', got {spec!r}")
        body, _, suffix = spec.strip().partition("@")
        s_rule, s_seed = None, None
        if suffix:
            s_rule, _, seed_txt = suffix.partition(":")
            if seed_txt:
                try:
                    s_seed = int(seed_txt)
                except ValueError:
                    raise VocabularyError(f"vocabulary: bad seed {seed_txt!r} in {spec!r}") \
                        from None
        words = {b: (b,) for b in BEHAVIOURS}
        given = set()
        for part in filter(None, (p.strip() for p in body.split(";"))):
            b, eq, ws = part.partition("=")
            b = b.strip()
            if not eq:
                raise VocabularyError(f"vocabulary: {part!r} is not BEHAVIOUR=WORD[,WORD...] "
                                      f"(in {spec!r})")
            if b in given:
                raise VocabularyError(f"vocabulary: behaviour {b!r} given twice in {spec!r}")
            given.add(b)
            words[b] = tuple(w.strip() for w in ws.split(",") if w.strip())
        return cls(words=words, rule=rule or s_rule or "fixed",
                   seed=seed if seed is not None else s_seed)

    @classmethod
    def from_dict(cls, d):
        """From ``{'words': {behaviour: [words]}, 'rule': ..., 'seed': ...}``.

        Also the plain mapping ``{behaviour: [words]}``; the inverse of :meth:`to_dict`.
        """
        if not isinstance(d, dict):
            raise VocabularyError(f"vocabulary: expected a mapping, got {type(d).__name__}")
        if "words" not in d:
            d = {"words": d}
        extra = sorted(set(d) - {"words", "rule", "seed"})
        if extra:
            raise VocabularyError(f"vocabulary: unknown key {extra[0]!r} "
                                  "(expected words, rule, seed)")
        words = d["words"]
        if not isinstance(words, dict):
            raise VocabularyError(f"vocabulary: 'words' must map behaviours to word lists, "
                                  f"got {words!r}")
        words = {str(b): ((ws,) if isinstance(ws, str) else tuple(ws or ()))
                 for b, ws in words.items()}
        return cls(words=words, rule=d.get("rule") or "fixed", seed=d.get("seed"))

    @classmethod
    def from_yaml(cls, path):
        """From a YAML file (module docstring); errors name the file."""
        import yaml
        try:
            with open(path) as f:
                d = yaml.safe_load(f)
        except (OSError, yaml.YAMLError) as exc:
            raise VocabularyError(f"vocabulary file {path}: "
                                  f"{str(exc).splitlines()[0]}") from None
        try:
            return cls.from_dict(d)
        except VocabularyError as exc:
            raise VocabularyError(f"vocabulary file {path}: {exc}") from None

    @classmethod
    def parse(cls, text):
        """A spec string, or the path of a ``.yaml``/``.yml`` file (``--vocabulary``)."""
        if isinstance(text, Vocabulary) or text is None:
            return text
        t = str(text).strip()
        if t.endswith((".yaml", ".yml")):
            return cls.from_yaml(t)
        return cls.from_spec(t)

    def to_dict(self):
        return {"words": {b: list(ws) for b, ws in self.words.items()}, "rule": self.rule,
                "seed": self.seed}

    def spec(self):
        """Return the spec string of this vocabulary: ``from_spec`` of it gives it back."""
        s = ";".join(f"{b}={','.join(ws)}" for b, ws in self.words.items())
        if self.rule != "fixed" or self.seed is not None:
            s += f"@{self.rule}" + ("" if self.seed is None else f":{self.seed}")
        return s

    # -- use -----------------------------------------------------------------------
    @property
    def all_words(self):
        """Every word, behaviour by behaviour (go's, pick's, lift's)."""
        return tuple(w for b in BEHAVIOURS for w in self.words[b])

    @property
    def max_word_length(self):
        return max(len(w) for w in self.all_words)

    @property
    def is_default(self):
        """Each behaviour named by itself alone (today's words: no vocabulary at all)."""
        return all(self.words[b] == (b,) for b in BEHAVIOURS)

    def behaviour_of(self, word):
        """The behaviour a word names; ``VocabularyError`` for a word not in the vocabulary."""
        w = word.strip().lower() if isinstance(word, str) else word
        try:
            return self._owner[w]
        except (KeyError, TypeError):
            raise VocabularyError(f"word {word!r} is not in the vocabulary "
                                  f"({', '.join(self.all_words)})") from None

    def behaviours_of(self, words):
        """Vectorised :meth:`behaviour_of`: array of words -> array of behaviours (str)."""
        w = np.asarray(words).astype(str)
        uniq, inv = np.unique(w, return_inverse=True)
        return np.array([self.behaviour_of(u) for u in uniq], dtype=object)[inv.reshape(-1)] \
            .astype(str).reshape(w.shape)

    def rng(self, stream_seed=None):
        """The generator of the ``random`` rule for a stream seeded ``stream_seed``.

        It is kept apart from the stream's own generator, so the words never change the
        trajectory.
        """
        if stream_seed is None and self.seed is None:
            return np.random.default_rng()
        key = [int(self.seed or 0), 17]
        if stream_seed is not None:
            key.append(int(stream_seed))
        return np.random.default_rng(np.random.SeedSequence(key))

    def word_for(self, behaviour, episode, rng=None):
        """The word said for the ``episode``-th episode (0, 1, ...) of ``behaviour``.

        ``rng`` (from :meth:`rng`) is needed by the ``random`` rule only, and drawn from only
        when the behaviour has more than one word.
        """
        try:
            ws = self.words[behaviour]
        except KeyError:
            raise VocabularyError(f"unknown behaviour {behaviour!r} "
                                  f"(expected one of {', '.join(BEHAVIOURS)})") from None
        if len(ws) == 1 or self.rule == "fixed":
            return ws[0]
        if self.rule == "alternate":
            return ws[int(episode) % len(ws)]
        if rng is None:
            raise VocabularyError("the 'random' vocabulary rule needs a generator (rng)")
        return ws[int(rng.integers(len(ws)))]

    def code_distances(self):
        """Euclidean distances between the words' 80-unit phoneme codes.

        ``within``: the pairs naming the same behaviour; ``between``: pairs naming different
        ones; ``phonemes``: each word's phonemes.
        """
        codes = _codes()
        c = {w: np.asarray(codes.language_code(w), np.float64) for w in self.all_words}
        within, between = {}, {}
        ws = self.all_words
        for i, a in enumerate(ws):
            for b in ws[i + 1:]:
                d = float(np.linalg.norm(c[a] - c[b]))
                (within if self._owner[a] == self._owner[b] else between)[f"{a}-{b}"] = d
        return {"within": within, "between": between,
                "phonemes": {w: list(codes.phonemes(w)) for w in ws}}


#: Today's three words: each behaviour named by itself, fixed.
DEFAULT = Vocabulary()
#: The synonyms of the experiment (issue 17).
SYNONYMS = Vocabulary.from_spec("go=go,run;pick=pick,fetch;lift=lift,raise", rule="random")
