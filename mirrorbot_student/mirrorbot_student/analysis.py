# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot analyse``: the paper's phenomena (sections 6-8, Figs. 8, 10-13) as numbers.

    mirrorbot analyse --weights FILE [--episodes N] [--seed S] [--shuffles K] [--json] [--out F]
                      [--set KEY=VALUE ...]   (an inference option, as 'mirrorbot evaluate --set')
    mirrorbot analyse --weights FILE --annotate FIGDIR  (numbers beside 'mirrorbot figures' PNGs)
    mirrorbot analyse --summarise A.json B.json ...     (mean +- spread over seeds, markdown)

Each metric turns one sentence of the paper into a number, next to a baseline in which the
structure the sentence is about is destroyed (grid positions shuffled, pairings shuffled or
the observe/perform labels exchanged; ``K`` shuffles from a seeded
``np.random.default_rng``), and a verdict:

* ``confirmed`` -- the number is beyond the baseline's 95 % range in the direction the paper
  states (and meets the extra condition named in the metric's docstring);
* ``refuted`` -- it is not;
* ``not measurable`` -- the model has no such structure to measure (a reason is given: e.g.
  the single-layer model has no HM area, 'hm-pick' has no language, a uniform HM area
  carries no pattern).

Every metric returns a dict ``{claim, definition, value, baseline, verdict, reason,
details}``; ``baseline`` is ``{mean, lo, hi, n, p, what}`` (``lo``/``hi`` the 2.5 / 97.5 %
quantiles over the shuffles, ``p`` = (1 + #shuffles at least as extreme) / (1 + n), a
one-sided p-value-like fraction) or ``None`` where no shuffle applies.

Thresholds, stated once: a unit is **active** at a step when its activation is at least half
of the largest activation on the area at that step (half maximum); a motor unit's **field** is
the set of HM units whose response to that motor unit alone is at least half its maximum (the
contours of Fig. 10a); **connected** means 8-neighbour connected on the grid.

The test data are ``evaluate.eval_stream(episodes, seed)`` (a teacher loop the student never
trained on). Mirror overlap is :func:`mirrorbot_student.evaluate.evaluate_mirror`, reused
unchanged. The module imports no ROS (NumPy only).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from mirrorbot_sim.constraints import check_output, seed_arg

from .models import (  # noqa: F401  (grid_shape_of is re-exported for the callers)
    L, M, MOTOR_SIZE, V, VISION_SIZE, WORDS, envelope_matrix, grid_shape_of, language_weights,
)

#: Verdict strings.
CONFIRMED, REFUTED, NOT_MEASURABLE = "confirmed", "refuted", "not measurable"
#: Width (grid units) of the Gaussian that smooths a word's winning mass into a region.
REGION_SIGMA = 2.0
#: The paper's share of canonical (non-mirror, motor-only) neurons in F5 (section 8).
PAPER_CANONICAL_SHARE = 1.0 / 3.0
#: |value - 1/3| allowed for the canonical share to count as the paper's "one third".
CANONICAL_TOLERANCE = 0.1
#: A pattern whose spread (max - min) is below this fraction of its maximum is "uniform".
UNIFORM_SPREAD = 1e-3
#: Fixed offsets of each metric's random stream (so a metric's shuffles do not depend on
#: which other metrics ran before it).
_RNG_OFFSET = {"word_regions": 11, "mirror": 12, "innervation": 13, "motor_field": 14,
               "canonical": 15, "word_weights": 16, "word_layers": 17}
#: Mirror-overlap shuffles are capped (each recomputes cosines over the whole stream).
MIRROR_MAX_SHUFFLES = 100


# --------------------------------------------------------------------------- helpers
def baseline_summary(samples, observed, tail):
    """Mean, 95 % range and a one-sided p-value-like fraction of shuffled statistics.

    Parameters
    ----------
    samples : array (n,) -- the statistic under ``n`` shuffles (NaNs dropped).
    observed : float -- the statistic on the real data.
    tail : {"greater", "less"} -- the direction the paper's claim predicts.

    Returns
    -------
    dict ``mean, lo, hi`` (2.5 / 97.5 % quantiles), ``n``, ``p`` = (1 + #{shuffles at least
    as extreme as observed}) / (1 + n).
    """
    s = np.asarray(samples, np.float64)
    s = s[np.isfinite(s)]
    if len(s) == 0 or not np.isfinite(observed):
        return {"mean": None, "lo": None, "hi": None, "n": int(len(s)), "p": None}
    extreme = np.sum(s >= observed) if tail == "greater" else np.sum(s <= observed)
    return {"mean": float(s.mean()), "lo": float(np.quantile(s, 0.025)),
            "hi": float(np.quantile(s, 0.975)), "n": int(len(s)),
            "p": float((1 + extreme) / (1 + len(s)))}


def beyond(value, base, tail):
    """True if ``value`` lies beyond the baseline's 95 % range in direction ``tail``."""
    if base is None or base.get("lo") is None or value is None or not np.isfinite(value):
        return False
    return value > base["hi"] if tail == "greater" else value < base["lo"]


def active_mask(acts):
    """Half-maximum activity: ``acts[t, j] >= 0.5 * max_k acts[t, k]`` (and the max > 0).

    Parameters
    ----------
    acts : array (T, K)

    Returns
    -------
    bool array (T, K)
    """
    a = np.asarray(acts, np.float64)
    mx = a.max(axis=1, keepdims=True)
    return (a >= 0.5 * mx) & (mx > 0)


def is_uniform(acts):
    """True if every row of ``acts`` (T, K) is flat: spread < UNIFORM_SPREAD x its maximum."""
    a = np.asarray(acts, np.float64)
    if a.ndim == 1:
        a = a[None]
    spread = np.ptp(a, axis=1) / np.maximum(np.abs(a).max(axis=1), 1e-30)
    return bool(np.all(spread < UNIFORM_SPREAD))


def components(mask, shape):
    """Labels of the 8-connected components of a boolean grid mask.

    Parameters
    ----------
    mask : bool array (K,) or (rows, cols), K = rows * cols (row-major)
    shape : (rows, cols)

    Returns
    -------
    labels : int array (K,) -- 0 outside the mask, 1..n for the components
    n : int
    """
    rows, cols = shape
    m = np.asarray(mask, bool).reshape(rows, cols)
    lab = np.zeros((rows, cols), np.int64)
    n = 0
    for r0, c0 in zip(*np.nonzero(m)):
        if lab[r0, c0]:
            continue
        n += 1
        lab[r0, c0] = n
        stack = [(r0, c0)]
        while stack:
            r, c = stack.pop()
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if 0 <= rr < rows and 0 <= cc < cols and m[rr, cc] and not lab[rr, cc]:
                        lab[rr, cc] = n
                        stack.append((rr, cc))
    return lab.reshape(-1), n


def neighbour_mean(x, shape):
    """Mean of ``x`` over each unit's 8 grid neighbours (the unit itself excluded).

    Parameters
    ----------
    x : array (K,) ; shape : (rows, cols)

    Returns
    -------
    array (K,) -- edge and corner units average over the neighbours they have.
    """
    rows, cols = shape
    g = np.pad(np.asarray(x, np.float64).reshape(rows, cols), 1)
    ones = np.pad(np.ones((rows, cols)), 1)
    s = np.zeros((rows, cols))
    n = np.zeros((rows, cols))
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            s += g[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols]
            n += ones[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols]
    return (s / n).reshape(-1)


def _corr(a, b):
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    if a.std() < 1e-12 or b.std() < 1e-12:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def _result(claim, definition, value, baseline, verdict, reason, **details):
    return {"claim": claim, "definition": definition,
            "value": None if value is None or not np.isfinite(value) else float(value),
            "baseline": baseline, "verdict": verdict, "reason": reason, "details": details}


def _not_measurable(claim, definition, reason, **details):
    return _result(claim, definition, None, None, NOT_MEASURABLE, reason, **details)


def stream_data(episodes, seed):
    """The evaluation stream: ``Z (T, 180) float32, words (T,) str, actions (T,) int``."""
    from .evaluate import eval_stream
    from .models import encode_demos
    d = eval_stream(episodes, seed)
    Z, _ = encode_demos(d)
    return Z, np.asarray(d["word"]).astype(str), np.asarray(d["action"]).astype(int)


# --------------------------------------------------------------------------- word regions
def hot_spots(smoothed, mass, shape):
    """A word's hot spots: the components of its smoothed mass's half-maximum region.

    Parameters
    ----------
    smoothed : array (K,) -- S_w, the word's winning mass smoothed (:func:`region_statistics`).
    mass : array (K,) -- m_w, the unsmoothed mass (sums to 1).
    shape : (rows, cols), rows * cols = K.

    Returns
    -------
    labels : int array (K,) -- 0 outside R_w = {k: S_w(k) >= max S_w / 2}, else the rank of
        the unit's 8-connected component of R_w by the mass it holds (1 = C_w, the most).
    regions : list of [mass share, area share] -- per component, in rank order.
    """
    lab, n = components(smoothed >= 0.5 * smoothed.max(), shape)
    sums = np.bincount(lab, weights=mass, minlength=n + 1)[1:]
    areas = np.bincount(lab, minlength=n + 1)[1:] / lab.size
    order = np.argsort(-sums, kind="stable")            # ties: the first found, as argmax
    rank = np.zeros(n + 1, np.int64)
    rank[order + 1] = np.arange(1, n + 1)
    return rank[lab], [[float(sums[c]), float(areas[c])] for c in order]


def region_statistics(mass, shape, sigma=REGION_SIGMA):
    """Topography of word regions from the words' winning mass on a grid.

    Parameters
    ----------
    mass : array (W, K) -- row w: how often each unit wins for word w, normalised to sum 1.
    shape : (rows, cols), rows * cols = K.
    sigma : float -- width (grid units) of the Gaussian smoothing, no wrap-around.

    Returns
    -------
    index : float
        Topography index, mean over words of m_w(C_w) - |C_w| / K: S_w = G_sigma m_w (the
        smoothed mass), R_w = {k: S_w(k) >= max S_w / 2} (half maximum), C_w = the
        8-connected component of R_w holding the most of m_w; the index is the share of the
        word's wins inside that one contiguous region minus the region's share of the area
        (what wins spread evenly would put there). 0 = no concentration, -> 1 = all of a
        word's wins in one small patch (a word owning a third of the area: at most 2/3).
    overlap : float
        Mean over word pairs of the histogram intersection sum_k min(S~_w(k), S~_v(k)) of the
        smoothed, renormalised maps (0 = disjoint regions, 1 = the same region).
    per_word : list of dict -- each word's ``index``, ``mass_share`` m_w(C_w),
        ``area_share`` |C_w| / K, and ``regions``: every component of R_w as
        ``[mass share, area share]``, most mass first (:func:`hot_spots`; a word whose wins
        pile up in two places of its own block has two, and the index counts only the first).
    """
    m = np.asarray(mass, np.float64)
    G = envelope_matrix(shape, sigma, 0.0).astype(np.float64)      # (K, K) symmetric
    S = m @ G
    per = []
    for w in range(len(m)):
        if S[w].max() <= 0:
            per.append({"index": float("nan"), "mass_share": float("nan"),
                        "area_share": float("nan"), "regions": []})
            continue
        _, regions = hot_spots(S[w], m[w], shape)
        ms, ar = regions[0]
        per.append({"index": ms - ar, "mass_share": ms, "area_share": ar, "regions": regions})
    Sn = S / np.maximum(S.sum(axis=1, keepdims=True), 1e-300)
    ov = [float(np.minimum(Sn[i], Sn[j]).sum())
          for i in range(len(m)) for j in range(i + 1, len(m))]
    index = float(np.nanmean([p["index"] for p in per]))
    return index, (float(np.mean(ov)) if ov else float("nan")), per


def label_blocks(mass, shape):
    """How contiguous each word's own units are, whatever the spread of wins inside them.

    The half-maximum region of :func:`region_statistics` is the word's hot spot; a word whose
    wins are spread unevenly over one large block scores low there although its units are
    contiguous. This second view labels each winning unit with the word it wins most for and
    asks how much of each word's wins fall in its largest 8-connected block of such units.

    Parameters
    ----------
    mass : array (W, K) -- row w: share of word w's steps won by each unit (rows sum to 1).
    shape : (rows, cols), rows * cols = K.

    Returns
    -------
    share : float
        Mean over words of m_w(B_w), B_w = the component of {k: argmax_v m_v(k) = w,
        sum_v m_v(k) > 0} holding the most of m_w (1 = every word's wins in one block of
        units it owns).
    per_word : list of dict -- each word's ``mass_share`` m_w(B_w), ``area_share``
        |B_w| / K and ``blocks`` (the number of such components).
    """
    m = np.asarray(mass, np.float64)
    owner = np.where(m.sum(axis=0) > 0, np.argmax(m, axis=0), -1)
    per = []
    for w in range(len(m)):
        lab, n = components(owner == w, shape)
        if n == 0:
            per.append({"mass_share": 0.0, "area_share": 0.0, "blocks": 0})
            continue
        sums = np.bincount(lab, weights=m[w], minlength=n + 1)[1:]
        c = int(np.argmax(sums)) + 1
        per.append({"mass_share": float(sums[c - 1]), "area_share": float(np.mean(lab == c)),
                    "blocks": int(n)})
    return float(np.mean([p["mass_share"] for p in per])), per


def word_winners(model, Z):
    """The winning unit of each step for the full training input (vision + motor + language).

    Single layer: the centre of the hidden envelope (``hidden_activation`` with all three
    modalities), on the 16 x 48 hidden area. Hierarchical: the SOM winner
    ``argmin_k ||w_som_k - [language * som_language_weight, r^s(vision, motor)]||`` (the
    SOM's training winner; the public ``hidden_activation`` omits language when motor is
    given), on the 24 x 24 SOM area.

    Returns
    -------
    winners : int array (T,) ; shape : (rows, cols) ; area : str
    """
    if model.MODEL == "single":
        r = model.hidden_activation(vision=Z[:, V], motor=Z[:, M], language=Z[:, L])
        return np.argmax(r, axis=1), grid_shape_of(model), "hidden area"
    hm = np.asarray(model.hm_activation(Z[:, V], Z[:, M]), np.float32)
    lw = float(model.params["som_language_weight"])
    inp = np.concatenate([Z[:, L] * lw, hm], axis=1)
    W = np.asarray(model.w_som_, np.float32)
    d = -2.0 * inp @ W.T + (W ** 2).sum(axis=1)[None, :]
    return np.argmin(d, axis=1), grid_shape_of(model, "som"), "SOM area"


def word_regions(model, Z, words, rng, n_shuffles=200, sigma=REGION_SIGMA):
    """Section 6 / Fig. 8: "the three behaviours are represented at three separate regions".

    Parameters
    ----------
    model : a trained student ; Z : array (T, 180) ; words : array (T,) str
    rng : np.random.Generator ; n_shuffles : int ; sigma : float (see region_statistics)

    Definition
    ----------
    m_w(k) = share of word w's test steps won by unit k (:func:`word_winners`); topography
    index and overlap as in :func:`region_statistics`. Baseline: the same statistics after a random
    permutation of the grid positions (one permutation for all words, so units shared by
    words stay shared), ``n_shuffles`` times. Verdict ``confirmed`` iff the index is above
    the baseline's 97.5 % quantile AND the overlap below its 2.5 % quantile. ``value`` is the
    topography index; the overlap and its baseline are in ``details``.
    """
    claim = "each word is represented in its own contiguous region (Fig. 8)"
    definition = (f"topography index: share of a word's winning mass (full input) in its main "
                  f"8-connected half-maximum region of the mass smoothed by a Gaussian (sigma "
                  f"{sigma} grid units) minus that region's share of the area, mean over words; "
                  f"overlap: histogram intersection of the smoothed maps, mean over "
                  f"word pairs; baseline: grid positions permuted")
    if model.MODEL == "hm-pick":
        return _not_measurable(claim, definition,
                               "the 'hm-pick' HM area has no language input: no word regions")
    present = [w for w in WORDS if np.any(words == w)]
    if len(present) < 2:
        return _not_measurable(claim, definition, f"the test stream holds only {present}")
    win, shape, area = word_winners(model, Z)
    K = shape[0] * shape[1]
    mass = np.stack([np.bincount(win[words == w], minlength=K)
                     for w in present]).astype(np.float64)
    mass /= mass.sum(axis=1, keepdims=True)
    r = _regions_result(claim, definition, mass, present, shape, area, rng, n_shuffles, sigma)
    r["details"]["distinct_winners_per_word"] = {w: int(np.count_nonzero(mass[i]))
                                                 for i, w in enumerate(present)}
    return r


def _regions_result(claim, definition, mass, present, shape, area, rng, n_shuffles, sigma):
    """Index, overlap and own blocks of the words' maps ``mass`` (W, K), against shuffles.

    The verdict of :func:`word_regions` and :func:`word_weights`: ``confirmed`` iff the
    index is above the baseline's 97.5 % quantile and the overlap below its 2.5 % quantile.
    """
    K = shape[0] * shape[1]
    cont, ov, per = region_statistics(mass, shape, sigma)
    sc, so = [], []
    for _ in range(n_shuffles):
        p = rng.permutation(K)
        c, o, _ = region_statistics(mass[:, p], shape, sigma)
        sc.append(c)
        so.append(o)
    bc = baseline_summary(sc, cont, "greater")
    bo = baseline_summary(so, ov, "less")
    bc["what"] = bo["what"] = f"grid positions of the {area} permuted ({n_shuffles}x)"
    blocks, block_words = label_blocks(mass, shape)
    bb = baseline_summary([label_blocks(mass[:, rng.permutation(K)], shape)[0]
                           for _ in range(n_shuffles)], blocks, "greater")
    bb["what"] = bc["what"]
    ok = beyond(cont, bc, "greater") and beyond(ov, bo, "less")
    reason = (f"topography index {cont:.3f} vs shuffled {bc['mean']:.3f} "
              f"[{bc['lo']:.3f}, {bc['hi']:.3f}]; "
              f"overlap {ov:.3f} vs shuffled {bo['mean']:.3f} [{bo['lo']:.3f}, {bo['hi']:.3f}]")
    return _result(claim, definition, cont, bc, CONFIRMED if ok else REFUTED, reason,
                   area=area, grid=list(shape), overlap=ov, overlap_baseline=bo,
                   per_word=dict(zip(present, per)),
                   own_blocks={"mass_share": blocks, "baseline": bb,
                               "per_word": dict(zip(present, block_words))})


def word_weights(model, rng, n_shuffles=200, sigma=REGION_SIGMA):
    """Fig. 8 as drawn: the word regions in the weights to each word's own language units.

    Fig. 8 shows "trained weights W^td to four selected language units", three of them each
    "active only at one input" (word). :func:`word_regions` reads the regions from which
    units *win* the test stream's steps, so units the stream never visits count for no word
    and break a word's region into pieces; this reading takes every unit's weights, as the
    figure does.

    Parameters
    ----------
    model : a trained student ; rng : np.random.Generator ; n_shuffles : int
    sigma : float (see :func:`region_statistics`)

    Definition
    ----------
    U_w = the language units on for word w only (``codes.word_only_units``); m_w(k) = sum
    over U_w of max(weight from unit k, 0), normalised to sum 1 over the area
    (``models.language_weights``); topography index, overlap and own blocks as in
    :func:`word_regions`, against the same shuffle of grid positions, with its verdict.
    """
    from .codes import word_only_units
    claim = "each word's language units are fed from their own contiguous region (Fig. 8)"
    definition = (f"topography index, overlap and own blocks (as word_regions) of m_w(k) = the "
                  f"weights from unit k to the language units of word w alone, normalised "
                  f"over the area (smoothing sigma {sigma}); baseline: grid positions permuted")
    if model.MODEL == "hm-pick":
        return _not_measurable(claim, definition,
                               "the 'hm-pick' HM area has no language input: no word regions")
    W, shape, area = language_weights(model)
    units = word_only_units(WORDS)
    mass = np.stack([np.clip(W[u], 0.0, None).sum(axis=0) for u in units])
    total = mass.sum(axis=1)
    lacking = [w for w, u, t in zip(WORDS, units, total) if len(u) == 0 or t <= 0]
    if lacking:
        return _not_measurable(claim, definition,
                               f"no positive weight to a language unit of {lacking} alone")
    return _regions_result(claim, definition, mass / total[:, None], list(WORDS), shape, area,
                           rng, n_shuffles, sigma)


def _layer_row(reading):
    """A word_regions / word_weights result as one row of :func:`word_layers`."""
    d = reading["details"]
    return {"index": reading["value"], "overlap": d.get("overlap"),
            "own_block_share": d.get("own_blocks", {}).get("mass_share"),
            "verdict": reading["verdict"]}


def _union_maps(model):
    """The maps of a union read-out, or None when the model answers with one map.

    ``(maps as models, kept flags, start steps, answering-draw function, choice record)``.
    """
    if model.MODEL == "single" and len(model._answering_layers()) > 1:
        layers = model.layers_in_draw_order()
        return (layers, [m is model for m in layers],
                [model.candidate_offset(d) for d in range(len(layers))],
                model.answering_draw, model.candidate_choice())
    if model.MODEL == "hierarchical" and len(model.answering_maps()) > 1:
        maps = model.som_maps_in_draw_order()
        # 'mean': every map's winner takes part in every answer (no answering draw)
        draw = None if model.som_readout_in_use() == "mean" else model.answering_draw
        return ([model.with_map(a) for a in maps], [a is model.som_area_ for a in maps],
                [model.som_offset(d) for d in range(len(maps))], draw,
                model.som_map_choice())
    return None


def word_layers(model, Z, words, rng, n_shuffles=200, sigma=REGION_SIGMA):
    """The word regions of every map a union read-out answers with.

    With ``candidate_readout="union"`` the single layer answers with the nearest unit over
    its ``candidates`` layers, each a whole map of its own; with ``som_readout="union"``
    the hierarchical model with the nearest SOM unit over its ``som_maps`` maps.
    :func:`word_regions` and :func:`word_weights` read the kept map only.  This reads both
    of them on every map (:meth:`SingleLayerStudent.layers_in_draw_order`,
    :meth:`HierarchicalStudent.som_maps_in_draw_order`), each against its own shuffles.

    Parameters
    ----------
    model : a trained student ; Z : array (T, 180) ; words : array (T,) str
    rng : np.random.Generator ; n_shuffles : int ; sigma : float

    Definition
    ----------
    Per layer or map (draw d): the two readings' topography index, overlap, own-block share
    and verdict, the step it started at (stream step of a single layer, SOM step of a map)
    and ``answers_share``, the share of the test steps (full input) whose answering unit is
    in it.  ``value`` is the mean over the maps of the weights' index (Fig. 8 as drawn); the
    verdict is ``confirmed`` iff every map is confirmed by both readings.  No shuffle of its
    own (``baseline`` None).
    """
    claim = "each map the student answers with represents the words in regions of their own"
    definition = ("word_regions and word_weights on every map of a union read-out (the single "
                  "layer's layers, the hierarchical SOM maps), each against its own shuffles; "
                  "value: mean over the maps of the weights' index")
    union = _union_maps(model)
    if union is None:
        return _not_measurable(claim, definition,
                               "the model answers with one map, not a union of maps: "
                               "word_regions and word_weights are that map")
    maps, kept_flags, starts, answering_draw, choice = union
    share = (np.ones(len(maps)) if answering_draw is None else
             np.bincount(answering_draw(Z[:, V], Z[:, M], Z[:, L]), minlength=len(maps)) / len(Z))
    rows = []
    for d, (layer, kept) in enumerate(zip(maps, kept_flags)):
        rows.append({"draw": d, "kept": kept, "start_step": starts[d],
                     "answers_share": float(share[d]),
                     "wins": _layer_row(word_regions(layer, Z, words, rng, n_shuffles, sigma)),
                     "weights": _layer_row(word_weights(layer, rng, n_shuffles, sigma))})
    summary = {f"{reading}_{key}_{stat}": float(fn([r[reading][key] for r in rows]))
               for reading in ("wins", "weights") for key in ("index", "overlap")
               for stat, fn in (("mean", np.mean), ("min", np.min), ("max", np.max))}
    both = sum(r["wins"]["verdict"] == CONFIRMED and r["weights"]["verdict"] == CONFIRMED
               for r in rows)
    what = "layers" if model.MODEL == "single" else "SOM maps"
    reason = (f"{both} of {len(rows)} {what} confirmed by both readings; weights' index "
              f"{summary['weights_index_min']:.3f}-{summary['weights_index_max']:.3f}, wins' "
              f"index {summary['wins_index_min']:.3f}-{summary['wins_index_max']:.3f}")
    return _result(claim, definition, summary["weights_index_mean"], None,
                   CONFIRMED if both == len(rows) else REFUTED, reason, layers=rows,
                   kept_draw=None if choice is None else choice["draw"], **summary)


# --------------------------------------------------------------------------- mirror overlap
class _CachedActivations:
    """Wraps a model so repeated ``hidden_activation`` calls on the same input are computed once.

    ``evaluate_mirror`` is called again per shuffle seed; only its permutation changes.
    """

    def __init__(self, model):
        self._model = model
        self._cache = {}

    def __getattr__(self, name):
        return getattr(self._model, name)

    def hidden_activation(self, **kw):
        key = tuple(sorted((k, None if v is None
                            else (np.asarray(v).shape, np.asarray(v).tobytes()))
                           for k, v in kw.items()))
        key = hash(key)
        if key not in self._cache:
            self._cache[key] = np.asarray(self._model.hidden_activation(**kw), np.float64)
        return self._cache[key]


def mirror(model, Z, words, rng, n_shuffles=MIRROR_MAX_SHUFFLES):
    """Fig. 13 / section 8: similar activation while observing and while performing.

    Definition
    ----------
    ``evaluate.evaluate_mirror`` unchanged: the mean cosine between the hidden (single) / HM
    (hierarchical) activation from vision + the teacher's motor and the one from vision + the
    word (hierarchical: the SOM winner's HM pattern), in the same states. Baseline: the same
    function's mismatched value (states permuted) for ``min(n_shuffles, 100)`` seeds drawn
    from ``rng``. Verdict ``confirmed`` iff the overlap is above the baseline's 97.5 %
    quantile; ``not measurable`` if the activation is the same for every state (uniform) or
    the model has no language ('hm-pick').
    """
    from .evaluate import evaluate_mirror
    claim = "observing and performing a behaviour activate similar units (mirror neurons, Fig. 13)"
    definition = ("evaluate.evaluate_mirror: mean cosine(hidden | vision+motor, "
                  "hidden | vision+word) over "
                  "the same test states; baseline: its mismatched value, states permuted")
    if model.MODEL == "hm-pick":
        return _not_measurable(claim, definition,
                               "the 'hm-pick' HM area has no language input to perform from "
                               "(mirrorbot evaluate reports its with- vs without-motor overlap)")
    cm = _CachedActivations(model)
    seeds = rng.integers(0, 2 ** 31, min(int(n_shuffles), MIRROR_MAX_SHUFFLES))
    first = evaluate_mirror(cm, Z, words, int(seeds[0]))
    value = first["overlap"]
    samples = [first["mismatched_baseline"]] + [
        evaluate_mirror(cm, Z, words, int(s))["mismatched_baseline"] for s in seeds[1:]]
    base = baseline_summary(samples, value, "greater")
    base["what"] = f"evaluate_mirror's mismatched baseline (states permuted), {len(samples)} seeds"
    obs = cm.hidden_activation(vision=Z[:, V], motor=Z[:, M])
    if is_uniform(obs) or (base["lo"] is not None and base["lo"] > 1 - 1e-6):
        return _result(claim, definition, value, base, NOT_MEASURABLE,
                       "the hidden activation is the same for every state: "
                       "overlap 1 carries no pattern")
    ok = beyond(value, base, "greater")
    return _result(claim, definition, value, base, CONFIRMED if ok else REFUTED,
                   f"overlap {value:.3f} vs mismatched {base['mean']:.3f} "
                   f"[{base['lo']:.3f}, {base['hi']:.3f}]")


# --------------------------------------------------------------------------- innervation
def innervation_statistics(a, b, shape):
    """Unit- and area-level association of motor (a) and vision (b) innervation.

    Parameters
    ----------
    a, b : arrays (K,) -- per hidden unit, motor and vision receptive-field strength.
    shape : (rows, cols)

    Returns
    -------
    r_unit : float -- Pearson corr_j(a_j, b_j).
    r_area : float -- Pearson corr_j(a_j, nb(b)_j), nb = mean over the 8 grid neighbours
        (unit j excluded): does a motor-strong unit sit among vision-weak units?
    """
    return _corr(a, b), _corr(a, neighbour_mean(b, shape))


def innervation(model, rng, n_shuffles=200):
    """Fig. 10a: "patches of motor innervation avoid areas of high-density sensory innervation".

    Definition
    ----------
    For each HM unit j: motor strength a_j = ||W^bu[j, motor]||, vision strength
    b_j = ||W^bu[j, vision]|| (Euclidean norms of the bottom-up weight row's parts, the
    unit's incoming innervation). ``value`` = r_area of :func:`innervation_statistics`
    (motor strength vs the neighbours' vision strength). Baseline: the grid positions of the
    units permuted, each unit keeping its own (a_j, b_j) pair (so a trade-off within one unit,
    e.g. from W^bu rows normalised to unit length, is kept and only the spatial arrangement is
    destroyed). Verdict ``confirmed`` iff r_area < 0 and below the baseline's 2.5 % quantile.
    ``details`` also hold r_unit with a pairing-shuffle baseline (b permuted against a), the
    same two numbers from W^td (columns' motor/vision parts) and the correlation of the two
    Fig. 10a maps (HM activation with all motor units at 1 vs all vision units at 1).
    Single layer: ``not measurable`` (numbers in details): the claim is about the HM area; a
    single-layer unit is a normalised prototype of a whole input (a vision bump, one motor
    unit, a word), not a mixture of sensory and motor innervation.
    """
    claim = ("motor innervation patches avoid areas of dense vision innervation on the HM area "
             "(Fig. 10a)")
    definition = ("corr over HM units of ||W^bu[j, motor]|| with the mean ||W^bu[i, vision]|| of "
                  "j's 8 grid neighbours; baseline: unit positions permuted "
                  "(each unit keeps its pair)")
    shape = grid_shape_of(model)
    wbu = np.asarray(model.w_bu_, np.float64)
    a, b = np.linalg.norm(wbu[:, M], axis=1), np.linalg.norm(wbu[:, V], axis=1)
    r_unit, r_area = innervation_statistics(a, b, shape)
    wtd = np.asarray(model.w_td_, np.float64)
    td_unit, td_area = innervation_statistics(np.linalg.norm(wtd[M], axis=0),
                                              np.linalg.norm(wtd[V], axis=0), shape)
    details = {"r_unit": r_unit, "wtd_r_unit": td_unit, "wtd_r_area": td_area,
               "mean_motor_strength": float(a.mean()), "mean_vision_strength": float(b.mean()),
               "bu_row_norm_spread": float(np.ptp(np.linalg.norm(wbu, axis=1)))}
    if model.MODEL == "single":
        return _result(claim, definition, None, None, NOT_MEASURABLE,
                       "the single-layer model has no HM area: each hidden unit is a unit-length "
                       "prototype of a whole input (vision + motor + word), so motor and vision "
                       "innervation are not separate features competing for units",
                       r_area=r_area, **details)
    motor_all = np.asarray(model.hm_activation(np.zeros((1, VISION_SIZE), np.float32),
                                               np.ones((1, MOTOR_SIZE), np.float32))[0],
                           np.float64)
    vision_all = np.asarray(model.hm_activation(np.ones((1, VISION_SIZE), np.float32))[0],
                            np.float64)
    details["fig10a_map_correlation"] = _corr(motor_all, vision_all)
    if not (np.isfinite(r_area) and np.isfinite(r_unit)):
        return _result(claim, definition, None, None, NOT_MEASURABLE,
                       "motor or vision innervation is the same for every HM unit "
                       "(no spread over the area): the HM area did not learn distinct features",
                       **details)
    K = len(a)
    sa = []
    su = []
    for _ in range(n_shuffles):
        p = rng.permutation(K)
        sa.append(innervation_statistics(a[p], b[p], shape)[1])
        su.append(_corr(a, b[rng.permutation(K)]))
    base = baseline_summary(sa, r_area, "less")
    base["what"] = f"HM unit positions permuted, pairs kept ({n_shuffles}x)"
    bu = baseline_summary(su, r_unit, "less")
    bu["what"] = f"vision strengths permuted against motor strengths ({n_shuffles}x)"
    details["r_unit_baseline"] = bu
    ok = r_area < 0 and beyond(r_area, base, "less")
    return _result(claim, definition, r_area, base, CONFIRMED if ok else REFUTED,
                   f"area-level r {r_area:+.3f} vs shuffled {base['mean']:+.3f} "
                   f"[{base['lo']:+.3f}, {base['hi']:+.3f}]; unit-level r {r_unit:+.3f} "
                   f"(pairing-shuffle range [{bu['lo']:+.3f}, {bu['hi']:+.3f}])", **details)


# --------------------------------------------------------------------------- motor field
def motor_fields(model):
    """Half-maximum field of each motor unit on the HM area.

    The response to motor unit a alone: ``hm_activation(vision 0, motor e_a) -
    hm_activation(vision 0, motor 0)`` (the maps whose contours Fig. 10a draws); the field is
    where it is at least half its maximum.

    Returns
    -------
    fields : bool array (4, K) ; has_field : bool array (4,) (False: a flat response)
    """
    zero_v = np.zeros((MOTOR_SIZE, VISION_SIZE), np.float32)
    maps = np.asarray(model.hm_activation(zero_v, np.eye(MOTOR_SIZE, dtype=np.float32)),
                      np.float64)
    maps = maps - np.asarray(model.hm_activation(zero_v[:1],
                                                 np.zeros((1, MOTOR_SIZE), np.float32)),
                             np.float64)
    mx = maps.max(axis=1, keepdims=True)
    spread = np.ptp(maps, axis=1)
    has = (mx[:, 0] > 0) & (spread > UNIFORM_SPREAD * np.maximum(np.abs(maps).max(axis=1), 1e-30))
    return (maps >= 0.5 * mx) & has[:, None], has


def field_share(delta, fields, actions):
    """Pooled share of |delta| inside the active motor unit's field.

    Parameters
    ----------
    delta : array (T, K) -- |HM_observe - HM_perform| per step.
    fields : bool array (4, K) ; actions : int array (T,) -- the teacher's motor unit.

    Returns
    -------
    share : float -- sum_t sum_{j in F(a_t)} delta_tj / sum_t sum_j delta_tj
    area : float -- mean_t |F(a_t)| / K
    """
    F = fields[actions]
    tot = delta.sum()
    return (float((delta * F).sum() / tot) if tot > 0 else float("nan")), float(F.mean())


def motor_field_localisation(model, Z, words, actions, rng, n_shuffles=200):
    """Figs. 11/12, section 7: recognition/performance HM differences lie at the motor RF.

    The paper: "differences in HM activation during recognition and performance are localised
    at the RF site of the active motor unit".

    Definition
    ----------
    delta_t = |r^s(vision_t, motor_t) - r^s(vision_t)| (recognition vs the first performance
    step, HM from vision alone -- the paper's explanation of the difference), per HM unit.
    ``value`` = :func:`field_share` of delta with the teacher's active motor unit's
    half-maximum field (:func:`motor_fields`), beside ``details.field_area_share`` (the
    field's share of the area: the value a difference spread evenly would give). Baseline:
    the share after permuting the HM grid positions of delta (one permutation for all
    steps). Verdict ``confirmed`` iff the share is above the baseline's 97.5 % quantile.
    ``details.som_step`` gives the same for the second performance step (the SOM winner's HM
    pattern, hierarchical only). Single layer: ``not measurable`` (no HM area and no motor
    field; a different winner moves the whole envelope).
    """
    claim = ("observe-vs-perform differences on the HM area sit at the active motor unit's field "
             "(Figs. 11/12)")
    definition = ("share of |r^s(vision+motor) - r^s(vision)| inside the teacher's active motor "
                  "unit's half-maximum field (pooled over steps), beside the field's share of "
                  "the area; baseline: HM positions permuted")
    if model.MODEL == "single":
        return _not_measurable(claim, definition,
                               "the single-layer model has no HM area or motor fields: its "
                               "code is one winner, a difference is a jump of the whole envelope")
    fields, has = motor_fields(model)
    used = np.unique(actions)
    if not np.all(has[used]):
        return _not_measurable(claim, definition,
                               "motor unit(s) " + str([int(a) for a in used if not has[a]])
                               + " have no field on the HM area (flat response): "
                                 "the HM area is uniform")
    obs = np.asarray(model.hm_activation(Z[:, V], Z[:, M]), np.float64)
    delta = np.abs(obs - np.asarray(model.hm_activation(Z[:, V]), np.float64))
    share, area = field_share(delta, fields, actions)
    K = delta.shape[1]
    samples = [field_share(delta[:, rng.permutation(K)], fields, actions)[0]
               for _ in range(n_shuffles)]
    base = baseline_summary(samples, share, "greater")
    base["what"] = f"HM grid positions of the difference permuted ({n_shuffles}x)"
    details = {"field_area_share": area, "mean_abs_difference": float(delta.mean()),
               "field_sizes": [int(f.sum()) for f in fields]}
    if model.MODEL == "hierarchical":
        from .codes import language_code
        lang = np.stack([np.asarray(language_code(w), np.float32) for w in words])
        d2 = np.abs(obs - np.asarray(model.hidden_activation(vision=Z[:, V], language=lang),
                                     np.float64))
        s2, _ = field_share(d2, fields, actions)
        b2 = baseline_summary([field_share(d2[:, rng.permutation(K)], fields, actions)[0]
                               for _ in range(n_shuffles)], s2, "greater")
        details["som_step"] = {"share": s2, "baseline": b2,
                               "mean_abs_difference": float(d2.mean()),
                               "definition": "the same with r^s(vision) replaced by the SOM "
                                             "winner's HM pattern (performance step 2, "
                                             "Fig. 12 bottom row)"}
    ok = beyond(share, base, "greater")
    return _result(claim, definition, share, base, CONFIRMED if ok else REFUTED,
                   f"{100 * share:.1f} % of |dHM| inside a field covering {100 * area:.1f} % of "
                   f"the area (shuffled {100 * base['mean']:.1f} % "
                   f"[{100 * base['lo']:.1f}, {100 * base['hi']:.1f}])",
                   **details)


# --------------------------------------------------------------------------- canonical units
def canonical_fraction(obs_active, perf_active):
    r"""Units active in performance but never in observation, as a share of the units used.

    Parameters
    ----------
    obs_active, perf_active : bool arrays (T, K) -- half-maximum activity per step.

    Returns
    -------
    fraction : float -- |P \ O| / |P u O|, P (O) = units active in >= 1 performance
        (observation) step.
    counts : dict -- sizes of P only, O only, both, neither.
    """
    perf, obs = perf_active.any(axis=0), obs_active.any(axis=0)
    used = int((perf | obs).sum())
    counts = {"perform_only": int((perf & ~obs).sum()), "observe_only": int((obs & ~perf).sum()),
              "both": int((perf & obs).sum()), "neither": int((~perf & ~obs).sum())}
    return (counts["perform_only"] / used if used else float("nan")), counts


def _observe_perform(model, Z, words):
    """Hidden (HM) activations while observing and while performing, (T, K) each."""
    if model.MODEL == "hm-pick":
        return (np.asarray(model.hm_activation(Z[:, V], Z[:, M]), np.float64),
                np.asarray(model.hm_activation(Z[:, V]), np.float64))
    from .codes import language_code
    lang = np.stack([np.asarray(language_code(w), np.float32) for w in words])
    return (np.asarray(model.hidden_activation(vision=Z[:, V], motor=Z[:, M]), np.float64),
            np.asarray(model.hidden_activation(vision=Z[:, V], language=lang), np.float64))


def canonical_units(model, Z, words, rng, n_shuffles=200, acts=None):
    """Section 8: canonical (non-mirror) motor neurons "make up one third of F5 neurons".

    Definition
    ----------
    Observation = vision + the teacher's motor (language omitted); performance = vision +
    the word (hierarchical: the SOM winner's HM pattern; 'hm-pick': vision alone). A unit is
    active at a step at half maximum (:func:`active_mask`); ``value`` =
    :func:`canonical_fraction` (units active in >= 1 performance step and in no observation
    step, over the units active in either). Baseline: for each state the observe/perform
    labels swapped with probability 1/2 (the two conditions made exchangeable),
    ``n_shuffles`` times. Verdict ``confirmed`` iff the value is above the baseline's 97.5 %
    quantile AND within ``CANONICAL_TOLERANCE`` (0.1) of the paper's 1/3.
    ``details.motor_field_union_share`` (HM models): the share of HM units inside any motor
    unit's half-maximum field -- the paper's own identification of the canonical units ("the
    units in these regions", section 8); in the model, observation includes the teacher's
    motor input, so those units are driven while observing too.
    """
    claim = ("about one third of the units are motor-only (active in performance, not in "
             "observation; section 8)")
    definition = ("|units active (>= half max) in some performance step but in no observation "
                  "step| / |units active in either|; baseline: observe/perform swapped per state "
                  "at random")
    obs, perf = acts if acts is not None else _observe_perform(model, Z, words)
    if is_uniform(obs) and is_uniform(perf):
        return _not_measurable(claim, definition,
                               "the activation is uniform over the area in both conditions: "
                               "every unit is 'active', no unit is specific")
    Ao, Ap = active_mask(obs), active_mask(perf)
    value, counts = canonical_fraction(Ao, Ap)
    samples = []
    for _ in range(n_shuffles):
        swap = rng.random(len(Ao)) < 0.5
        so = np.where(swap[:, None], Ap, Ao)
        sp = np.where(swap[:, None], Ao, Ap)
        samples.append(canonical_fraction(so, sp)[0])
    base = baseline_summary(samples, value, "greater")
    base["what"] = f"observe/perform labels swapped per state with probability 1/2 ({n_shuffles}x)"
    details = {"paper": PAPER_CANONICAL_SHARE, "counts": counts, "n_units": int(obs.shape[1])}
    if model.MODEL != "single":
        # the paper's own identification (section 8): the units in the motor units' fields
        fields, has = motor_fields(model)
        details["motor_field_union_share"] = (float(fields[has].any(axis=0).mean())
                                              if has.any() else None)
    ok = (beyond(value, base, "greater")
          and abs(value - PAPER_CANONICAL_SHARE) <= CANONICAL_TOLERANCE)
    return _result(claim, definition, value, base, CONFIRMED if ok else REFUTED,
                   f"{value:.3f} of the used units are performance-only (paper: 1/3); "
                   f"exchangeable baseline {base['mean']:.3f} "
                   f"[{base['lo']:.3f}, {base['hi']:.3f}]", **details)


# ------------------------------------------------------------------------- distributed vs localist
def active_per_step(acts, shape):
    """Mean active units (half maximum) and mean 8-connected components of them per step.

    Parameters
    ----------
    acts : array (T, K) ; shape : (rows, cols)

    Returns
    -------
    dict ``active_mean``, ``active_median``, ``components_mean``, ``single_component_share``.
    """
    A = active_mask(acts)
    comps = np.array([components(row, shape)[1] for row in A])
    n = A.sum(axis=1)
    return {"active_mean": float(n.mean()), "active_median": float(np.median(n)),
            "components_mean": float(comps.mean()),
            "single_component_share": float(np.mean(comps == 1))}


def distributed_code(model, Z, words, acts=None):
    """Section 8: one unit active per step in the single layer model, several in the hierarchical.

    The paper: "for the single layer model a single unit is active at a specific time-step,
    for the hierarchical model multiple units are active".

    Definition
    ----------
    Active units per step (half maximum, :func:`active_per_step`) on the hidden area
    (single) or HM area (hierarchical, 'hm-pick'), while observing and while performing.
    ``value`` = mean active units per observation step. No shuffle applies (``baseline``
    None). Verdict, single layer: ``confirmed`` iff every step's active set is one
    8-connected patch (one winner's envelope: a smoothed localist code). HM area:
    ``confirmed`` iff the median number of active units per step is >= 2 in both conditions
    and the code is not uniform (a uniform area is ``not measurable``: all units "active").
    The SOM area of the hierarchical model is localist by construction (one winner).
    """
    claim = ("single layer: one unit (one envelope) active per step; hierarchical HM area: "
             "several units active (distributed)")
    definition = "active (>= half the step's max) units per step; 8-connected patches of them"
    obs, perf = acts if acts is not None else _observe_perform(model, Z, words)
    shape = grid_shape_of(model)
    so, sp = active_per_step(obs, shape), active_per_step(perf, shape)
    details = {"area": "hidden area" if model.MODEL == "single" else "HM area",
               "observe": so, "perform": sp}
    if model.MODEL == "single":
        ok = so["single_component_share"] == 1.0 and sp["single_component_share"] == 1.0
        return _result(claim, definition, so["active_mean"], None, CONFIRMED if ok else REFUTED,
                       f"{so['active_mean']:.2f} active units per step in one patch at "
                       f"{100 * so['single_component_share']:.0f} % of the observation steps",
                       **details)
    if is_uniform(obs):
        return _result(claim, definition, so["active_mean"], None, NOT_MEASURABLE,
                       "the HM activation is uniform: every unit is at its maximum, "
                       "no code to count", **details)
    ok = so["active_median"] >= 2 and sp["active_median"] >= 2
    return _result(claim, definition, so["active_mean"], None, CONFIRMED if ok else REFUTED,
                   f"{so['active_mean']:.1f} (observe) / {sp['active_mean']:.1f} (perform) "
                   f"active HM units per step in {so['components_mean']:.1f} / "
                   f"{sp['components_mean']:.1f} patches", **details)


# --------------------------------------------------------------------------- all
METRICS = ("word_regions", "word_weights", "word_layers", "mirror", "innervation", "motor_field",
           "canonical", "distributed")
#: The metrics every ``analyse --out`` file holds (``word_weights`` is new in the
#: twenty-fifth session, ``word_layers`` in the twenty-ninth: older files lack them, and the
#: summary leaves them out of their rows).
REQUIRED_METRICS = tuple(m for m in METRICS if m not in ("word_weights", "word_layers"))


def analyse(model, episodes=20, seed=1, n_shuffles=200, data=None):
    """All metrics for one model as one dict (see the module docstring).

    Parameters
    ----------
    model : a trained student ; episodes, seed : the test stream (``evaluate.eval_stream``)
    n_shuffles : int ; data : optional ``(Z, words, actions)`` instead of the stream.
    """
    Z, words, actions = data if data is not None else stream_data(episodes, seed)

    def rng(name):
        return np.random.default_rng([int(seed), _RNG_OFFSET[name]])
    acts = _observe_perform(model, Z, words)
    out = {"model": model.MODEL, "config": model.config, "train_seed": model.seed,
           "n_steps_trained": int(model.n_steps_seen_), "eval_seed": seed, "episodes": episodes,
           "n_test_steps": int(len(Z)), "n_shuffles": n_shuffles}
    out["word_regions"] = word_regions(model, Z, words, rng("word_regions"), n_shuffles)
    out["word_weights"] = word_weights(model, rng("word_weights"), n_shuffles)
    out["word_layers"] = word_layers(model, Z, words, rng("word_layers"), n_shuffles)
    out["mirror"] = mirror(model, Z, words, rng("mirror"), n_shuffles)
    out["innervation"] = innervation(model, rng("innervation"), n_shuffles)
    out["motor_field"] = motor_field_localisation(model, Z, words, actions, rng("motor_field"),
                                                  n_shuffles)
    out["canonical"] = canonical_units(model, Z, words, rng("canonical"), n_shuffles, acts=acts)
    out["distributed"] = distributed_code(model, Z, words, acts=acts)
    return out


def _fmt(x, nd=3):
    return "—" if x is None else f"{x:.{nd}f}"


def _load_result(path):
    """One ``analyse --out`` file, checked; a one-line ValueError naming it if it is not one."""
    try:
        with open(path) as f:
            r = json.load(f)
    except (OSError, ValueError) as exc:
        raise ValueError(f"--summarise {path}: not a readable JSON file ({exc})") from None
    missing = [k for k in ("model", "config", *REQUIRED_METRICS)
               if not isinstance(r, dict) or not isinstance(r.get(k), (str, dict))]
    if missing:
        raise ValueError(f"--summarise {path}: not an 'analyse --out' file (expected an object "
                         f"with {', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''})")
    return r


def summarise(results):
    """Markdown rows (one per metric and model/config) with mean +- spread over the results.

    Parameters
    ----------
    results : list of dicts from :func:`analyse` (several seeds of several models/configs).

    Returns
    -------
    str -- a markdown table: claim | model/config | value mean +- (max - min)/2 [n] |
    baseline mean [lo, hi] (mean over seeds) | verdicts.
    """
    groups = {}
    for r in results:
        groups.setdefault((r["model"], r["config"]), []).append(r)
    lines = ["| metric | model / config | value (mean ± half-range, n seeds) | "
             "shuffled baseline mean [2.5 %, 97.5 %] (mean over seeds) | verdicts |",
             "|---|---|---|---|---|"]
    for name in METRICS:
        for (model, config), rs in groups.items():
            ms = [r[name] for r in rs if name in r]
            if not ms:
                continue
            vals = [m["value"] for m in ms if m["value"] is not None]
            v = (f"{np.mean(vals):.3f} ± {(max(vals) - min(vals)) / 2:.3f} ({len(vals)})"
                 if vals else "—")
            bs = [m["baseline"] for m in ms
                  if m["baseline"] and m["baseline"].get("mean") is not None]
            b = (f"{np.mean([x['mean'] for x in bs]):.3f} [{np.mean([x['lo'] for x in bs]):.3f}, "
                 f"{np.mean([x['hi'] for x in bs]):.3f}]" if bs else "—")
            verdicts = {}
            for m in ms:
                verdicts[m["verdict"]] = verdicts.get(m["verdict"], 0) + 1
            vt = ", ".join(f"{k} {n}/{len(ms)}" for k, n in verdicts.items())
            lines.append(f"| {name} | {model} / {config} | {v} | {b} | {vt} |")
    return "\n".join(lines)


#: Which metrics are shown beside which figure (file stem without the model label).
FIGURE_METRICS = {"fig08_wtd_language": ("word_regions", "word_weights", "word_layers"),
                  "fig10a_hm_innervation": ("innervation", "canonical"),
                  "fig11_observe_go": ("motor_field", "distributed"),
                  "fig12_perform_go": ("motor_field", "mirror"),
                  "fig13_mirror_summed": ("mirror", "distributed", "canonical")}


def annotation_lines(result, metrics):
    """One text line per metric: ``name: value (baseline mean [lo, hi], p) -> verdict``."""
    out = []
    for name in (n for n in metrics if n in result):
        m = result[name]
        b = m["baseline"]
        base = (f"shuffled {b['mean']:.3f} [{b['lo']:.3f}, {b['hi']:.3f}], p {b['p']:.3f}"
                if b and b.get("mean") is not None else "no shuffle")
        out.append(f"{name}: {_fmt(m['value'])} ({base}) -> {m['verdict']}"
                   + ("" if m["value"] is not None else f" ({m['reason'][:90]})"))
    out.append(f"[mirrorbot analyse: {result['model']}/{result['config']}, "
               f"eval seed {result['eval_seed']}, "
               f"{result['episodes']} episodes/word, {result['n_shuffles']} shuffles]")
    return out


def annotate_figures(result, fig_dir):
    """Write ``<figure>_numbers.png`` beside each of ``fig_dir``'s figures of this model.

    Returns
    -------
    list of written paths.
    """
    from .figures import annotate_png
    written = []
    for stem, metrics in FIGURE_METRICS.items():
        path = os.path.join(fig_dir, f"{stem}_{result['model']}.png")
        if os.path.exists(path):
            written.append(annotate_png(path, annotation_lines(result, metrics),
                                        path[:-4] + "_numbers.png"))
    return written


def _summary_line(r):
    parts = [f"{r['model']}/{r['config']} seed {r['train_seed']}"]
    for name in (n for n in METRICS if n in r):
        m = r[name]
        parts.append(f"{name} {_fmt(m['value'])} ({m['verdict']})")
    return "; ".join(parts)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="mirrorbot analyse", description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", help="a .npz written by 'mirrorbot train'")
    ap.add_argument("--episodes", type=int, default=20, help="test episodes per word (default 20)")
    ap.add_argument("--seed", type=seed_arg, default=1,
                    help="seed of the test stream and the shuffles (default 1)")
    ap.add_argument("--shuffles", type=int, default=200,
                    help="shuffles per baseline (default 200; "
                    f"mirror overlap at most {MIRROR_MAX_SHUFFLES})")
    ap.add_argument("--json", action="store_true", help="print the full JSON object")
    ap.add_argument("--out", help="also write the JSON to this file")
    ap.add_argument("--annotate", metavar="DIR",
                    help="also write <figure>_numbers.png beside this model's figures in DIR "
                         "(a 'mirrorbot figures --out' directory)")
    ap.add_argument("--summarise", nargs="+", metavar="JSON",
                    help="instead: a markdown table over several 'analyse --out' files")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override an inference-time option of the loaded model (JSON value), "
                         "as 'mirrorbot evaluate --set'; e.g. --set candidate_readout='\"union\"'")
    args = ap.parse_args(argv)
    if args.summarise:
        try:
            rs = [_load_result(p) for p in args.summarise]
        except ValueError as exc:
            print(f"mirrorbot analyse: {exc}", file=sys.stderr)
            return 2
        print(summarise(rs))
        return 0
    if not args.weights:
        ap.error("--weights is required (or --summarise)")
    if args.episodes <= 0 or args.shuffles <= 0:
        ap.error("--episodes and --shuffles must be positive")
    from .cliargs import parse_overrides
    try:                                # before the analysis, which they would lose
        overrides = parse_overrides(args.set)
        if args.out:
            check_output(args.out)
        if args.annotate:
            if not os.path.isdir(args.annotate):
                raise ValueError(f"--annotate {args.annotate}: no such directory (expected "
                                 "the --out folder of 'mirrorbot figures')")
            check_output(args.annotate, "--annotate", directory=True)
    except ValueError as exc:
        ap.error(str(exc))
    from .evaluate import apply_inference_options
    from .models import load_model
    try:
        model = load_model(args.weights)
        apply_inference_options(model, overrides)
    except (ValueError, FileNotFoundError) as exc:
        print(f"mirrorbot analyse: {exc}", file=sys.stderr)
        return 2
    r = analyse(model, episodes=args.episodes, seed=args.seed, n_shuffles=args.shuffles)
    r["weights"], r["set"] = args.weights, overrides
    if args.out:
        with open(args.out, "w") as f:
            json.dump(r, f, indent=1)
    if args.annotate:
        for p in annotate_figures(r, args.annotate):
            print(f"wrote {p}", file=sys.stderr)
    if args.json:
        print(json.dumps(r, indent=1))
        print(_summary_line(r), file=sys.stderr)
    else:
        print(_summary_line(r))
    return 0
