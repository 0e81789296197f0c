"""scripts/probe_dagger.py: the aggregated steps are the visited states with the teacher's labels.

The probe's figures (docs/models.md, "The student's own states, labelled by the teacher") rest
on ``rollout_steps`` labelling every state a policy visits with :func:`teacher_action` and on
``splice`` keeping the schedule's length and the order of both streams; here both are checked
with the teacher and a policy that only drives forward.
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from probe_dagger import rollout_steps, splice  # noqa: E402

from mirrorbot_student.codes import encode  # noqa: E402
from mirrorbot_student.models import M  # noqa: E402
from mirrorbot_teacher.behaviours import WORDS, run_episode, teacher_action  # noqa: E402
from mirrorbot_teacher.teacher_eval import loop_start_poses_all  # noqa: E402


def _forward():
    return lambda word, pose: 0


def test_the_teachers_own_states_carry_its_own_actions():
    starts = loop_start_poses_all(2, 5)
    Z, changed, info = rollout_steps(lambda: teacher_action, starts)
    runs = [run_episode(w, p, teacher_action) for w in WORDS for p in starts[w]]
    assert info["steps"] == len(Z) == sum(r.steps for r in runs)
    assert np.array_equal(Z[:, M].argmax(1), np.concatenate([r.actions for r in runs]))
    assert changed.sum() >= len(runs)              # every episode starts with a change
    Z_off, _, off = rollout_steps(lambda: teacher_action, starts, only_off=True)
    assert off["kept"] == 0 and len(Z_off) == 0


def test_a_forward_only_policy_is_relabelled_where_the_teacher_differs():
    starts = loop_start_poses_all(1, 3)
    Z, _, info = rollout_steps(_forward, starts)
    runs = [run_episode(w, p, _forward()) for w in WORDS for p in starts[w]]
    poses = np.concatenate([r.poses[:-1] for r in runs])
    words = np.concatenate([[w] * r.steps for w, r in zip(WORDS, runs)])
    label = np.array([teacher_action(w, q) for w, q in zip(words, poses)])
    assert np.array_equal(Z, encode(poses, label, list(words)))
    assert info["collisions_per_episode"] == np.mean([r.collisions for r in runs])
    Z_off, _, off = rollout_steps(_forward, starts, only_off=True)
    assert off["kept"] == int((label != 0).sum()) > 0
    assert np.array_equal(Z_off, Z[label != 0])


def test_splice_keeps_the_length_and_the_order_of_both_streams():
    Zt = np.arange(1000, dtype=np.float32)[:, None] * np.ones((1, 180), np.float32)
    Ct = np.zeros(1000, bool)
    Zd = -1.0 - np.arange(7, dtype=np.float32)[:, None] * np.ones((1, 180), np.float32)
    Cd = np.ones(7, bool)
    Z, C, spliced = splice(Zt, Ct, Zd, Cd, n=400, share=0.1, pieces=5)
    assert Z.shape == (400, 180) and C.shape == (400,) and spliced == 40
    teacher, student = Z[Z[:, 0] >= 0, 0], Z[Z[:, 0] < 0, 0]
    assert np.array_equal(teacher, np.arange(360))            # the first 360, in order
    assert np.array_equal(student, np.resize(-1.0 - np.arange(7), 40))   # repeated in order
    assert C.sum() == 40
    assert Z[0, 0] == 0 and Z[-1, 0] < 0                       # teacher piece first
    Z0, _, none = splice(Zt, Ct, Zd[:0], Cd[:0], n=400, share=0.1)
    assert none == 0
    assert np.array_equal(Z0[:, 0], np.arange(400))            # nothing to add: the teacher's


def test_contact_units_count_the_winners_and_the_teacher_steps_they_win():
    from probe_dagger import contact_units

    from mirrorbot_student.codes import language_code, vision_code_world
    from mirrorbot_student.models import L, V, SingleLayerStudent, encode_demos
    from mirrorbot_student.training import training_data
    model = SingleLayerStudent(config="paper", seed=3, total_steps=4000, grid_shape=(4, 8))
    d = training_data("single", 4000, 3)
    model.fit(d)
    poses = np.asarray(d["pose"])[np.asarray(d["word"]).astype(str) == "pick"][:60]
    rows = contact_units(model, poses, stream_steps=3000, top=3)
    lang = np.tile(np.asarray(language_code("pick"), np.float32), (len(poses), 1))
    winners = model.hidden_activation(vision=np.asarray(vision_code_world(poses), np.float32),
                                      language=lang).argmax(1)
    counts = np.bincount(winners, minlength=32)
    assert [r["contacts"] for r in rows] == sorted(counts[counts > 0], reverse=True)[:3]
    stream = training_data("single", 3000, 3)               # the first steps of its stream
    Z, _ = encode_demos(stream, 3000)
    Z = Z[np.asarray(stream["word"]).astype(str)[:3000] == "pick"]
    won = model.hidden_activation(vision=Z[:, V], motor=Z[:, M], language=Z[:, L])
    for r in rows:
        assert counts[r["unit"]] == r["contacts"]
        assert r["teacher_pick_steps_won"] == int((won.argmax(1) == r["unit"]).sum())
        assert sum(r["their_actions"]) == r["teacher_pick_steps_won"]
