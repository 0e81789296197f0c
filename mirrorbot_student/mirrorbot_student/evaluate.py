# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot evaluate``: the honest numbers behind the paper's pictures.

One JSON object with

* ``recognition``: per-step and per-episode word recognition from vision + motor
  (language omitted), the 3 x 3 confusion matrix (rows = true word), and the
  ceiling -- the best per-step accuracy a classifier can reach on the same input,
  estimated by k-nearest neighbours on >= 100k teacher steps;
* ``performance``: closed-loop success of the student performing each word from the
  start states the teacher meets in its loop, judged by the teacher's own criteria
  (``behaviours.run_episode``), the teacher's rate on the same states, and the
  per-state action agreement with the teacher; per word also the success without any
  collision and the student's steps against the teacher's (``steps_ratio``);
* ``performance_network_only``: the same block with the controller memories
  (``no_turn_reversal``, ``cycle_escape``) off -- the network alone, the headline figure;
* ``mirror``: overlap of hidden activations while observing and while performing
  from the same states (docs/models.md defines it), next to a mismatched baseline.

All test data are drawn from ``--seed``, so each seed is a fresh, unseen test.

With a ``vocabulary`` (``--vocabulary``, :mod:`mirrorbot_student.vocabulary`) the test stream
says the vocabulary's words, recognition decodes to the nearest of *its* words and counts a
step right when the word chosen names the true behaviour (rows and columns of the confusion
matrices stay the behaviours), and every word is performed and judged by its behaviour's
criteria (``performance`` is then keyed by word, each entry naming its ``behaviour``).
"""
from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import sys
import time

import numpy as np

from mirrorbot_sim.constraints import check_output, seed_arg

from .models import (LANGUAGE_SIZE, MEMORY_OPTIONS, MOTOR_SIZE, RULES, VISION_SIZE, WORDS,
                     encode_demos, load_model, V, M)
from .practice import start_pose_seed, student_policy  # noqa: F401  (the probes import them here)

#: Training steps of the k-NN ceiling classifier (>= 100k as required).
CEILING_TRAIN_STEPS = 120_000
#: Seed offset of the ceiling's training stream (never the evaluation stream).
CEILING_SEED = 987_654
#: Neighbour counts tried for the ceiling (the best one is reported).
CEILING_K = (1, 5, 15, 45)


def _cache_dir():
    d = os.environ.get(
        "MIRRORBOT_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "mirrorbot")
    )
    os.makedirs(d, exist_ok=True)
    return d


def eval_stream(episodes, seed, vocabulary=None):
    """Teacher loop demonstration steps holding ``episodes`` episodes of each word.

    Returns
    -------
    demos : dict of arrays (as ``sequencer.demonstrations``), cut at an episode boundary.
    """
    from mirrorbot_teacher.sequencer import demonstrations
    n = int(episodes) * len(WORDS) * 40 + 200
    while True:
        d = demonstrations(n, seed=seed, **({} if vocabulary is None else
                                            {"vocabulary": vocabulary}))
        ep = np.asarray(d["episode"])
        words = np.asarray(d.get("behaviour", d["word"])).astype(str)
        # per word, the episode ids in order; stop after the N-th full episode of each
        starts = np.r_[0, np.nonzero(np.diff(ep))[0] + 1]
        ep_words = words[starts]
        counts = {w: np.cumsum(ep_words == w) for w in WORDS}
        done = np.all([counts[w] >= episodes for w in WORDS], axis=0)
        # the stream is complete after index i's episode if done[i] and that episode ended
        idx = np.nonzero(done)[0]
        if len(idx) and idx[0] + 1 < len(starts):
            end = starts[idx[0] + 1]
            return {k: np.asarray(v)[:end] for k, v in d.items()}
        n *= 2


def _episode_ids(demos):
    ep = np.asarray(demos["episode"])
    _, inv = np.unique(ep, return_inverse=True)
    return inv


# --------------------------------------------------------------------------- ceiling
def _knn_votes(train_x, train_y, test_x, ks, block=2048):
    """k-NN votes for several k at once (float32 BLAS distance blocks).

    Returns
    -------
    dict k -> predicted labels (n_test,)
    """
    kmax = max(ks)
    tx = train_x.astype(np.float32)
    tn = (tx ** 2).sum(axis=1)
    preds = {k: np.empty(len(test_x), np.int64) for k in ks}
    nclass = int(train_y.max()) + 1
    for s in range(0, len(test_x), block):
        q = test_x[s:s + block].astype(np.float32)
        d = tn[None, :] - 2.0 * q @ tx.T
        nn = np.argpartition(d, kmax - 1, axis=1)[:, :kmax]
        # order the kmax neighbours by distance so every k uses its true nearest ones
        order = np.argsort(np.take_along_axis(d, nn, axis=1), axis=1)
        nn = np.take_along_axis(nn, order, axis=1)
        lab = train_y[nn]
        for k in ks:
            votes = np.zeros((len(q), nclass), np.int64)
            for c in range(nclass):
                votes[:, c] = (lab[:, :k] == c).sum(axis=1)
            preds[k][s:s + block] = np.argmax(votes, axis=1)
    return preds


def ceiling(test_Z, test_y, test_key, n_train=CEILING_TRAIN_STEPS):
    """Best per-step recognition accuracy from vision + motor, by k-NN on teacher steps.

    The k-NN is run within each motor action (the one-hot motor code puts other actions
    at distance sqrt(2), never nearer than a same-action neighbour for the k used).

    Returns
    -------
    dict with ``step_accuracy`` (best over k), ``by_k``, ``n_train``, ``lookup_accuracy``
    (majority word per coded state (x, y, phi bins + action) -- the Bayes rule at the
    resolution the teacher acts on).
    """
    key = hashlib.sha256(test_Z[:, :100].tobytes() + test_y.tobytes()).hexdigest()[:16]
    path = os.path.join(_cache_dir(), f"ceiling_{n_train}_{CEILING_SEED}_{key}.json")
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    from mirrorbot_teacher.sequencer import demonstrations
    tr = demonstrations(n_train, seed=CEILING_SEED)
    trZ, _ = encode_demos(tr)
    tr_y = np.array([WORDS.index(str(w)) for w in tr["word"]])
    tr_act = np.asarray(tr["action"]).astype(int)
    te_act = np.argmax(test_Z[:, M], axis=1)
    by_k = {}
    correct = {k: 0 for k in CEILING_K}
    for a in range(MOTOR_SIZE):
        te = np.nonzero(te_act == a)[0]
        trn = np.nonzero(tr_act == a)[0]
        if len(te) == 0:
            continue
        if len(trn) < max(CEILING_K):
            continue
        p = _knn_votes(trZ[trn, :VISION_SIZE], tr_y[trn], test_Z[te, :VISION_SIZE], CEILING_K)
        for k in CEILING_K:
            correct[k] += int((p[k] == test_y[te]).sum())
    for k in CEILING_K:
        by_k[str(k)] = correct[k] / len(test_y)
    # coded-state lookup
    tr_key = _coded_keys(tr["pose"], tr_act)
    table = {}
    for kk, y in zip(tr_key, tr_y):
        table.setdefault(kk, np.zeros(3, int))[y] += 1
    hits = [
        int(np.argmax(table[kk]) == y) if kk in table else 0 for kk, y in zip(test_key, test_y)
    ]
    out = {"step_accuracy": max(by_k.values()), "by_k": by_k, "n_train": n_train,
           "lookup_accuracy": float(np.mean(hits))}
    tmp = path + f".tmp{os.getpid()}"
    with open(tmp, "w") as f:
        json.dump(out, f)
    os.replace(tmp, path)
    return out


def _coded_keys(poses, actions):
    from mirrorbot_sim.frame import perceived_bins, world_to_perceived
    p = np.asarray(poses, dtype=float)
    ix, iy, ip = perceived_bins(*world_to_perceived(p[:, 0], p[:, 1], p[:, 2]))
    return list(zip(np.asarray(ix).tolist(), np.asarray(iy).tolist(), np.asarray(ip).tolist(),
                    np.asarray(actions).astype(int).tolist()))


# --------------------------------------------------------------------------- parts
def _decode_rows(acts, vocabulary=None):
    """Behaviour index of the nearest word (of the vocabulary's words when given)."""
    from .codes import decode_word
    cands = WORDS if vocabulary is None else vocabulary.all_words
    words, _ = decode_word(np.atleast_2d(np.asarray(acts, np.float64)), cands)
    if vocabulary is not None:
        words = vocabulary.behaviours_of(np.atleast_1d(words))
    return np.array([WORDS.index(str(w)) for w in np.atleast_1d(words)])


def evaluate_recognition(model, Z, y, episode, vocabulary=None):
    """Step and episode recognition (language omitted).

    Returns
    -------
    dict (step_accuracy, episode_accuracy, confusion, prefix accuracy by episode fraction)
    """
    acts = model.recognise(Z[:, V], Z[:, M])
    pred = _decode_rows(acts, vocabulary)
    conf = np.zeros((3, 3), int)
    np.add.at(conf, (y, pred), 1)
    # per episode: language activation summed over the steps seen so far
    n_ep = int(episode.max()) + 1
    summed = np.zeros((n_ep, LANGUAGE_SIZE))
    np.add.at(summed, episode, acts)
    summed /= np.bincount(episode, minlength=n_ep)[:, None]  # mean evidence, same scale as a step
    ep_true = np.zeros(n_ep, int)
    ep_true[episode] = y
    ep_pred = _decode_rows(summed, vocabulary)
    # the running answer after each step (how soon the episode is recognised)
    running = np.zeros_like(acts, dtype=np.float64)
    for e in range(n_ep):
        idx = np.nonzero(episode == e)[0]
        running[idx] = np.cumsum(acts[idx], axis=0) / np.arange(1, len(idx) + 1)[:, None]
    run_pred = _decode_rows(running, vocabulary)
    ep_conf = np.zeros((3, 3), int)
    np.add.at(ep_conf, (ep_true, ep_pred), 1)
    return {"step_accuracy": float((pred == y).mean()),
            "episode_accuracy": float((ep_pred == ep_true).mean()),
            "running_step_accuracy": float((run_pred == y).mean()),
            "confusion": conf.tolist(), "episode_confusion": ep_conf.tolist(),
            "words": list(WORDS), "n_steps": int(len(y)), "n_episodes": n_ep}


def evaluate_performance(model, demos, Z, episodes, seed, words=WORDS, bar=None,
                         vocabulary=None):
    """Closed-loop success per word and the per-state action agreement with the teacher.

    Student and teacher are run on the same start states; the agreement is measured on the
    teacher's own trajectory. ``bar`` (a tqdm bar or None) advances by one per student
    episode.  With a ``vocabulary`` each of a behaviour's words is performed from that
    behaviour's start states and judged by its criteria.
    """
    from mirrorbot_teacher.behaviours import run_episode, teacher_action
    from mirrorbot_teacher.teacher_eval import loop_start_poses
    from .codes import language_code
    out = {}
    said = WORDS if vocabulary is None else vocabulary.all_words
    lcode = {w: np.asarray(language_code(w), np.float32) for w in said}

    for i, w, spoken in _performed(words, vocabulary):
        starts = loop_start_poses(w, episodes, start_pose_seed(i, seed))
        s_res = []
        for j, p in enumerate(starts):
            # one read-out stream per episode: the same episode draws the same, whatever ran
            s_res.append(run_episode(w, p, student_policy(model, spoken, (seed, i, j))))
            if bar is not None:
                bar.update(1)
        t_res = [run_episode(w, p, teacher_action) for p in starts]
        out[spoken or w] = {
            "success_rate": float(np.mean([r.success for r in s_res])),
            "teacher_success_rate": float(np.mean([r.success for r in t_res])),
            "mean_steps": float(np.mean([r.steps for r in s_res])),
            "teacher_mean_steps": float(np.mean([r.steps for r in t_res])),
            "collisions_per_episode": float(np.mean([r.collisions for r in s_res])),
            "n_episodes": len(starts),
            **_episode_quality(s_res, t_res),
        }
        if spoken is not None:
            out[spoken]["behaviour"] = w
    word = np.asarray(demos["word"]).astype(str)
    keep = np.isin(np.asarray(demos.get("behaviour", word)).astype(str), list(words))
    lang = (
        np.stack([lcode[w] for w in word[keep]]) if keep.any() else np.zeros((0, 80), np.float32)
    )
    motor = model.perform(Z[keep][:, V], lang)
    agree = np.argmax(motor, axis=1) == np.asarray(demos["action"])[keep].astype(int)
    out["action_agreement"] = float(agree.mean())
    by = words if vocabulary is None else [w for w in said if (word[keep] == w).any()]
    out["action_agreement_by_word"] = {w: float(agree[word[keep] == w].mean()) for w in by}
    return out


def _performed(words, vocabulary):
    """(behaviour index, behaviour, word said or None) for each performance test."""
    for i, w in enumerate(words):
        if vocabulary is None:
            yield i, w, None
        else:
            for spoken in vocabulary.words[w]:
                yield i, w, spoken


def _episode_quality(s_res, t_res):
    """Success without any collision, and the student's steps against the teacher's.

    Steps are compared from the same starts: over all episodes (mean over mean) and paired
    over the episodes both completed (mean of the per-episode ratios; None when there are none).
    """
    paired = [s.steps / t.steps for s, t in zip(s_res, t_res)
              if s.success and t.success and t.steps > 0]
    t_mean = float(np.mean([r.steps for r in t_res]))
    clean = float(np.mean([r.success and r.collisions == 0 for r in s_res]))
    return {"success_without_collision_rate": clean,
            "steps_ratio": float(np.mean([r.steps for r in s_res]) / t_mean) if t_mean > 0
            else None,
            "steps_ratio_successful": float(np.mean(paired)) if paired else None}


def memory_options_on(model):
    """The controller memories (:data:`MEMORY_OPTIONS`) this model has switched on."""
    return [k for k in MEMORY_OPTIONS if model.params.get(k)]


@contextlib.contextmanager
def network_only(model):
    """Within the block, ``model`` acts without its controller memories.

    The read-out (``motor_readout``) is the network's and stays as it is.
    """
    on = memory_options_on(model)
    try:
        for k in on:
            model.params[k] = False
        yield model
    finally:
        for k in on:
            model.params[k] = True


def evaluate_performance_network_only(model, demos, Z, episodes, seed, words=WORDS, bar=None,
                                      with_memory=None, vocabulary=None):
    """:func:`evaluate_performance` with the controller memories off: what the network alone does.

    The action is the network's read-out at every step (the strongest motor unit, or one
    drawn in proportion with ``motor_readout="sample"``).  ``with_memory``, the figures with
    the model's own options, is returned as is when the model has no memory option on.
    """
    if not memory_options_on(model) and with_memory is not None:
        return json.loads(json.dumps(with_memory))          # the same controller: a copy
    with network_only(model):
        return evaluate_performance(model, demos, Z, episodes, seed, words=words, bar=bar,
                                    vocabulary=vocabulary)


def evaluate_mirror(model, Z, word, seed):
    """Mirror overlap: hidden activation while observing vs while performing, and a baseline.

    The overlap is the mean cosine similarity between the hidden activation while observing
    (vision + the teacher's motor, language omitted) and while performing (vision + word,
    motor omitted) in the same states; baseline: the same with the states shuffled.
    """
    from .codes import language_code
    lang = np.stack([np.asarray(language_code(w), np.float32) for w in word])
    obs = np.asarray(model.hidden_activation(vision=Z[:, V], motor=Z[:, M]), np.float64)
    perf = np.asarray(model.hidden_activation(vision=Z[:, V], language=lang), np.float64)

    def cos(a, b):
        na = np.linalg.norm(a, axis=1)
        nb = np.linalg.norm(b, axis=1)
        return float(np.mean((a * b).sum(axis=1) / np.maximum(na * nb, 1e-12)))

    perm = np.random.default_rng(seed).permutation(len(Z))
    return {"overlap": cos(obs, perf), "mismatched_baseline": cos(obs, perf[perm]),
            "definition": "mean cosine(hidden | vision+motor, hidden | vision+word) over the "
                          "same teacher states; baseline: states shuffled"}


def _progress_bar(total, enabled):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="episode", file=sys.stderr, desc="evaluate", dynamic_ncols=True)


