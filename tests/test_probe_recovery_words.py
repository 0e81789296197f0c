"""scripts/probe_recovery_words.py: recovery perturbations inside the named behaviours only.

The probe's rows in docs/models.md ("Recovery runs inside 'pick' only") rest on the swapped
loop perturbing each behaviour with its own run length; here the loop's own steps check it,
and a malformed run list is refused in one line.
"""
import sys
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import probe_recovery_words as probe  # noqa: E402
from mirrorbot_teacher.sequencer import Sequencer  # noqa: E402


def _injected(seq, n):
    """Injected steps per behaviour, and the longest run of one injected action per behaviour."""
    count, longest, run, last = Counter(), Counter(), 0, None
    for s in seq.steps(n):
        if s.teacher:
            run, last = 0, None
            continue
        key = (s.behaviour, s.episode, s.action)
        run = run + 1 if key == last else 1
        last = key
        count[s.behaviour] += 1
        longest[s.behaviour] = max(longest[s.behaviour], run)
    return count, longest


def test_only_the_named_behaviour_is_perturbed_and_with_its_run_length(monkeypatch):
    monkeypatch.setattr(probe.WordedSequencer, "RUNS", {"go": 0.0, "lift": 0.0, "pick": 5.0})
    count, longest = _injected(probe.WordedSequencer(seed=3, perturb=0.1), 20_000)
    assert set(count) == {"pick"} and count["pick"] > 500
    assert longest["pick"] >= 8          # geometric runs of mean 5, not single steps


def test_runs_of_one_everywhere_give_the_loop_of_before(monkeypatch):
    monkeypatch.setattr(probe.WordedSequencer, "RUNS", {})
    worded = [(s.pose, s.action, s.teacher) for s in
              probe.WordedSequencer(seed=4, perturb=0.1).steps(3_000)]
    plain = [(s.pose, s.action, s.teacher) for s in Sequencer(seed=4, perturb=0.1).steps(3_000)]
    assert worded == plain


@pytest.mark.parametrize("spec", ["pick", "pick=0.5", "walk=2", "pick=x", ""])
def test_a_malformed_run_list_is_refused_in_one_line(spec):
    with pytest.raises(SystemExit) as exc:
        probe.main(["--runs", spec, "--", "train"])
    msg = str(exc.value)
    assert msg.startswith("probe_recovery_words: --runs: expected") and "\n" not in msg


def test_seeds_is_refused_in_one_line():
    with pytest.raises(SystemExit) as exc:
        probe.main(["--runs", "pick=3", "--", "train", "--seeds", "0-2"])
    assert "expected one --seed per call" in str(exc.value)
