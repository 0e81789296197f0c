# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""English phonemes, their 20 phonetic features, and word pronunciations (paper section 5.2).

Two data files ship in ``data/`` (no third-party package is imported at run time):

* ``phoneme_features.csv``: the 46 phonemes x 20 binary features, generated from
  PanPhon (MIT) by ``scripts/make_phoneme_table.py``;
* ``cmudict.dict.gz``: the CMU Pronouncing Dictionary (BSD-2-clause,
  ``LICENSE.cmudict``), read lazily: only when a word outside the small
  built-in cache :data:`BUILTIN_PRONUNCIATIONS` is asked for.

The CMU dictionary is American and ARPAbet-coded (39 phonemes + stress); the
paper's inventory is CELEX's British English one.  :func:`arpabet_to_phonemes`
maps one to the other with these rules (see docs/codes.md):

* stress decides the central vowels: ``AH1/AH2`` -> /ʌ/, ``AH0`` -> /ə/,
  ``ER1/ER2`` -> /ɜː/, ``ER0`` -> /ə/;
* non-rhotic r: an ``R`` after a vowel and not before a vowel is dropped and the
  vowel becomes RP's long vowel or centring diphthong (``IH/IY R`` -> /ɪə/,
  ``EH/EY/AE R`` -> /eə/, ``UH/UW R`` -> /ʊə/, ``AA R`` -> /ɑː/, ``AO/OW R``
  -> /ɔː/; ``ER`` before a vowel keeps an /r/);
* the lot vowel, merged in American: ``AA`` -> /ɒ/ when the word is spelled
  with an *o* (``hot``), else /ɑː/ (``father``); ``AO`` -> /ɒ/ when spelled
  with an *o* but none of *au aw ough al or oa oo* (``dog``, ``long``), else
  /ɔː/ (``law``, ``call``);
* a word-final ``IY0`` (``happy``) -> /ɪ/ as in CELEX;
* ``AH0 L`` / ``AH0 N`` after an obstruent at the word end (or before a final
  ``S/Z/D``) -> syllabic /l̩/, /n̩/ (``bottle``, ``button``, ``bottles``; but
  ``lemon``, ``elephant`` keep /ə n/).

