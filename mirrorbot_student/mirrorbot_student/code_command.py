# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot code``: print the student's language code of a word or vision code of a pose.

Examples::

    mirrorbot code --word pick            # phonemes and the 4 x 20 code as a grid
    mirrorbot code --pose 0.5 0.1 30      # 96-unit vision code of x, y (m), phi (deg)
    mirrorbot code --word go --json       # the same as one JSON object
"""
from __future__ import annotations

import argparse
import json
import sys

DESCRIPTION = """\
Print the student's input code of a word (language area, 4 phoneme slots x 20
phonetic features) or of a pose (high-level vision area, 36 x + 36 y + 24 phi
Gaussian units)."""

POSE_HELP = """\
a pose in the PERCEPTUAL frame (docs/frame.png): X = distance of the robot
centre from the front wall (the one with the table), metres, 0..2;
Y = lateral offset from the table, metres, -1..1, positive = to the right;
PHI = heading in degrees relative to facing the front wall, positive = turned
left (counter-clockwise), any value (wrapped to [-180, 180))"""

#: short column headers for the 20 features in the grid
_SHORT = {"offglide_front": "glF", "offglide_back": "glB", "strid": "strd", "distr": "dist",
          "round": "rnd", "tense": "tns", "cont": "cnt", "cons": "cns"}


def _parser():
    ap = argparse.ArgumentParser(prog="mirrorbot code", description=DESCRIPTION,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    what = ap.add_mutually_exclusive_group(required=True)
    what.add_argument(
        "--word", metavar="WORD", help="an English word of at most 4 phonemes, e.g. go, pick, lift"
    )
    what.add_argument("--pose", nargs=3, metavar=("X", "Y", "PHI"), help=POSE_HELP)
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    return ap


def _number(name, text):
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{name} must be a number, got {text!r}") from None


def _word(word, as_json):
    from mirrorbot_student import codes
    from mirrorbot_student.phonemes import pronunciation

    code = codes.language_code(word)  # raises UncodableWordError first, with the reason
    ph = codes.phonemes(word)
    features = list(codes.feature_table()[1])
    grid = code.reshape(codes.N_SLOTS, codes.N_FEATURES).astype(int)
    if as_json:
        return json.dumps({"word": word.strip().lower(), "phonemes": ph,
                           "arpabet": pronunciation(word), "features": features,
                           "code": grid.tolist()})
    heads = [_SHORT.get(f, f) for f in features]
    width = max(len(h) for h in heads)
    lines = [
        f"word: {word.strip().lower()}",
        f"phonemes: /{' '.join(ph)}/   (CMU ARPAbet: {' '.join(pronunciation(word))})",
        f"language code: {codes.N_SLOTS} phoneme slots x {codes.N_FEATURES} features "
        f"(units {codes.LANGUAGE.start}..{codes.LANGUAGE.stop - 1} of z; 1 = feature present)",
        "",
        "slot phon " + " ".join(h.rjust(width) for h in heads),
    ]
    for s in range(codes.N_SLOTS):
        label = ph[s] if s < len(ph) else "-"
        lines.append(f"{s + 1:>4} {label:<4} " + " ".join(str(v).rjust(width) for v in grid[s]))
    return "\n".join(lines)


def _pose(values, as_json):
    import numpy as np

    from mirrorbot_sim import frame
    from mirrorbot_student import codes

    x, y, phi = (_number(n, v) for n, v in zip(("X", "Y", "PHI"), values))
    v = codes.vision_code(x, y, phi)
    parts = {"x": v[codes.VISION_X], "y": v[codes.VISION_Y], "phi": v[codes.VISION_PHI]}
    peaks = {k: int(np.argmax(a)) for k, a in parts.items()}
    phi_w = float(frame.wrap_deg(phi))
    if as_json:
        return json.dumps({"frame": "perceptual", "x": x, "y": y, "phi": phi_w,
                           "sigma_units": codes.VISION_SIGMA, "peak_unit": peaks,
                           "code": [round(float(a), 6) for a in v]})
    centres = {
        "x": (frame.X_CENTRES, "m"), "y": (frame.Y_CENTRES, "m"), "phi": (frame.PHI_CENTRES, "deg")
    }
    lines = [
        f"pose (perceptual frame): x = {x:g} m from the front wall, y = {y:g} m "
        f"({'right' if y > 0 else 'left' if y < 0 else 'centre'} of the table), phi = {phi_w:g} "
        "deg",
        f"vision code: 96 units = x 36 | y 36 | phi 24, Gaussian width {codes.VISION_SIGMA:g} "
        "unit spacing",
        "",
    ]
    for k, a in parts.items():
        c, unit = centres[k]
        lines.append(f"{k} ({a.size} units, centres {c[0]:g}..{c[-1]:g} {unit}), "
                     f"peak unit {peaks[k]} at {c[peaks[k]]:.3g} {unit}:")
        for s in range(0, a.size, 12):
            lines.append(f"  {s:>2}: " + " ".join(f"{u:.2f}" for u in a[s:s + 12]))
    return "\n".join(lines)


def main(argv=None):
    """Run ``mirrorbot code``; returns the exit code (2 on bad input)."""
    ap = _parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:  # argparse: --help (0) or a usage error (2, message already printed)
        return int(e.code or 0)
    try:
        text = (
            _word(args.word, args.json) if args.word is not None else _pose(args.pose, args.json)
        )
    except ValueError as e:  # includes UncodableWordError
        print(f"mirrorbot code: error: {e}", file=sys.stderr)
        return 2
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
