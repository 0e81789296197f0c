# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The student's practice: closed-loop episodes in the arena, judged by the teacher's criteria.

Shared by the evaluation (``mirrorbot evaluate``'s performance blocks) and by the learner
itself: the hierarchical model with ``som_maps`` > 1 keeps the SOM map it performs best
with in these episodes (:meth:`~mirrorbot_student.models.HierarchicalStudent`), the single
layer with ``candidates`` > 1 the layer, so the choices and the figures run the same
episodes from the same start states.

A model is used through ``new_memory`` and ``act`` only, so this module imports the arena
and the teacher's behaviours but not :mod:`mirrorbot_student.models` (no import cycle).
No ROS.
"""
from __future__ import annotations

import numpy as np

from mirrorbot_sim.arena import Arena, validate_action
from mirrorbot_teacher.behaviours import EpisodeTracker
from mirrorbot_teacher.teacher_eval import loop_start_poses

from .codes import WORDS, language_code, vision_code_world

#: Validation seed = VALIDATION_SEED_OFFSET + training seed: the start states of the learner's
#: own practice (``som_maps``, ``candidates``), never an evaluation seed (small integers).
VALIDATION_SEED_OFFSET = 100_000


def student_policy(model, word=None, seed=None):
    """``policy(word, pose) -> action`` of ``model`` for ONE closed-loop episode.

    The policy perceives the world pose through the vision code and carries the model's
    :class:`~mirrorbot_student.models.ActionMemory` (make a new policy for every episode).
    ``word``: say this word whatever the behaviour asked (a synonym judged by its behaviour).
    ``seed``: of the sampled read-out (``motor_readout="sample"``), so an evaluation repeats.
    """
    memory = model.new_memory(seed)

    def policy(behaviour, pose):
        return model.act(np.asarray(vision_code_world(pose), np.float32), word or behaviour,
                         memory)
    return policy


def start_pose_seed(word_index, seed):
    """Seed of the start poses of the ``word_index``-th performed word (0 = 'go').

    The one rule of the evaluation's performance tests, of the learner's practice and of
    the probes that replay their episodes.
    """
    return int(seed) + 17 * (int(word_index) + 1)


def practice_success(model, words, episodes, seed, network_only=True, said=None):
    """Success rate per behaviour of ``model`` performing from the loop's start states.

    Behaviour ``words[i]`` is performed from ``loop_start_poses(word, episodes,
    start_pose_seed(i, seed))`` -- the states ``mirrorbot evaluate --seed`` uses -- each
    episode with its own memory and read-out stream ``(seed, i, j)``, and judged by the
    teacher's ``EpisodeTracker`` as ``behaviours.run_episode`` judges.  ``said``: the words
    naming each behaviour (``{behaviour: [words]}``, a vocabulary's ``words``); each is
    performed from the behaviour's start states and the rate is over all of them (None: the
    behaviour's own name).  The episodes of a word step together (:func:`run_together`):
    one batched ``perform`` per step instead of one per episode and step, so a validation of
    200 episodes per word takes seconds.

    Returns
    -------
    ndarray float32, shape (len(words),)
    """
    out = np.empty(len(words), np.float32)
    for i, w in enumerate(words):
        starts = loop_start_poses(w, int(episodes), start_pose_seed(i, seed))
        wins = []
        for spoken in (said or {}).get(w, [w]):
            memories = [model.new_memory((seed, i, j), network_only=network_only)
                        for j in range(len(starts))]
            wins += [t.success for t in run_together(model, w, starts, memories, spoken)]
        out[i] = np.mean(wins)
    return out


def run_together(model, word, starts, memories, spoken=None):
    """Episodes of behaviour ``word`` from each start pose, stepped together; their trackers.

    ``spoken``: the word said (a synonym, judged by ``word``'s criteria; None: ``word``).

    Every live episode's vision code (``vision_code_world``, as in :func:`student_policy`)
    goes into one ``model.perform`` call per step and its own ``memories[j]`` chooses the
    executed action, so each episode runs as ``run_episode(word, start, student_policy(...))``
    does.  (The one difference: a row of a batched product may round apart from the same
    row computed alone, which can flip a near-tie.)

    Returns
    -------
    list of behaviours.EpisodeTracker
        Finished, in the order of ``starts``.
    """
    trackers = [EpisodeTracker(word, p) for p in starts]
    arenas = [Arena() for _ in starts]
    poses = [a.reset(pose=t.start_pose) for a, t in zip(arenas, trackers)]
    language = np.asarray(language_code(spoken or word), np.float32)[None, :]
    live = [j for j, t in enumerate(trackers) if not t.done]
    while live:
        vision = np.stack([np.asarray(vision_code_world(poses[j]), np.float32) for j in live])
        motor = model.perform(vision, np.repeat(language, len(live), axis=0))
        for k, j in enumerate(live):
            action = validate_action(memories[j].choose(motor[k], vision[k]))
            poses[j], events = arenas[j].step(action)
            trackers[j].update(poses[j], events)
        live = [j for j in live if not trackers[j].done]
    return trackers


# -- the learner's choice among its draws (som_maps, candidates): one rule for both models --
def validation_seed(seed):
    """Seed of the start states of a learner's own practice (never an evaluation seed)."""
    return VALIDATION_SEED_OFFSET + int(seed or 0)


def taught_words(model):
    """The words ``model`` was taught per behaviour (its recorded vocabulary), or None."""
    return getattr(model, "training_", {}).get("vocabulary", {}).get("words")


def practise_draws(draws, episodes, seed, said=None):
    """Success per word of each draw (a model), shape (len(draws), 3), as ``practice_success``."""
    return np.stack([practice_success(m, WORDS, episodes, seed, said=said)
                     for m in draws]).astype(np.float32)


def validated(scores):
    """True once every draw has practised (-1: not yet; a success rate is >= 0)."""
    return bool((np.asarray(scores) >= 0).all())


def kept_draw(scores):
    """The draw with the highest mean practice success (the earlier one on a tie)."""
    return int(np.argmax(np.asarray(scores).mean(axis=1)))


def choice_record(scores, seed, episodes):
    """The choice as a dict, or None before it (or with one draw).

    ``{"draw": k, "validation_seed", "episodes", "words", "success": [[go, pick, lift] per
    draw]}`` (``draw``: the kept one's index in draw order).
    """
    if len(scores) < 2 or not validated(scores):
        return None
    return {"draw": kept_draw(scores), "validation_seed": validation_seed(seed),
            "episodes": int(episodes), "words": list(WORDS),
            "success": [[round(float(v), 4) for v in row] for row in scores]}