def evaluate(model, episodes=100, seed=1, with_ceiling=True, progress=False, vocabulary=None):
    """All figures as one dict (see module docstring).

    ``progress`` shows a bar on stderr; ``vocabulary``: the words naming the behaviours
    (``None``: go, pick, lift).
    """
    t0 = time.time()
    demos = eval_stream(episodes, seed, vocabulary)
    Z, _ = encode_demos(demos)
    y = np.array([WORDS.index(str(w)) for w in demos.get("behaviour", demos["word"])])
    episode = _episode_ids(demos)
    res = {
        "model": model.MODEL,
        "config": model.config,
        "train_seed": model.seed,
        "inference_options": {k: model.params[k] for k in INFERENCE_OPTIONS if k in model.params},
        "n_steps_trained": int(model.n_steps_seen_),
        "eval_seed": seed,
        "episodes": episodes,
    }
    # which of its SOM maps / candidate layers the model kept, by its own practice (a
    # validation seed, not this one)
    res.update(model.choices())
    if vocabulary is not None:
        res["vocabulary"] = vocabulary.to_dict()
    if model.MODEL == "hm-pick":
        keep = np.asarray(demos.get("behaviour", demos["word"])).astype(str) == "pick"
        bar = _progress_bar(episodes, progress)
        res["performance"] = evaluate_performance(model, demos, Z, episodes, seed, words=("pick",),
                                                  bar=bar, vocabulary=vocabulary)
        res["performance_network_only"] = evaluate_performance_network_only(
            model, demos, Z, episodes, seed, words=("pick",), with_memory=res["performance"],
            vocabulary=vocabulary)
        hm_obs = model.hidden_activation(Z[keep][:, V], Z[keep][:, M])
        hm_perf = model.hidden_activation(Z[keep][:, V])
        cs = (hm_obs * hm_perf).sum(1) / np.maximum(
            np.linalg.norm(hm_obs, axis=1) * np.linalg.norm(hm_perf, axis=1), 1e-12)
        res["mirror"] = {"overlap": float(cs.mean())}
    else:
        rec = evaluate_recognition(model, Z, y, episode, vocabulary)
        if with_ceiling:
            keys = _coded_keys(demos["pose"], demos["action"])
            c = ceiling(Z, y, keys)
            rec["ceiling_step_accuracy"] = c["step_accuracy"]
            rec["ceiling"] = c
            rec["gap_to_ceiling"] = c["step_accuracy"] - rec["step_accuracy"]
        res["recognition"] = rec
        n_said = len(WORDS) if vocabulary is None else len(vocabulary.all_words)
        bar = _progress_bar(episodes * n_said, progress)
        res["performance"] = evaluate_performance(model, demos, Z, episodes, seed, bar=bar,
                                                  vocabulary=vocabulary)
        res["performance_network_only"] = evaluate_performance_network_only(
            model, demos, Z, episodes, seed, with_memory=res["performance"],
            vocabulary=vocabulary)
        res["mirror"] = evaluate_mirror(model, Z, np.asarray(demos["word"]).astype(str), seed)
    if bar is not None:
        bar.close()
    res["seconds"] = round(time.time() - t0, 2)
    return res


