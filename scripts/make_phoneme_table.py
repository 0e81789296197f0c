#!/usr/bin/env python3
"""Regenerate ``mirrorbot_student/mirrorbot_student/data/phoneme_features.csv`` from panphon.

The student's language area codes each phoneme as a binary pattern of 20
phonetic features (paper section 5.2: 46 English phonemes, "based on the
phonemes in the CELEX lexical databases", 20 features, "similar phonemes have
similar structures").  This script derives that table from panphon's feature
table (``ipa_all.csv``, MIT licence) so the numbers are not hand-typed:

* the 46 phonemes: the 24 consonants and 20 vowels/diphthongs of British
  English (CELEX's RP inventory) plus CELEX's two most frequent syllabic
  consonants /n̩/ and /l̩/;
* the 20 features: 18 of panphon's 24 features that vary over these phonemes
  (dropped: ``velaric``, ``cg``, ``hitone``, ``hireg`` are constant over
  English; ``sg`` only marks /h/ and ``delrel`` only the affricates, both
  already unique without them), plus two off-glide features for diphthongs;
* binary: panphon ``+`` -> 1, ``-`` and ``0`` (unspecified) -> 0;
* diphthongs (panphon has no single-segment diphthongs): the features of the
  nucleus (first element), with ``long`` = 1 (diphthongs are phonologically
  long, like CELEX's long vowels), ``offglide_front`` = 1 when gliding to /ɪ/,
  ``offglide_back`` = 1 when gliding to /ʊ/; centring diphthongs (to /ə/) set
  neither and differ from the short nucleus by ``long``.

The script checks that the dropped features are constant or redundant, that
all 46 patterns are distinct, and prints the closest pairs.  panphon is only a
development dependency (``pip install panphon==0.22.2``); the CSV is shipped.

Usage: ``python scripts/make_phoneme_table.py [--check]`` (``--check`` compares
with the shipped file instead of writing it; exit 1 on a difference).
"""
from __future__ import annotations

import argparse
import io
import itertools
import sys
from pathlib import Path

OUT = (
    Path(__file__).resolve().parents[1]
    / "mirrorbot_student"
    / "mirrorbot_student"
    / "data"
    / "phoneme_features.csv"
)

#: (broad IPA as used by the code, panphon segment, ARPAbet source, example word)
#: Broad symbols follow British dictionary practice (g, r, tʃ, dʒ); panphon needs
#: the narrow symbols (ɡ, ɹ, t͡ʃ, d͡ʒ).
CONSONANTS = [
    ("p", "p", "P", "pick"), ("b", "b", "B", "bee"), ("t", "t", "T", "tea"),
    ("d", "d", "D", "day"), ("k", "k", "K", "key"), ("g", "ɡ", "G", "go"),
    ("m", "m", "M", "me"), ("n", "n", "N", "no"), ("ŋ", "ŋ", "NG", "sing"),
    ("f", "f", "F", "fee"), ("v", "v", "V", "van"), ("θ", "θ", "TH", "thin"),
    ("ð", "ð", "DH", "this"), ("s", "s", "S", "see"), ("z", "z", "Z", "zoo"),
    ("ʃ", "ʃ", "SH", "she"), ("ʒ", "ʒ", "ZH", "vision"), ("h", "h", "HH", "hat"),
    ("tʃ", "t͡ʃ", "CH", "chin"), ("dʒ", "d͡ʒ", "JH", "jam"), ("l", "l", "L", "lift"),
    ("r", "ɹ", "R", "red"), ("w", "w", "W", "wet"), ("j", "j", "Y", "yes"),
]
SYLLABICS = [
    ("n̩", "n̩", "final AH0 N after an obstruent", "button"),
    ("l̩", "l̩", "final AH0 L after an obstruent", "bottle"),
]
VOWELS = [
    ("iː", "iː", "IY", "see"), ("ɪ", "ɪ", "IH (and final IY0)", "pick"),
    ("e", "e", "EH", "bed"), ("æ", "æ", "AE", "cat"),
    ("ɑː", "ɑː", "AA (and AA R)", "father"), ("ɒ", "ɒ", "AA/AO spelled o", "hot"),
    ("ɔː", "ɔː", "AO (and AO/OW R)", "law"), ("ʊ", "ʊ", "UH", "put"),
    ("uː", "uː", "UW", "blue"), ("ʌ", "ʌ", "AH1/AH2", "cup"),
    ("ɜː", "ɜː", "ER1/ER2", "bird"), ("ə", "ə", "AH0/ER0", "about"),
]
#: diphthong -> (nucleus panphon segment, glide: 'front' | 'back' | 'centring')
DIPHTHONGS = [
    ("eɪ", "e", "front", "EY", "day"), ("aɪ", "a", "front", "AY", "my"),
    ("ɔɪ", "ɔ", "front", "OY", "boy"), ("əʊ", "ə", "back", "OW", "go"),
    ("aʊ", "a", "back", "AW", "now"), ("ɪə", "ɪ", "centring", "IH/IY R", "near"),
    ("eə", "e", "centring", "EH/EY/AE R", "hair"), ("ʊə", "ʊ", "centring", "UH/UW R", "pure"),
]
DROPPED = ("velaric", "cg", "hitone", "hireg", "sg", "delrel")
GLIDE_FEATURES = ("offglide_front", "offglide_back")