These are spelling heuristics, not a British dictionary: they get the common
cases right and occasionally pick the wrong one of two neighbouring vowels,
which only moves a word's code by a feature or two.
"""
from __future__ import annotations

import csv
import gzip
import re
from functools import lru_cache
from pathlib import Path

import numpy as np

#: The shipped data files.  (Relative to this file, not importlib.resources: run from the
#: repository root, ``mirrorbot_student`` can also resolve to the ament folder.)
DATA_DIR = Path(__file__).resolve().parent / "data"
#: Number of phonemes and of features per phoneme (paper section 5.2).
N_PHONEMES = 46
N_FEATURES = 20
#: Phoneme slots of the language area: 4 x 20 = 80 units.
N_SLOTS = 4

#: ARPAbet pronunciations of the words the project uses, so that coding them
#: never opens the dictionary (start-up stays lean).  Taken from cmudict.
BUILTIN_PRONUNCIATIONS = {
    "go": "G OW1",
    "pick": "P IH1 K",
    "lift": "L IH1 F T",
    "stop": "S T AA1 P",
    "turn": "T ER1 N",
    "left": "L EH1 F T",
    "right": "R AY1 T",
    "forward": "F AO1 R W ER0 D",
    "back": "B AE1 K",
    "table": "T EY1 B AH0 L",
}


class UncodableWordError(ValueError):
    """A word the language area cannot code (empty, not a word, unknown, or too long)."""


_VOWELS = {
    "AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW"
}
_CONSONANTS = {
    "B": "b", "CH": "tʃ", "D": "d", "DH": "ð", "F": "f", "G": "g", "HH": "h", "JH": "dʒ",
    "K": "k", "L": "l", "M": "m", "N": "n", "NG": "ŋ", "P": "p", "R": "r", "S": "s",
    "SH": "ʃ", "T": "t", "TH": "θ", "V": "v", "W": "w", "Y": "j", "Z": "z", "ZH": "ʒ",
}
#: vowels whose mapping does not depend on stress, spelling or context
#: consonants after which AH0 L / AH0 N becomes syllabic /l̩/, /n̩/
_OBSTRUENTS = {
    "B", "CH", "D", "DH", "F", "G", "JH", "K", "P", "S", "SH", "T", "TH", "V", "Z", "ZH"
}
_PLAIN_VOWELS = {"AE": "æ", "AW": "aʊ", "AY": "aɪ", "EH": "e", "EY": "eɪ", "IH": "ɪ",
                 "IY": "iː", "OW": "əʊ", "OY": "ɔɪ", "UH": "ʊ", "UW": "uː"}
#: vowel + non-prevocalic R -> RP vowel (the R is dropped)
_BEFORE_R = {"IH": "ɪə", "IY": "ɪə", "EH": "eə", "EY": "eə", "AE": "eə", "UH": "ʊə",
             "UW": "ʊə", "AA": "ɑː", "AO": "ɔː", "OW": "ɔː"}
_WORD_RE = re.compile(r"^[a-z]+(?:'[a-z]+)?$")


@lru_cache(maxsize=1)
def feature_table():
    """The shipped phoneme feature table.

    Returns
    -------
    symbols : tuple of str, (46,)
        Broad IPA symbols, in table order.
    features : tuple of str, (20,)
        Feature names.
    patterns : ndarray of uint8, shape (46, 20)
        Binary feature pattern of each phoneme (read-only).
    arpabet : tuple of str, (46,)
        The ARPAbet source of each phoneme (descriptive).
    """
    text = (DATA_DIR / "phoneme_features.csv").read_text("utf-8")
    rows = list(
        csv.reader(line for line in text.splitlines() if line and not line.startswith("#"))
    )
    header, body = rows[0], rows[1:]
    features = tuple(header[3:])
    patterns = np.array([[int(v) for v in r[3:]] for r in body], dtype=np.uint8)
    if patterns.shape != (N_PHONEMES, N_FEATURES):
        raise RuntimeError(f"phoneme table has shape {patterns.shape}, expected (46, 20)")
    patterns.setflags(write=False)
    return tuple(r[0] for r in body), features, patterns, tuple(r[1] for r in body)


@lru_cache(maxsize=1)
def _index():
    symbols = feature_table()[0]
    return {s: i for i, s in enumerate(symbols)}


def phoneme_pattern(symbol):
    """20-feature binary pattern (20,) uint8 of one phoneme given by its IPA symbol."""
    idx = _index()
    if symbol not in idx:
        raise ValueError(f"unknown phoneme {symbol!r}; expected one of {sorted(idx)}")
    return feature_table()[2][idx[symbol]]


@lru_cache(maxsize=1)
def _cmudict():
    """word -> ARPAbet string of its first pronunciation (about 126k words, ~0.5 s to load)."""
    raw = (DATA_DIR / "cmudict.dict.gz").read_bytes()
    out = {}
    for line in gzip.decompress(raw).decode("utf-8").splitlines():
        entry = line.split("#", 1)[0].split()
        if not entry or "(" in entry[0]:  # 'word(2)' = an alternative pronunciation
            continue
        out.setdefault(entry[0], " ".join(entry[1:]))
    return out


def normalise_word(word):
    """Lower-case, stripped ``word``.

    Raises :class:`UncodableWordError` if it is no English word form.
    """
    if not isinstance(word, str):
        raise UncodableWordError(f"word must be a string, got {type(word).__name__} {word!r}")
    w = word.strip().lower()
    if not w:
        raise UncodableWordError(f"cannot code an empty word ({word!r})")
    if not _WORD_RE.match(w):
        raise UncodableWordError(
            f"cannot code {word!r}: expected one English word of letters a-z "
            f"(optionally one apostrophe, as in \"don't\")")
    return w


def pronunciation(word):
    """ARPAbet pronunciation of ``word`` (list of str with stress digits), from the CMU dictionary.

    Raises
    ------
    UncodableWordError
        If the word is not a word or not in the dictionary.
    """
    w = normalise_word(word)
    arpa = BUILTIN_PRONUNCIATIONS.get(w)
    if arpa is None:
        arpa = _cmudict().get(w)
    if arpa is None:
        raise UncodableWordError(
            f"cannot code {word!r}: it is not in the CMU Pronouncing Dictionary"
        )
    return arpa.split()


def arpabet_to_phonemes(arpabet, spelling=""):
    """Map an ARPAbet pronunciation to the 46-phoneme (CELEX-style, British) inventory.

    Parameters
    ----------
    arpabet : sequence of str
        ARPAbet symbols with vowel stress digits, e.g. ``["G", "OW1"]``.
    spelling : str
        The word's spelling, for the lot-vowel rule (module docstring).

    Returns
    -------
    list of str
        Broad IPA symbols, each a row of :func:`feature_table`.
    """
    base = [re.sub(r"\d", "", a) for a in arpabet]
    stress = [a[-1] if a[-1:].isdigit() else "" for a in arpabet]
    for a in base:
        if a not in _VOWELS and a not in _CONSONANTS:
            raise ValueError(f"unknown ARPAbet symbol {a!r} in {' '.join(arpabet)!r}")
    spelled_o = "o" in spelling
    ao_long = any(s in spelling for s in ("au", "aw", "ough", "al", "or", "oa", "oo"))
    n = len(base)
    out = []
    i = 0
    while i < n:
        a, s = base[i], stress[i]
        nxt = base[i + 1] if i + 1 < n else None
        after = base[i + 2] if i + 2 < n else None
        if a in _VOWELS:
            # non-rhotic r: R not followed by a vowel is absorbed by the vowel before it
            if nxt == "R" and a in _BEFORE_R and (after is None or after not in _VOWELS):
                out.append(_BEFORE_R[a])
                i += 2
                continue
            if (
                a == "AH"
                and s == "0"
                and nxt in ("L", "N")
                and i > 0
                and base[i - 1] in _OBSTRUENTS
                and (after is None or (i + 3 == n and after in ("Z", "S", "D")))
            ):
                out.append("l̩" if nxt == "L" else "n̩")  # syllabic consonant ('bottle', 'button')
                i += 2
                continue
            if a == "AH":
                out.append("ə" if s == "0" else "ʌ")
            elif a == "ER":
                out.append("ə" if s == "0" else "ɜː")
                if nxt is not None and nxt in _VOWELS:
                    out.append("r")  # linking r before a vowel
            elif a == "AA":
                out.append("ɒ" if spelled_o else "ɑː")
            elif a == "AO":
                out.append("ɒ" if spelled_o and not ao_long else "ɔː")
            elif a == "IY" and s == "0" and nxt is None:
                out.append("ɪ")  # happY
            else:
                out.append(_PLAIN_VOWELS[a])
        else:
            out.append(_CONSONANTS[a])
        i += 1
    return out


@lru_cache(maxsize=4096)
def _phonemes_cached(w):
    return tuple(arpabet_to_phonemes(pronunciation(w), spelling=w))


def phonemes(word):
    """The phonemes of an English word (broad IPA, 46-phoneme inventory).

    Parameters
    ----------
    word : str
        Any English word in the CMU Pronouncing Dictionary (case-insensitive).

    Returns
    -------
    list of str
        E.g. ``phonemes("go") == ["g", "əʊ"]``, ``phonemes("lift") == ["l", "ɪ", "f", "t"]``.

    Raises
    ------
    UncodableWordError
        Empty, non-alphabetic or unknown word.  (The 4-slot limit is checked by
        :func:`mirrorbot_student.codes.language_code`, not here.)
    """
    return list(_phonemes_cached(normalise_word(word)))
