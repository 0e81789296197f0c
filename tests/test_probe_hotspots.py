"""scripts/probe_hotspots.py: each hot spot of a word with the steps its units win.

The probe's claim (docs/models.md, "Where the word regions of single `best` split") is that
'pick''s wins on single `best` pile up in two places of its block, its turns far from the
table and its final straight approach. Here hand-made winners with a known split check that
the steps are assigned to the right hot spot, and a model the probe cannot read is refused in
one line.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import probe_hotspots  # noqa: E402

SHAPE = (4, 8)


def test_steps_go_to_the_hot_spot_their_winner_lies_in():
    # six steps of the word won by unit 0 (far, forward), four by the opposite corner (near,
    # turning right); two steps of another word elsewhere are not the word's
    win = np.array([0] * 6 + [31] * 4 + [12, 12])
    sel = np.array([True] * 10 + [False] * 2)
    steps = {"x": np.array([1.5] * 6 + [0.5] * 4 + [9.0] * 2),
             "y": np.array([0.1] * 6 + [-0.2] * 4 + [9.0] * 2),
             "action": np.array([0] * 6 + [2] * 4 + [1] * 2)}
    spots, outside = probe_hotspots.spots_of_word(win, sel, SHAPE, steps)
    assert [s["mass_share"] for s in spots] == [0.6, 0.4]
    assert [s["mean_x"] for s in spots] == [1.5, 0.5]
    assert [s["mean_y"] for s in spots] == [0.1, -0.2]
    assert [s["teacher_actions"] for s in spots] == [[6, 0, 0, 0], [0, 0, 4, 0]]
    assert outside == 0.0


def test_a_hierarchical_model_is_refused_in_one_line():
    with pytest.raises(SystemExit) as exc:
        probe_hotspots.main(["--weights", str(ROOT / "bags" / "weights" / "hierarchical.npz"),
                             "--episodes", "2"])
    msg = str(exc.value)
    assert msg.startswith("probe_hotspots: ") and "single layer" in msg and "\n" not in msg
