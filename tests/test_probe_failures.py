"""scripts/probe_failures.py: how network-only episodes fail (turn cycles, stuck, other).

The probe's claim (docs/models.md, "Recovery runs with half as much training again") is that
single `best`'s 'go' failures are left-right turn cycles until the step cap. Here hand-made
action sequences check the sorting, a real run checks that the counts add up, and a bad
weights file is refused in one line.
"""
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import probe_failures as probe  # noqa: E402

F, B, R, L = range(4)


@pytest.mark.parametrize("actions, hits, kind", [
    ([F, F] + [R, L] * 4, [False] * 10, "turn cycle"),
    ([L, R] * 4, [False] * 8, "turn cycle"),
    ([F] * 8, [True] * 8, "stuck"),
    ([B] * 9, [False] + [True] * 8, "stuck"),
    ([R] * 8, [False] * 8, "other"),             # turning one way only is no cycle
    ([R, L, R, L, F, R, L, R], [False] * 8, "other"),
    ([F] * 8, [True] * 7 + [False], "other"),
    ([R, L, R], [False] * 3, "other"),            # too short to tell
])
def test_failures_are_sorted_by_their_last_actions(actions, hits, kind):
    assert probe.kind_of_failure(actions, hits) == kind


def test_the_counts_of_a_real_run_add_up(capsys):
    weights = ROOT / "bags" / "weights" / "single.npz"
    assert probe.main(["--weights", str(weights), "--word", "go", "--episodes", "4",
                       "--seed", "3"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert sum(report["ends"].values()) == 4
    failed = sum(n for end, n in report["ends"].items() if end.startswith("failure"))
    assert sum(report["failures"].values()) == failed == len(report["listed"])
    assert report["success_rate"] == pytest.approx(1 - failed / 4)
    assert all(set(f["last"]) <= set("FBRL") for f in report["listed"])
    # every contact is either a successful episode's or one listed failure's
    listed = sum(f["contacts"] for f in report["listed"])
    assert listed == sum(report["failure_contacts"].values())
    assert report["contacts_per_episode"] * 4 == pytest.approx(
        listed + report["contacts_in_successes"])


def test_contacts_are_counted_per_episode_and_kind(monkeypatch):
    class Res:
        def __init__(self, success, hits, actions):
            self.success, self.hits, self.actions = success, hits, actions
            self.collisions = sum(hits)                 # as run_episode counts them
            self.steps, self.end_reason = len(actions), "goal" if success else "cap"

    episodes = iter([Res(True, [False, True, False], [F, F, R]),
                     Res(False, [False] + [True] * 8, [F] * 9),
                     Res(False, [False] * 8, [R, L] * 4)])
    monkeypatch.setattr(probe, "run", lambda model, word, pose: (next(episodes), 0))
    monkeypatch.setattr(probe, "teacher_steps", lambda word, pose: 3)   # not long
    report = probe.failures(None, "pick", 3, 5)
    assert report["long_successes"] == 0 and report["long"] == []
    assert report["contacts_in_successes"] == 1
    assert report["failure_contacts"] == {"stuck": 8, "turn cycle": 0}
    assert report["contacts_per_episode"] == pytest.approx(9 / 3)
    assert [f["contacts"] for f in report["listed"]] == [8, 0]
    assert report["success_rate"] == pytest.approx(1 / 3)


def test_a_long_success_is_listed_where_it_parts_from_the_teacher(monkeypatch):
    """A 'go' that makes the teacher's turn one step early: outside go's wall zone, so it
    goes round again; listed as long, parting from the teacher at that step, L against F."""
    from mirrorbot_teacher.behaviours import run_episode, teacher_action

    start = (0.0, 0.0, 0.0)
    teacher = run_episode("go", start, teacher_action)
    actions = [int(a) for a in teacher.actions]
    k = next(i for i, a in enumerate(actions) if a in (R, L))   # the teacher's first turn
    assert k > 1 and probe.parting("go", teacher) == {"step": None}
    # the teacher's whole turn, one step early (as seed 191's hierarchical 'go' does)
    early = iter(actions[:k - 1] + [actions[k]] * (len(actions) - k))

    def student(word, pose):
        a = next(early, None)
        return teacher_action(word, pose) if a is None else a

    res = run_episode("go", start, student)
    parts = probe.parting("go", res)
    assert (parts["step"], parts["student"], parts["teacher"]) == (k - 1, "L", "F")
    assert parts["wall_m"] >= 0 and parts["free_m"] >= 0
    assert res.success and res.steps >= probe.LONG * teacher.steps   # round again: long
    monkeypatch.setattr(probe, "run", lambda model, word, pose: (res, 0))
    monkeypatch.setattr(probe, "teacher_steps", lambda word, pose: int(teacher.steps))
    report = probe.failures(None, "go", 2, 5)
    assert report["long_successes"] == 2 and report["long"][0]["parts"] == parts
    assert report["long"][0]["teacher_steps"] == teacher.steps


def test_a_training_option_is_refused_in_one_line():
    weights = ROOT / "bags" / "weights" / "single.npz"
    with pytest.raises(SystemExit) as exc:
        probe.main(["--weights", str(weights), "--set", "sigma_wake=3"])
    msg = str(exc.value)
    assert msg.startswith("probe_failures: --set sigma_wake") and "\n" not in msg


def test_a_missing_weights_file_is_refused_in_one_line(tmp_path):
    with pytest.raises(SystemExit) as exc:
        probe.main(["--weights", str(tmp_path / "none.npz")])
    msg = str(exc.value)
    assert msg.startswith("probe_failures: ") and "none.npz" in msg and "\n" not in msg
