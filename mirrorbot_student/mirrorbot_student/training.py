# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Offline training: the demonstration stream of one student, learned by the online learner.

The stream is the teacher's loop (``sequencer.demonstrations``) with a data seed derived
from the training seed (``DATA_SEED_OFFSET + seed``), so every training seed sees its own
demonstrations and no evaluation seed (small integers) ever repeats them; or a recorded
bag (read by the ROS side's bag reader, passed in as ``load_bag``).

Every model except 'hm-pick' learns through :class:`~mirrorbot_student.online.StreamLearner`,
the learner of the live student node: same steps, same blocks, same weights.  When the
stream is shorter than the model's training length it is read again from its start: the
hierarchical model's SOM phase (after its ``total_steps`` HM steps) passes over the HM
phase's steps once more, as the paper trains the SOM on the trained HM area's codes.
"""
from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

from .models import encode_demos, make_model
from .online import StreamLearner

#: Training data seed = DATA_SEED_OFFSET + training seed (evaluation uses small seeds).
DATA_SEED_OFFSET = 100_000


def training_data(model_name, steps, seed, bag=None, recovery=0.0, epochs=1, load_bag=None,
                  vocabulary=None, recovery_run=1.0):
    """Demonstration dict for one student.

    For 'hm-pick' only the 'pick' steps are wanted, so the loop is run until ``steps``
    of them exist. A bag is passed over ``epochs`` times (the recorded steps repeated in
    order), so a short recording can still give the paper's ~500k training steps.
    ``load_bag(dir) -> demos`` reads a bag: bag I/O is on the ROS side of the boundary
    (``mirrorbot_ros.bagio.load_demonstrations``), which passes it in.
    ``vocabulary`` (a :class:`~mirrorbot_student.vocabulary.Vocabulary`) names the behaviours
    of the loop (``None``: by themselves, as always). ``recovery_run`` is the mean length of
    each recovery perturbation (the model's hyperparameter of that name).
    """
    if bag is not None:
        if load_bag is None:
            raise ValueError("--bag needs the bag reader of mirrorbot_ros: run it as "
                             "'mirrorbot train --bag DIR ...'")
        demos = load_bag(bag)
        if epochs > 1:
            demos = {k: np.concatenate([np.asarray(v)] * int(epochs)) for k, v in demos.items()}
        return demos
    from mirrorbot_teacher.sequencer import demonstrations
    kwargs = {}
    if recovery:
        # recovery demonstrations: the loop injects random actions with this probability per
        # step and the teacher demonstrates the way back (the injected steps are not shown)
        kwargs["perturb"] = float(recovery)
        if float(recovery_run) != 1.0:
            # runs of one injected action: the teacher also shows the way back from far off
            # its path, walls included
            kwargs["perturb_run"] = float(recovery_run)
    if model_name == "hm-pick":
        kwargs["words"] = ("pick",)        # the HM area alone self-imitates 'pick' only
    if vocabulary is not None:
        kwargs["vocabulary"] = vocabulary
    data_seed = DATA_SEED_OFFSET + int(seed)
    try:
        return demonstrations(int(steps), seed=data_seed, **kwargs)
    except TypeError as exc:
        raise ValueError(f"the teacher's sequencer does not accept {sorted(kwargs)}: "
                         f"{exc}") from None


def learn_stream(model, Z, changed, progress=None, block=None, injected_before=None):
    """Learn the encoded stream with the online learner, reading it again while it is short.

    ``injected_before``: per step, the teacher's injected perturbations before it (a bag).
    """
    kw = {} if block is None else {"block": int(block)}
    learner = StreamLearner(model, **kw)
    while not learner.complete:
        before = learner.learned + learner.pending
        learner.add_encoded(Z, changed, progress, injected_before)
        if learner.learned + learner.pending == before:
            break  # an empty stream
    learner.flush()
    return learner


def _no_recovery_from_bag(model, config):
    """A bag holds the demonstrations it recorded: the trainer adds no perturbed states.

    The weight file must not claim it did. (The recorded teacher's own injected
    perturbations, its ``recovery`` parameter, are skipped and counted in
    ``training_["teacher_injected_steps"]``.)
    """
    if model.params.get("recovery", 0.0):
        print(f"mirrorbot train: --bag: recovery={model.params['recovery']} of the {config} "
              "config does not apply (the bag's demonstrations are used as recorded, the "
              "teacher's injected steps skipped); saved as recovery=0", file=sys.stderr)
        model.params["recovery"] = 0.0
        model.params["recovery_run"] = 1.0


def _progress_bar(work, desc):
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=work, unit="step", unit_scale=True, file=sys.stderr, desc=desc,
                dynamic_ncols=True)


def fit_model(model, demos, steps, bag, progress=True, block=None):
    """Train ``model`` on ``demos``; returns the number of stream steps of its HM/single phase."""
    if model.MODEL == "hm-pick":
        w = np.asarray(demos.get("behaviour", demos["word"])).astype(str)
        n_total = min(int(steps), int((w == "pick").sum()))
    else:
        n_total = min(int(steps), len(demos["pose"]))
    if bag is not None and n_total < int(steps):
        model.total_steps = n_total   # a bag holds what it holds: the schedule follows the data
    bar = _progress_bar(model.n_training_steps, f"{model.MODEL}/{model.config} seed "
                        f"{model.seed}") if progress else None
    if model.MODEL == "hm-pick":
        # the HM area alone learns 'pick' steps only (offline only; see docs/ros.md)
        model.fit(demos, n_steps=n_total, progress=bar.update if bar else None)
    else:
        # the stream as far as the model learns (a recording of a live run holds the SOM
        # phase's steps after the HM phase's); read again from its start if it is shorter
        Z, changed = encode_demos(demos, min(len(demos["pose"]), model.n_training_steps))
        done = {"n": 0}

        def tick(learned):
            if bar is not None:
                bar.update(learned - done["n"])
            done["n"] = learned
        injected = demos.get("injected_before")
        learn_stream(model, Z, changed, tick, block,
                     None if injected is None else np.asarray(injected)[:len(Z)])
    if bar:
        bar.close()
    return n_total


def _write_json(obj, path):
    with open(path + ".tmp", "w") as f:
        json.dump(obj, f, indent=1)
    os.replace(path + ".tmp", path)


def train_one(model_name, config, steps, seed, out, bag=None, overrides=None, backend="auto",
              progress=True, evaluate_episodes=0, eval_seed=None, epochs=1, load_bag=None,
              block=None, vocabulary=None):
    """Train one student and save it; returns a summary dict.

    ``vocabulary``: the words naming the behaviours (see :mod:`mirrorbot_student.vocabulary`;
    ``None``: today's).
    """
    model = make_model(model_name, config=config, seed=seed, total_steps=int(steps),
                       backend=backend, **dict(overrides or {}))
    t0 = time.time()
    if bag is not None:
        _no_recovery_from_bag(model, config)
    if vocabulary is not None and bag is not None:
        raise ValueError("--vocabulary goes with the teacher loop: a bag holds the words it "
                         "recorded")
    demos = training_data(model_name, steps, seed, bag, model.params.get("recovery", 0.0), epochs,
                          load_bag, vocabulary=vocabulary,
                          recovery_run=model.params.get("recovery_run", 1.0))
    t1 = time.time()
    if vocabulary is not None and not vocabulary.is_default:
        # the words it learns, so a student node loading the weights knows them (and the
        # hierarchical model's map choice practises them), recorded before learning as the
        # student node does
        model.training_ = dict(getattr(model, "training_", {}), vocabulary=vocabulary.to_dict())
    n_total = fit_model(model, demos, steps, bag, progress, block)
    t2 = time.time()
    model.save(out)
    work = int(getattr(model, "n_steps_seen_", n_total))
    summary = {"out": os.fspath(out), "model": model_name, "config": config, "seed": seed,
               "steps": n_total, "data_seconds": round(t1 - t0, 1),
               "train_seconds": round(t2 - t1, 1), "steps_per_s": round(work / max(t2 - t1, 1e-9))}
    if vocabulary is not None:
        summary["vocabulary"] = vocabulary.to_dict()
    if evaluate_episodes:
        from .evaluate import evaluate
        kw = {} if vocabulary is None else {"vocabulary": vocabulary}
        r = evaluate(model, episodes=evaluate_episodes,
                     seed=eval_seed if eval_seed is not None else 1, **kw)
        jpath = os.path.splitext(os.fspath(out))[0] + ".json"
        _write_json(r, jpath)
        summary["evaluation"] = jpath
    return summary