def _summary(r):
    parts = [f"{r['model']}/{r['config']}"]
    if "recognition" in r:
        rc = r["recognition"]
        ceil = rc.get("ceiling_step_accuracy", float("nan"))
        parts.append(f"rec step {rc['step_accuracy']:.3f} (ceiling {ceil:.3f})"
                     f" episode {rc['episode_accuracy']:.3f}")
    p = r.get("performance_network_only", r["performance"])
    said = [w for w in p if isinstance(p[w], dict) and "success_rate" in p[w]]
    parts.append("network-only success " + " ".join(
        f"{w} {p[w]['success_rate']:.2f}/{p[w]['teacher_success_rate']:.2f}" for w in said))
    q = r["performance"]
    if any(p[w]["success_rate"] != q[w]["success_rate"] for w in said if w in q):
        parts.append("with controller memory " + " ".join(
            f"{w} {q[w]['success_rate']:.2f}" for w in said if w in q))
    parts.append(f"agreement {p['action_agreement']:.3f}")
    parts.append(f"mirror {r['mirror']['overlap']:.3f}")
    return "; ".join(parts)


#: Options a trained model reads only when it answers (not while learning): they may be
#: changed on a loaded model (``mirrorbot evaluate --set``) for an ablation.
INFERENCE_OPTIONS = ("no_turn_reversal", "cycle_escape", "winner_rule", "som_mask_omitted",
                     "som_key", "motor_readout", "omitted_readout", "candidate_readout",
                     "som_readout")