def build():
    """Return (feature names (20,), rows [(ipa, arpabet, example, bits (20,))])."""
    import panphon

    table = panphon.FeatureTable()
    names = list(table.names)

    def vec(seg):
        vs = table.word_to_vector_list(seg, numeric=True)
        if len(vs) != 1:
            raise SystemExit(f"panphon does not read {seg!r} as one segment: {vs}")
        return dict(zip(names, vs[0]))

    raw = []  # (ipa, arpabet, example, {feature: -1/0/1}, glide bits)
    for ipa, seg, arpa, ex in CONSONANTS + SYLLABICS + VOWELS:
        raw.append((ipa, arpa, ex, vec(seg), (0, 0)))
    for ipa, nucleus, glide, arpa, ex in DIPHTHONGS:
        f = vec(nucleus)
        f["long"] = 1
        raw.append((ipa, arpa, ex, f, (int(glide == "front"), int(glide == "back"))))
    if len(raw) != 46:
        raise SystemExit(f"expected 46 phonemes, have {len(raw)}")

    kept = [n for n in names if n not in DROPPED]
    for n in kept:
        if len({r[3][n] > 0 for r in raw}) < 2:
            raise SystemExit(f"feature {n!r} does not vary over the 46 phonemes")
    feats = kept + list(GLIDE_FEATURES)
    if len(feats) != 20:
        raise SystemExit(f"expected 20 features, have {len(feats)}: {feats}")
    rows = [
        (ipa, arpa, ex, [int(f[n] > 0) for n in kept] + list(g)) for ipa, arpa, ex, f, g in raw
    ]

    patterns = {}
    for ipa, _, _, bits in rows:
        other = patterns.setdefault(tuple(bits), ipa)
        if other != ipa:
            raise SystemExit(f"phonemes {other!r} and {ipa!r} have the same pattern")
    # the dropped features must not be needed for distinctness either
    for n in DROPPED:
        values = {r[0]: r[3][n] for r in raw}
        if len(set(values.values())) > 1:
            marked = sorted(k for k, v in values.items() if v > 0)
            print(
                f"note: dropped feature {n!r} is + only for {marked} (still distinct without it)"
            )
    return feats, rows


def render(feats, rows):
    buf = io.StringIO()
    buf.write(
        "# MirrorBot phoneme feature table: 46 English phonemes x 20 binary phonetic features.\n# "
        "Generated by scripts/make_phoneme_table.py -- do not edit by hand.\n# Sources: phoneme "
        "inventory after CELEX (Baayen, Piepenbrock & Gulikers 1995, English\n#   RP set: 24 "
        "consonants, 20 vowels and diphthongs, syllabic n and l);\n#   features from PanPhon "
        "0.22.2 ipa_all.csv (Mortensen et al. 2016, MIT licence,\n#   see LICENSE.panphon), '+' "
        "-> 1, '-' and '0' -> 0, 18 of its 24 features;\n#   offglide_front/offglide_back are "
        "ours: diphthong = nucleus features + long=1 +\n#   off-glide direction (to ɪ: front, to "
        "ʊ: back, to ə: neither).\n# Columns: ipa (broad symbol used by mirrorbot), arpabet (CMU "
        "dict source), example, features.\n"
    )
    buf.write(",".join(["ipa", "arpabet", "example"] + feats) + "\n")
    for ipa, arpa, ex, bits in rows:
        buf.write(",".join([ipa, arpa, ex] + [str(b) for b in bits]) + "\n")
    return buf.getvalue()


def closest_pairs(rows, k=8):
    d = []
    for (a, _, _, x), (b, _, _, y) in itertools.combinations(rows, 2):
        d.append((sum(i != j for i, j in zip(x, y)), a, b))
    return sorted(d)[:k]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--check", action="store_true", help="compare with the shipped CSV, write nothing"
    )
    args = ap.parse_args(argv)
    feats, rows = build()
    text = render(feats, rows)
    print(
        "closest pairs (Hamming distance):",
        ", ".join(f"{a}-{b}:{h}" for h, a, b in closest_pairs(rows))
    )
    if args.check:
        same = OUT.exists() and OUT.read_text(encoding="utf-8") == text
        print(
            "shipped table is up to date" if same else f"{OUT} differs from panphon's derivation"
        )
        return 0 if same else 1
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUT}: {len(rows)} phonemes x {len(feats)} features")
    return 0


if __name__ == "__main__":
    sys.exit(main())