def apply_inference_options(model, overrides):
    """Set inference-time options on a loaded model; anything else is rejected."""
    for k, v in (overrides or {}).items():
        if k not in INFERENCE_OPTIONS:
            raise ValueError(f"--set {k}: only inference-time options can change after training "
                             f"({', '.join(INFERENCE_OPTIONS)}); retrain to change {k!r}")
        if k not in model.params:
            raise ValueError(f"--set {k}: the {model.MODEL} model has no option {k!r}")
        if RULES[k].type is bool and not isinstance(v, bool):
            raise ValueError(f"--set {k}: expected true or false, got {v!r}")
        if k == "omitted_readout" and v and not model.w_td_omitted_.any():
            raise ValueError("--set omitted_readout=true: this file has no read-out from the "
                             "motor-omitted code (trained before it existed); retrain it")
        try:
            model.set_params(**{k: v})          # checked against models.RULES
        except ValueError as exc:
            raise ValueError(f"--set {exc}") from None
    return model


def main(argv=None):
    ap = argparse.ArgumentParser(prog="mirrorbot evaluate", description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", required=True, help="a .npz written by 'mirrorbot train'")
    ap.add_argument(
        "--episodes", type=int, default=100, help="test episodes per word (default 100)"
    )
    ap.add_argument("--seed", type=seed_arg, default=1,
                    help="seed of the test stream and start states")
    ap.add_argument("--json", action="store_true", help="print the full JSON object")
    ap.add_argument("--no-ceiling", action="store_true", help="skip the k-NN ceiling")
    ap.add_argument("--out", help="also write the JSON to this file")
    ap.add_argument("--vocabulary", metavar="SPEC|FILE.yaml",
                    help="the words naming the behaviours (as mirrorbot train --vocabulary)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override an inference-time option of the loaded model (JSON value), "
                         f"one of {', '.join(INFERENCE_OPTIONS)}; e.g. --set cycle_escape=false")
    args = ap.parse_args(argv)
    if args.episodes <= 0:
        ap.error(f"--episodes must be positive, got {args.episodes}")
    from .cliargs import parse_overrides
    try:
        overrides = parse_overrides(args.set)
        if args.out:
            check_output(args.out)      # before the evaluation, which it would lose
    except ValueError as exc:
        ap.error(str(exc))
    try:
        model = load_model(args.weights)
        apply_inference_options(model, overrides)
        from .vocabulary import Vocabulary
        vocabulary = Vocabulary.parse(args.vocabulary) if args.vocabulary else None
    except (ValueError, FileNotFoundError) as exc:
        print(f"mirrorbot evaluate: {exc}", file=sys.stderr)
        return 2
    r = evaluate(model, episodes=args.episodes, seed=args.seed, with_ceiling=not args.no_ceiling,
                 progress=not args.no_progress, vocabulary=vocabulary)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(r, f, indent=1)
    if args.json:
        print(json.dumps(r, indent=1))
        print(_summary(r).splitlines()[0], file=sys.stderr)
    else:
        print(_summary(r))
    return 0
