# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The student's two models (paper sections 5.1-5.3) and the 'hm-pick' HM area alone.

* :class:`SingleLayerStudent` -- the single-layer associator of Fig. 5a: one
  16 x 48 hidden area over z = [vision 96 | motor 4 | language 80], trained by
  the wake-sleep algorithm with a winner-take-all Gaussian envelope.
* :class:`HierarchicalStudent` -- Fig. 5b: an HM area (32 x 32, sparse transfer)
  over [vision | motor], then a 24 x 24 SOM over [language | HM activation].
* :class:`HMAreaStudent` -- the HM area alone, trained on 'pick' only (the
  paper's first hierarchical experiment, self-imitation).

Every model has two configurations: ``"paper"`` (every printed rule and
parameter) and ``"best"`` (the paper plus named, separately switchable
deviations, see docs/models.md); any hyperparameter can be overridden by
keyword.  Estimators follow scikit-learn conventions: ``__init__`` only stores
hyperparameters, learned state ends in ``_``, one ``np.random.default_rng(seed)``
per object.

Estimator conventions (scikit-learn / MiniSom style):

* ``__init__`` lists every hyperparameter as a keyword; each defaults to
  :data:`CONFIG_DEFAULT`, i.e. the class's ``PAPER`` value, or its ``BEST`` value with
  ``config="best"`` (the dicts are the only source of the values).  ``get_params()``
  returns them all, ``set_params(**kw)`` changes them, ``model.params`` is a live view.
* The values are checked against the declarative table :data:`RULES`
  (``mirrorbot_sim.constraints``) when the model is initialised: on the first ``fit`` /
  ``partial_fit`` / ``learn_block``, and by ``load_model`` and ``set_params``.
* Learning: ``learn_block(Z, motor_changed)`` (online, any block length),
  ``partial_fit`` (one step), ``fit`` (a dataset).  The hierarchical model is composed of
  an :class:`HMArea` and a :class:`SOMArea` (Fig. 5b); 'hm-pick' uses the HMArea alone.
* ``save`` writes everything training depends on (weights, step count, generator
  state), atomically, so a saved and re-loaded model resumes bit-identically.

The module imports no ROS.
"""
from __future__ import annotations

import copy
import hashlib
import json
import os
import tempfile
import warnings
from collections.abc import MutableMapping

import numpy as np

from mirrorbot_sim.constraints import Rule, check, rule_table

from . import kernels as _ref_kernels
from .codes import (  # noqa: F401  (WORDS and the sizes are re-exported for the callers)
    INPUT_SIZE, LANGUAGE, LANGUAGE_SIZE, MOTOR, MOTOR_SIZE, VISION, VISION_SIZE, WORDS,
)
from . import practice
from .practice import VALIDATION_SEED_OFFSET, practice_success

#: Version of the weight-file format and of the learning code that writes it.
CODE_VERSION = 1

# The code sizes, slices and words have one source: codes.py (and behaviours.WORDS).
V, M, L = VISION, MOTOR, LANGUAGE
INPUT_LAYOUT = {"vision": [V.start, V.stop], "motor": [M.start, M.stop],
                "language": [L.start, L.stop]}


# --------------------------------------------------------------------------- helpers
def get_kernels(backend):
    """The kernel module for ``backend`` in {"auto", "reference", "fast"}."""
    if backend == "reference":
        return _ref_kernels
    if backend in ("auto", "fast"):
        try:
            from . import kernels_fast
            return kernels_fast
        except ImportError as exc:
            if backend == "fast":
                raise ValueError(
                    f"backend='fast' requested but kernels_fast is unavailable: {exc}")
            # the results agree to float rounding, not bit for bit, and the reference is
            # about ten times slower: say so (once per process, the warnings filter's default)
            warnings.warn(f"kernels_fast is unavailable ({_one_line(exc)}): backend 'auto' "
                          "uses the NumPy reference kernels", RuntimeWarning, stacklevel=2)
            return _ref_kernels
    raise ValueError(f"backend must be 'auto', 'reference' or 'fast', got {backend!r}")


def rate_schedule(start, n, total, base, anneal_fraction):
    """Per-step factor of the learning rates: 1, then linearly to 0 at the end (section 5.3).

    The factor falls over the last ``anneal_fraction`` of ``total`` steps.

    Returns
    -------
    ndarray float64, shape (n,)  -- ``base`` times the factor for steps ``start .. start+n-1``.
    """
    t = np.arange(start, start + n, dtype=np.float64)
    if anneal_fraction <= 0:
        return np.full(n, float(base))
    tail = anneal_fraction * total
    f = np.clip((total - t) / tail, 0.0, 1.0)
    return base * f


def envelope_matrix(grid_shape, sigma, trunc):
    """All winner envelopes at once, shape (H, H).

    Column ``k`` is ``kernels.envelope(grid, k)``.
    """
    r, c = _ref_kernels.grid_coords(grid_shape)
    d2 = (r[:, None] - r[None, :]) ** 2 + (c[:, None] - c[None, :]) ** 2
    g = np.exp(-d2 / (2.0 * float(sigma) ** 2))
    g[g < trunc] = 0.0
    return g.astype(np.float32)


def word_codes():
    """Language codes of the three words, shape (3, 80) float32."""
    from .codes import language_code
    return np.stack([np.asarray(language_code(w), dtype=np.float32) for w in WORDS])


def encode_demos(demos, n_steps=None):
    """Turn a demonstration dict (as ``sequencer.demonstrations``) into input vectors.

    Parameters
    ----------
    demos : dict
        ``pose`` (n, 3), ``action`` (n,), ``word`` (n,) str, ``motor_changed`` (n,) bool.
    n_steps : int, optional
        Use only the first ``n_steps`` steps.

    Returns
    -------
    Z : ndarray float32, shape (n, 180)
    motor_changed : ndarray bool, shape (n,)
    """
    from .codes import encode
    for key in ("pose", "action", "word"):
        if key not in demos:
            raise ValueError(f"demonstrations lack the {key!r} array (got keys {sorted(demos)})")
    pose = np.asarray(demos["pose"], dtype=float)
    n = len(pose) if n_steps is None else int(n_steps)
    if n > len(pose) or n <= 0:
        raise ValueError(f"n_steps={n_steps} but the demonstrations hold {len(pose)} steps")
    pose = pose[:n]
    action = np.asarray(demos["action"])[:n]
    word = np.asarray(demos["word"])[:n]
    if "motor_changed" in demos:
        changed = np.asarray(demos["motor_changed"], dtype=bool)[:n]
    else:
        changed = np.r_[False, action[1:] != action[:-1]]
    Z = encode(pose, action.astype(int), word) if n else np.zeros((0, INPUT_SIZE), np.float32)
    return Z, changed


def vision_batch(poses):
    """Vision codes of many world poses, shape (n, 96) float32 (cached per pose bin)."""
    from .codes import vision_code_world
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(poses) == 0:
        return np.zeros((0, VISION_SIZE), np.float32)
    return np.asarray(vision_code_world(poses), dtype=np.float32).reshape(-1, VISION_SIZE)


def _check_vec(name, a, size, batch):
    a = np.asarray(a, dtype=np.float32)
    if batch:
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != size:
            raise ValueError(f"{name} must have shape (N, {size}), got {a.shape}")
    elif a.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite values")
    return a


def decode_word(activation80):
    """Nearest word to a language activation, via ``codes.decode_word``."""
    from .codes import decode_word as _dw
    return _dw(np.asarray(activation80, dtype=float))


def nearest_of(distances):
    """Each row's least distance over several areas' units: (area index (N,), unit (N,)).

    ``distances``: an iterable of arrays (N, K_a), one per area, each ranking its units as
    that area's winner rule does.  A unit of a later area answers only where it is strictly
    nearer, so the first area wins ties (the union read-outs: single `best`'s layers,
    ``candidate_readout="union"``; ``scripts/probe_som_union.py``'s SOM maps).
    """
    best = at = k = None
    for i, d in enumerate(distances):
        km = np.argmin(d, axis=1)
        dm = d[np.arange(len(km)), km]
        if best is None:
            best, at, k = dm, np.zeros(len(km), np.intp), km
        else:
            nearer = dm < best
            best = np.where(nearer, dm, best)
            at = np.where(nearer, i, at)
            k = np.where(nearer, km, k)
    return at, k


def gather_of(at, k, reads):
    """Each row's read-out from its area: row i is ``reads[at[i]]([k[i]])``, shape (N, D).

    ``at``, ``k``: as :func:`nearest_of` returns them; ``reads``: per area, a function from
    units (n,) to their read-outs (n, D).  Each area reads only the rows it answers.
    """
    out = None
    for i, read in enumerate(reads):
        rows = np.flatnonzero(at == i)
        part = read(k[rows])
        if out is None:
            out = np.empty((len(k), part.shape[1]), part.dtype)
        out[rows] = part
    return out


def grid_shape_of(model, area="hidden"):
    """(rows, cols) of the model's hidden/HM area (``area="hidden"``) or SOM area."""
    key = "som_grid" if area == "som" else "grid_shape"
    return tuple(int(v) for v in model.params[key])


def language_weights(model):
    """The weights from a trained student's area to the 80 language units (Fig. 8).

    Single layer: W^td's language rows on the hidden area. Hierarchical: the SOM weights'
    language part, on the SOM area (the model has no W^td from language; the SOM winner's
    weights are its language read-out, section 7).

    Returns
    -------
    weights : ndarray (80, K) float64 ; shape : (rows, cols) ; area : str
    """
    if model.MODEL == "single":
        return np.asarray(model.w_td_[L], np.float64), grid_shape_of(model), "hidden area"
    return (np.asarray(model.w_som_[:, :LANGUAGE_SIZE], np.float64).T,
            grid_shape_of(model, "som"), "SOM area")


# --------------------------------------------------------------------------- hyperparameter rules
#: Candidate k >= 1 of a single layer with ``candidates`` > 1 is seeded seed + this * k: the
#: layer a trainer run with that seed would learn on the same stream (docs/models.md).
CANDIDATE_SEED_STEP = 1000
#: The hierarchical model's SOM read-outs: the three that answer, in the order the
#: 'practised' read-out prefers them on a tie, then 'practised' itself.
SOM_ANSWERS = ("kept", "union", "mean")
SOM_READOUTS = (*SOM_ANSWERS, "practised")

#: Every hyperparameter of every model, declared once (see ``mirrorbot_sim.constraints``).
#: A class's ``CONSTRAINTS`` are the rules of its own names.  They are checked when the
#: model is initialised -- on the first ``fit`` / ``partial_fit`` / ``learn_block`` (the
#: scikit-learn convention) -- and by ``load_model`` and ``set_params``; ``__init__`` checks
#: only ``config`` and that every keyword is known.  The descriptions make the
#: ``Parameters`` section of each model's docstring.
RULES = rule_table((
    Rule("config", str, choices=("paper", "best"),
         description="Which default set the other hyperparameters take: PAPER (every printed "
                     "rule and value) or PAPER updated by BEST (docs/models.md)."),
    Rule("seed", int, low=0, allow_none=True,
         description="Seed of the model's own generator rng_."),
    Rule("total_steps", int, low=1,
         description="Training length the rate schedule refers to (the HM area's, hierarchical)."),
    Rule("backend", str, choices=("auto", "reference", "fast"),
         description="Kernels: NumPy reference or Numba fast ('auto': fast when available)."),
    Rule("grid_shape", int, low=1, shape=2,
         description="Hidden (HM) area rows, cols (section 5.2)."),
    Rule("eta", float, low=0, low_open=True, description="Wake (top-down) rate eta of Eq. (1)."),
    Rule("eps", float, low=0, low_open=True,
         description="Sleep (bottom-up) rate epsilon of Eq. (2)."),
    Rule("motor_boost", float, low=0, description="Factor of eta at a step where the teacher's "
                                                  "motor unit changed (section 5.3)."),
    Rule("anneal_fraction", float, low=0, high=1,
         description="Both rates fall linearly to 0 over this last fraction of total_steps."),
    Rule("sigma_wake", float, low=0, low_open=True,
         description="Width (grid units) of the wake / sleep winner envelope r^c (not printed)."),
    Rule("sigma_sleep", float, low=0, low_open=True,
         description="Width of the Gaussian under which the sleep blob r^r is binary "
                     "(not printed)."),
    Rule("trunc", float, low=0, high=1, high_open=True,
         description="Envelope window: r^c is set to 0 below it (docs/performance.md)."),
    Rule("eq2_sign", str, choices=("corrected", "printed"),
         description="'corrected': eps r~ (z^r - w); "
                     "'printed': Eq. (2) as printed, eps (w - z^r) r~ (in an HM area "
                     "its decay stays a decay; not with eq2_rule='delta')."),
    Rule("init_td", float, low=0, description="W^td starts uniform in [0, init_td)."),
    Rule("init_bu", float, low=0, description="HM W^bu starts uniform in [0, init_bu)."),
    Rule("modality_weights", float, low=0, low_open=True, shape=3,
         description="Scale of (vision, motor, language) in z; read-outs are divided back."),
    Rule("winner_rule", str, choices=("dot", "dot_present", "reconstruction"),
         description="Test-time winner: largest W^bu z; largest W^bu z with each row at unit "
                     "length over the present modalities ('dot_present'); or smallest "
                     "reconstruction error on the present modalities."),
    Rule("sigma_wake_start", float, low=0, low_open=True, allow_none=True,
         description="Anneal the wake envelope from this width to sigma_wake (None: fixed)."),
    Rule("recovery", float, low=0, high=1, high_open=True,
         description="Probability of an injected random action per step in the training loop "
                     "(recovery demonstrations; used by the trainer)."),
    Rule("recovery_run", float, low=1,
         description="Mean length of each recovery perturbation: the injected action repeats "
                     "for a geometric number of steps, so the teacher also demonstrates from "
                     "far off its path, walls included (1: single steps; used by the trainer)."),
    Rule("init_from_data", bool, description="Start every hidden unit as a random training input "
                                             "(fit only)."),
    Rule("init_block", int, low=1,
         description="With init_from_data, length (steps) of the stream's first learned block, "
                     "which the units are drawn from (online and offline alike); a larger "
                     "layer needs a longer one for its condensed set."),
    Rule("init_order", str, choices=("random", "principal"),
         description="With init_from_data, where the units' inputs sit on the grid: as drawn, "
                     "or in the order of their first two principal components (Kohonen's "
                     "linear initialisation: grid neighbours start alike)."),
    Rule("init_selection", str, choices=("random", "condensed"),
         description="With init_from_data, which inputs the units start as: drawn at random, or "
                     "Hart's condensed nearest-neighbour set of the first block (the inputs the "
                     "performance read-out needs to act as the teacher did), filled at random."),
    Rule("no_turn_reversal", bool,
         description="Controller: continue a turn rather than undo it."),
    Rule("cycle_escape", bool,
         description="Controller: at a revisited state try an untried action."),
    Rule("motor_readout", str, choices=("argmax", "sample"),
         description="Which motor unit is executed: the strongest, or one drawn with "
                     "probability proportional to the (rectified) motor activations, the "
                     "motor units read as binary stochastic units of which one is on (5.2, "
                     "5.3); memoryless either way."),
    Rule("beta", float, low=0, low_open=True,
         description="Slope beta of the HM transfer "
                     "r^s = e^(beta r^l) / (e^(beta r^l) + n) (5.3)."),
    Rule("n", float, low=0, low_open=True, description="Sparseness n of the HM transfer (5.3)."),
    Rule("decay", float, low=0, description="HM weight decay added to Eqs. (1) and (2) (5.3)."),
    Rule("decay_mode", str, choices=("inside", "outside", "gated"),
         description="Decay inside the rate product, eta (... - decay w), outside it, or "
                     "'gated': inside the activity product too, eta r_j (... - decay w)."),
    Rule("bu_norm", float, low=0, low_open=True, allow_none=True,
         description="Rescale HM W^bu rows to this length every norm_every steps (None: off)."),
    Rule("norm_every", int, low=1,
         description="Chunk length (steps) of bu_norm and target_activity."),
    Rule("target_activity", float, low=0, high=1, low_open=True, high_open=True, allow_none=True,
         description="Adapt the HM n per chunk so the mean activity is this (None: fixed n)."),
    Rule("eq2_rule", str, choices=_ref_kernels.EQ2_RULES,
         description="HM reading of Eq. (2): 'toward' moves W^bu rows toward the dream z^r "
                     "(r~ (z^r - w)); 'delta' is the wake-sleep delta rule (r^r - r~) z^r, the "
                     "recognition weights learn to reproduce the dream's hidden code."),
    Rule("som_grid", int, low=1, shape=2, description="SOM area rows, cols (section 5.2)."),
    Rule("som_alpha", float, low=0, high=1, low_open=True, description="SOM rate alpha (5.3)."),
    Rule("som_sigma", float, low=0, low_open=True, shape=3,
         description="SOM neighbourhood widths: start, end of the coarse phase, end of the fine "
                     "phase (12 -> 0.1 -> 0.01, section 5.3)."),
    Rule("som_coarse_fraction", float, low=0, high=1,
         description="Fraction of the SOM steps spent on the coarse phase."),
    Rule("som_trunc", float, low=0, high=1, high_open=True,
         description="SOM neighbourhood window: T_kk' set to 0 below it."),
    Rule("som_steps", int, low=1, allow_none=True,
         description="SOM training steps, at most total_steps (None: total_steps)."),
    Rule("som_init", float, low=0, description="W^som starts uniform in [0, som_init)."),
    Rule("som_language_weight", float, low=0, low_open=True,
         description="Scale of the language part of the SOM input."),
    Rule("som_mask_omitted", bool,
         description="The SOM winner ignores the omitted part instead of matching zeros."),
    Rule("som_maps", int, low=1,
         description="SOM maps learned side by side on the same blocks (map 0 from rng_, "
                     "map k >= 1 from default_rng(k)); with more than one, when the SOM "
                     "schedule ends the model keeps the map with the highest mean network-only "
                     "success in its own practice (som_validation_episodes closed-loop episodes "
                     f"per word from the validation seed {VALIDATION_SEED_OFFSET} + seed) and "
                     "stores the others."),
    Rule("som_validation_episodes", int, low=1,
         description="With som_maps > 1: practice episodes per word in each map's validation."),
    Rule("som_stagger", float, low=0, high=1, high_open=True,
         description="With som_maps > 1, where each map starts on the SOM stream: map k at "
                     "SOM step k * som_stagger * som_total_steps, with a schedule of its own "
                     "over the SOM steps left from there (0: every map at step 0, on the same "
                     "blocks). Staggered maps unfold on different stretches of the stream, so "
                     "they do not come out as one map; (som_maps - 1) * som_stagger < 1."),
    Rule("som_readout", str, choices=SOM_READOUTS,
         description="With som_maps > 1, which SOM units answer (recognise, perform): the kept "
                     "map's ('kept'), every map's ('union': the unit nearest to the SOM input "
                     "over all maps, as each map ranks its units, the kept map's on a tie), "
                     "every map's winner together ('mean': their language or HM patterns "
                     "averaged, so the motor is the mean of the maps' motors), or whichever of "
                     "those three did best in the practice that chose the map ('practised': "
                     "highest mean network-only success, the earlier of kept, union, mean on a "
                     "tie). The maps learn with their own winners either way; the kept map's "
                     "winner is the SOM activation."),
    Rule("candidates", int, low=1,
         description="Single layers learned side by side on the same blocks (candidate 0 from "
                     "rng_, candidate k >= 1 a layer seeded seed + "
                     f"{CANDIDATE_SEED_STEP} k: units, data initialisation and sleep "
                     "centres of its own); with more than one, when total_steps are learned the "
                     "model keeps the layer with the highest mean network-only success in its "
                     "own practice (candidate_validation_episodes closed-loop episodes per word "
                     f"from the validation seed {VALIDATION_SEED_OFFSET} + seed) and stores "
                     "the others."),
    Rule("candidate_validation_episodes", int, low=1,
         description="With candidates > 1: practice episodes per word in each layer's "
                     "validation."),
    Rule("candidate_start", str, choices=("first", "staggered"),
         description="With candidates > 1, where each layer starts on the stream: every one "
                     "at step 0 ('first'), or layer k at step k * init_block ('staggered': "
                     "with init_from_data its units come from the init_block steps there, and "
                     "it learns the total_steps - k * init_block steps from there on; a run too "
                     "short for the last layer to start starts them all at step 0), so the "
                     "layers start from different stretches of the demonstrations."),
    Rule("candidate_readout", str, choices=("kept", "union"),
         description="With candidates > 1, which units answer (recognise, perform): the kept "
                     "layer's ('kept'), or every layer's that has learned ('union': the "
                     "winner is the unit nearest to the input over all layers, by "
                     "winner_rule, and the omitted part is read from its W^td). Each layer "
                     "learns with its own winner either way; the kept layer's map is the "
                     "hidden activation."),
    Rule("som_key", bool,
         description="Performing, the SOM winner is matched on each unit's key -- the mean "
                     "motor-omitted HM code of the inputs it won in the fine phase -- instead "
                     "of its HM weights, learned with the motor input present."),
    Rule("omitted_readout", bool,
         description="'hm-pick' performs through a read-out learned from the motor-omitted "
                     "HM code (Eq. 1's delta rule, signed, no decay; always learned) instead "
                     "of W^td's motor rows, learned with the motor input present."),
))

#: The hyperparameters every model has besides its PAPER ones, and their defaults.
COMMON = {"config": "paper", "seed": 0, "total_steps": 500_000, "backend": "auto"}


def _constraints(names):
    """The rules of ``names``, in that order (a new hyperparameter needs a rule in RULES)."""
    missing = [k for k in names if k not in RULES]
    if missing:
        raise RuntimeError(f"hyperparameter(s) {missing} have no rule in models.RULES")
    return tuple(RULES[k] for k in names)


class _ConfigDefault:
    """Default of every hyperparameter keyword: the value of the chosen ``config``."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self):
        return "CONFIG_DEFAULT"

    def __reduce__(self):
        return (_ConfigDefault, ())


#: Sentinel default of the hyperparameter keywords: take the value from PAPER, or from BEST
#: with ``config="best"``.
CONFIG_DEFAULT = _ConfigDefault()


def _parameters_doc(cls):
    """numpydoc ``Parameters`` of ``cls``: each name, its rule, its defaults, its description."""
    import textwrap
    lines = ["Parameters", "----------"]
    for name in (*COMMON, *cls.PAPER):
        r = RULES[name]
        if name == "total_steps":
            best = cls.TOTAL_STEPS["best"]
            default = repr(cls.TOTAL_STEPS["paper"]) + (
                f" ('best': {best!r})" if best != cls.TOTAL_STEPS["paper"] else "")
        elif name in COMMON:
            default = repr(COMMON[name])
        else:
            default = repr(cls.PAPER[name])
            if name in cls.BEST and cls.BEST[name] != cls.PAPER[name]:
                default += f" ('best': {cls.BEST[name]!r})"
        lines.append(f"{name} : {r.expected()}, default {default}")
        lines += textwrap.wrap(r.description, 84, initial_indent="    ", subsequent_indent="    ")
    return "\n    ".join(lines)


def _document(cls):
    """Class decorator: fill the ``<<parameters>>`` line of the docstring from RULES/PAPER/BEST."""
    if cls.__doc__:
        cls.__doc__ = cls.__doc__.replace("<<parameters>>", _parameters_doc(cls))
    return cls


class _ParamsView(MutableMapping):
    """``model.params``: the hyperparameters as a live mapping over the model's attributes.

    All hyperparameters but config, seed, total_steps, backend; assignment goes through
    ``set_params``.
    """

    __slots__ = ("_owner",)

    def __init__(self, owner):
        self._owner = owner

    def __getitem__(self, k):
        if k not in self._owner.PAPER:
            raise KeyError(k)
        return getattr(self._owner, k)

    def __setitem__(self, k, v):
        self._owner.set_params(**{k: v})

    def __delitem__(self, k):
        raise TypeError("a hyperparameter cannot be deleted")

    def __iter__(self):
        return iter(self._owner.PAPER)

    def __len__(self):
        return len(self._owner.PAPER)

    def __repr__(self):
        return repr(dict(self))


def _draw(motor, rng):
    """The motor unit to execute: the strongest, or (``rng`` given) one drawn in proportion.

    Negative activations count as zero; with no positive activation the strongest is taken.
    """
    p = np.clip(np.asarray(motor, dtype=np.float64), 0.0, None)
    if rng is None or p.sum() <= 0.0:
        return int(np.argmax(motor))
    return int(rng.choice(len(p), p=p / p.sum()))


def _choose(motor, previous_action, no_turn_reversal, rng=None):
    a = _draw(motor, rng)
    # turn right = 2, turn left = 3: a right-left-right... 2-cycle is absorbing
    if no_turn_reversal and previous_action in (2, 3) and a in (2, 3) and a != previous_action:
        a = int(previous_action)
    return a


#: The controller memories of :class:`ActionMemory` (the options with an action history):
#: switched off for every network-only figure and by ``new_memory(network_only=True)``.
MEMORY_OPTIONS = ("no_turn_reversal", "cycle_escape")


class ActionMemory:
    """Episodic memory of the closed-loop controller: what the student did, where.

    One object per performed behaviour (start a new one with each word).  The network maps
    a perceived state to motor activations; this memory only decides which motor unit is
    executed, and only when the state has been seen before in this episode:

    * ``no_turn_reversal``: a turn that would undo the previous action's turn is replaced by
      continuing it (breaks the absorbing right/left 2-cycle).
    * ``cycle_escape``: the arena is deterministic, so returning to a perceived state and
      repeating the action taken there repeats the whole loop until the step cap.  At a
      revisited state the strongest motor unit *not yet tried there* is executed instead
      (all tried: they are cycled through in order of strength).

    It also carries the episode's random stream for ``motor_readout="sample"`` (the network's
    read-out, not a memory: each step's unit is drawn from that step's activations alone).

    Parameters
    ----------
    no_turn_reversal, cycle_escape : bool
    motor_readout : {'argmax', 'sample'}
    seed : int, sequence of int or None
        Seed of the sampled read-out's generator (None: fresh entropy).
    """

    def __init__(self, no_turn_reversal=False, cycle_escape=False, motor_readout="argmax",
                 seed=None):
        self.no_turn_reversal = bool(no_turn_reversal)
        self.cycle_escape = bool(cycle_escape)
        RULES["motor_readout"].check(motor_readout, "ActionMemory")
        self.motor_readout = motor_readout
        self.rng_ = np.random.default_rng(seed) if motor_readout == "sample" else None
        self.previous_action = None
        self.tried_ = {}             # perceived state (vision code bytes) -> actions taken there

    @property
    def controller_on(self):
        """Whether any controller memory (:data:`MEMORY_OPTIONS`) is on (False: network only)."""
        return any(getattr(self, k) for k in MEMORY_OPTIONS)

    def choose(self, motor, vision):
        """Action to execute for motor activations ``motor`` (4,) in state ``vision`` (96,)."""
        motor = np.asarray(motor, dtype=np.float64)
        a = _choose(motor, self.previous_action, self.no_turn_reversal, self.rng_)
        if self.cycle_escape:
            # rounded: a full turn in place comes back to theta + 2 pi, equal only to rounding
            key = np.round(np.asarray(vision, dtype=np.float64), 4).tobytes()
            tried = self.tried_.setdefault(key, [])
            if tried:
                order = [int(i) for i in np.argsort(-motor, kind="stable")]
                fresh = [i for i in order if i not in tried]
                a = fresh[0] if fresh else order[len(tried) % len(order)]
            tried.append(a)
        self.previous_action = a
        return a


def _execute(motor, vision, memory):
    """The action executed for motor activations (4,).

    The strongest unit, or the :class:`ActionMemory`'s choice (its controller options and
    read-out) when there is one.
    """
    return int(np.argmax(motor)) if memory is None else memory.choose(motor, vision)


def _blocks(n, leading, size):
    """``(start, end)`` of ``n`` steps: the ``leading`` blocks' lengths, then ``size`` each."""
    s, lengths = 0, list(leading)
    while s < n:
        e = min(n, s + (lengths.pop(0) if lengths else size))
        yield s, e
        s = e


def condensed_set(X, y, n, sweeps=5):
    """Hart's condensed nearest-neighbour set of the rows of ``X``: at most ``n`` row indices.

    Hart's rule (1968) passes over the rows in order and keeps a row whenever its nearest
    kept row (Euclidean) has another label, until a pass keeps nothing (at most ``sweeps``
    passes) or ``n`` rows are kept.  When it ends by a pass that keeps nothing, 1-NN over
    the kept rows gives every row its own label.

    Parameters
    ----------
    X : ndarray, shape (N, D)
    y : ndarray of int, shape (N,)
    n : int
        Budget, 0 < n <= N.

    Returns
    -------
    list of int -- the kept rows, in the order they were kept (row 0 first).
    """
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y)
    N = len(X)
    if not 0 < n <= N or len(y) != N:
        raise ValueError(f"condensed_selection needs 0 < n <= {N} rows and one label per row, "
                         f"got n={n} and {len(y)} labels")
    keep = [0]
    dist = ((X - X[0]) ** 2).sum(axis=1)            # each row's distance to its nearest kept row
    label = np.full(N, y[0])                         # and that row's label
    for _ in range(sweeps):
        kept_before = len(keep)
        for i in range(N):
            if len(keep) >= n:
                return keep
            if label[i] != y[i]:
                keep.append(i)
                d = ((X - X[i]) ** 2).sum(axis=1)
                closer = d < dist
                dist[closer], label[closer] = d[closer], y[i]
        if len(keep) == kept_before:
            break
    return keep


def condensed_selection(X, y, n, rng, groups=None, sweeps=5):
    """``n`` distinct row indices of ``X``: :func:`condensed_set`, filled with random rows.

    Why: a 1-NN read-out over a fixed number of prototypes decides well only if its
    prototypes sit where the labels change; random rows sit where the data are dense.

    Parameters
    ----------
    X : ndarray, shape (N, D) ; y : ndarray of int, shape (N,) ; n : int, 0 < n <= N
    rng : numpy.random.Generator
        Draws the random fill (rows not kept) and the order of the result.
    groups : ndarray, shape (N,), optional
        Condense each group's rows on their own (a row's nearest prototype is one of its
        group: the word, for the performance read-out).  When the groups' sets exceed ``n``
        together, each keeps its first rows in proportion to its set's size.

    Returns
    -------
    ndarray of int, shape (n,)
    """
    if groups is None:
        keep = condensed_set(X, y, n, sweeps)
    else:
        groups = np.asarray(groups)
        if len(groups) != len(X):
            raise ValueError(f"condensed_selection needs one group per row, got {len(groups)} "
                             f"for {len(X)} rows")
        sets = []
        for g in dict.fromkeys(groups.tolist()):            # the groups in order of appearance
            rows = np.flatnonzero(groups == g)
            sets.append(rows[condensed_set(X[rows], y[rows], len(rows), sweeps)])
        total = sum(len(k) for k in sets)
        if total > n:
            sets = [k[:(n * len(k)) // total] for k in sets]
        keep = np.concatenate(sets).tolist()
    rest = np.setdiff1d(np.arange(len(X)), keep)
    fill = rng.choice(rest, n - len(keep), replace=False)
    return rng.permutation(np.r_[np.asarray(keep, dtype=np.int64), fill])


def principal_axes(Xc, k, tol=1e-14, max_iter=100_000):
    """The first ``k`` principal axes of the centred rows ``Xc`` (N, D): array (k, D), unit rows.

    Power iteration with deflation on the covariance, every product elementwise and every
    sum by ``ndarray.sum`` (an order fixed by the array's shape), none by BLAS / LAPACK: a
    multi-threaded BLAS sums in an order that depends on its thread count (and its kernels
    on the CPU), and the SVD's last bits then differed between ``OMP_NUM_THREADS=1`` and
    ``2``, enough to swap two units on the grid and so train another model from the same
    seed and stream (twenty-third session).  Here the same inputs give the same axes
    whatever the threads.
    """
    Xc = np.asarray(Xc, dtype=np.float64)
    C = np.empty((Xc.shape[1], Xc.shape[1]))
    for i in range(Xc.shape[1]):
        C[i] = (Xc * Xc[:, i:i + 1]).sum(axis=0)
    axes = []
    for _ in range(min(k, C.shape[0])):
        v = np.full(C.shape[0], C.shape[0] ** -0.5)
        for _ in range(max_iter):
            w = (C * v[None, :]).sum(axis=1)
            norm = np.sqrt((w * w).sum())
            if norm == 0:
                break
            w = w / norm
            done = np.abs(w - v).max() < tol
            v = w
            if done:
                break
        axes.append(v)
        C = C - ((C * v[None, :]).sum(axis=1) * v).sum() * v[:, None] * v[None, :]
    return np.array(axes)


def principal_grid_order(X, grid_shape):
    """Lay the rows of ``X`` on a grid in the order of their first two principal components.

    Kohonen's linear initialisation of a map: the rows are sorted by the first component
    into ``cols`` bands of ``rows`` (the grid's long side carries the largest variance), and
    each band by the second component down its column, so that grid neighbours start with
    similar inputs.

    Parameters
    ----------
    X : ndarray, shape (rows * cols, D)
    grid_shape : (rows, cols)

    Returns
    -------
    ndarray of int, shape (rows * cols,) -- ``order[k]`` is the row of ``X`` for unit k
    (row-major: unit k sits at grid row ``k // cols``, column ``k % cols``).
    """
    R, C = (int(v) for v in grid_shape)
    X = np.asarray(X, dtype=np.float64)
    if X.shape[0] != R * C:
        raise ValueError(f"principal_grid_order needs {R * C} rows for a {R}x{C} grid, "
                         f"got {X.shape[0]}")
    Xc = X - X.mean(axis=0)
    vt = principal_axes(Xc, 2)
    # a component's sign is arbitrary: make its largest entry positive, and round, so that
    # every machine lays the units out alike
    vt = vt * np.sign(vt[np.arange(len(vt)), np.argmax(np.abs(vt), axis=1)])[:, None]
    pcs = np.round(np.stack([(Xc * v[None, :]).sum(axis=1) for v in vt], axis=1), 6)
    if pcs.shape[1] < 2:
        pcs = np.c_[pcs, np.zeros(len(pcs))]
    order = np.empty(R * C, dtype=np.int64)
    by_first = np.argsort(pcs[:, 0], kind="stable")
    for c in range(C):
        band = by_first[c * R:(c + 1) * R]
        order[np.arange(R) * C + c] = band[np.argsort(pcs[band, 1], kind="stable")]
    return order


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {o!r}")


def _check_block(Z, motor_changed):
    """``learn_block``'s inputs as ``(Z (T, 180) float32, motor_changed (T,) bool)``."""
    Z = np.asarray(Z, dtype=np.float32)
    if Z.ndim != 2 or Z.shape[1] != INPUT_SIZE:
        raise ValueError(f"Z must have shape (T, {INPUT_SIZE}), got {Z.shape}")
    if not np.all(np.isfinite(Z)):
        raise ValueError("Z contains non-finite values")
    changed = np.asarray(motor_changed, dtype=bool)
    if changed.shape != (len(Z),):
        raise ValueError(f"motor_changed must have shape ({len(Z)},), got {changed.shape}")
    return Z, changed


# --------------------------------------------------------------------------- base
class _StudentBase:
    """Shared machinery: hyperparameters, initialisation, block learning, save, read-outs."""

    MODEL = None          # name in the weight file
    PAPER = {}            # hyperparameters as printed
    BEST = {}             # overrides of the 'best' configuration
    #: default ``total_steps`` per config: the paper's "around 500000" unless measured better
    TOTAL_STEPS = {"paper": COMMON["total_steps"], "best": COMMON["total_steps"]}
    ARRAYS = ()           # learned arrays saved to .npz
    CONSTRAINTS = ()      # rules of COMMON + PAPER (RULES)

    def _set_hyperparameters(self, given):
        """``__init__``'s work: ``given`` is its ``locals()``.

        Resolves CONFIG_DEFAULT from PAPER / BEST, checks ``config`` and the names (the values are
        checked on initialisation).
        """
        given = {k: v for k, v in given.items() if k not in ("self", "__class__")}
        unknown = given.pop("unknown", {})
        owner = type(self).__name__
        RULES["config"].check(given["config"], owner)
        if unknown:
            raise ValueError(f"unknown hyperparameter(s) {sorted(unknown)} for {owner}; "
                             f"known: {sorted(self.PAPER)}")
        if set(given) != set(COMMON) | set(self.PAPER):
            raise TypeError(f"{owner}.__init__ keywords differ from COMMON + PAPER: "
                            f"{sorted(set(given) ^ (set(COMMON) | set(self.PAPER)))}")
        defaults = dict(self.PAPER)
        if given["config"] == "best":
            defaults.update(self.BEST)
        for k in COMMON:
            v = given[k]
            if k == "total_steps" and v is CONFIG_DEFAULT:
                v = self.TOTAL_STEPS[given["config"]]
            setattr(self, k, v)
        for k in self.PAPER:
            v = defaults[k] if given[k] is CONFIG_DEFAULT else given[k]
            setattr(self, k, RULES[k].normalise(v))

    # -- hyperparameters -------------------------------------------------------
    def get_params(self, deep=True):
        """All hyperparameters as a JSON-serialisable dict.

        ``config``, ``seed``, ``total_steps``, ``backend`` and the PAPER names;
        ``type(self)(**get_params())`` is a copy.
        """
        return {**{k: getattr(self, k) for k in COMMON},
                **{k: getattr(self, k) for k in self.PAPER}}

    @property
    def params(self):
        """The PAPER-named hyperparameters as a live mapping (assignment validates)."""
        return _ParamsView(self)

    def set_params(self, **params):
        """Change hyperparameters (validated now); returns self.

        ``config`` only chooses defaults at construction and cannot be changed.

        Changing one that shapes the learned arrays (``grid_shape``, ``som_grid``) after
        initialisation leaves arrays of the old shape: make a new model instead.
        """
        owner = type(self).__name__
        for k, v in params.items():
            if k == "config":
                raise ValueError(f"{owner}: config only chooses the defaults at construction; "
                                 f"make a new model (make_model(name, config=..., **overrides))")
            if k not in COMMON and k not in self.PAPER:
                raise ValueError(f"unknown hyperparameter {k!r} for {owner}; "
                                 f"known: {sorted(self.PAPER)}")
            v = RULES[k].normalise(v)
            RULES[k].check(v, owner)
            setattr(self, k, v)
        self.__dict__.pop("_proto", None)           # read-out cache of the single layer
        if "backend" in params and "_kernels" in self.__dict__:
            self._kernels = get_kernels(self.backend)
        return self

    def _validate(self):
        check(self.CONSTRAINTS, self.get_params(), type(self).__name__)
        self._kernels = get_kernels(self.backend)

    @property
    def n_training_steps(self):
        """Steps after which the model has learned all it will (HM + SOM, hierarchical)."""
        return int(self.total_steps)

    # -- initialisation --------------------------------------------------------
    def _initialise(self):
        """Once: validate the hyperparameters, create ``rng_`` and the initial weights."""
        if hasattr(self, "n_steps_seen_"):
            if not hasattr(self, "_kernels"):
                self._kernels = get_kernels(self.backend)
            return
        self._validate()
        self.rng_ = np.random.default_rng(self.seed)
        self._init_weights()
        self.n_steps_seen_ = 0

    def _check_fitted(self):
        if not hasattr(self, "n_steps_seen_"):
            raise ValueError(
                f"this {type(self).__name__} is not trained yet: call fit or partial_fit")
        if not hasattr(self, "_kernels"):
            self._kernels = get_kernels(self.backend)

    # -- input weighting (a 'best' option; identity in 'paper') ----------------
    def _weights_vector(self):
        w = np.ones(INPUT_SIZE, dtype=np.float32)
        vw, mw, lw = self.params.get("modality_weights", (1.0, 1.0, 1.0))
        w[V], w[M], w[L] = vw, mw, lw
        return w

    # -- training --------------------------------------------------------------
    def learn_block(self, Z, motor_changed):
        """Learn from ``T`` consecutive demonstration steps, in order (online learning).

        Initialises the model on first use (validation, ``rng_``, initial weights).  Each
        step is learned as by :meth:`partial_fit`; the 'best' options that act between
        ``norm_every``-step chunks of the HM area (``bu_norm``, ``target_activity``) count
        the chunks from the start of each block, so those results depend on the blocking
        (as on ``fit``'s ``chunk``).  The hierarchical model learns its HM area for the
        first ``total_steps`` steps and its SOM area (HM frozen) for the later ones.
        With ``init_from_data`` the first block (if it holds at least as many steps as
        there are hidden units) initialises the units from its steps: online and offline
        alike, the learner's first block (the ``init_block`` hyperparameter).

        Parameters
        ----------
        Z : array (T, 180) float32
            Steps ``[vision 96 | motor 4 | language 80]``.
        motor_changed : array (T,) bool
            The teacher's active motor unit changed at the step (wake rate boost).

        Returns
        -------
        self
        """
        Z, changed = _check_block(Z, motor_changed)
        self._initialise()
        if self.n_steps_seen_ == 0:
            self._init_from_block(Z)
        self._learn(Z, changed)
        # which kernels learned it: the reference and the fast ones agree to float rounding,
        # not bit for bit (saved with the weights)
        info = getattr(self, "training_", {})
        used = {*info.get("kernels", []), "reference" if self._kernels is _ref_kernels else "fast"}
        self.training_ = {**info, "kernels": sorted(used)}
        return self

    def _init_from_block(self, Z):
        """Hook: the first learned block may initialise the units from its steps."""

    def partial_fit(self, vision, motor, language, motor_changed=False):
        """Learn from one demonstration step (``learn_block`` of one step).

        Parameters
        ----------
        vision : array (96,)
        motor : array (4,)
        language : array (80,)
        motor_changed : bool
            The teacher's active motor unit changed at this step (5x wake rate).
        """
        z = np.concatenate([_check_vec("vision", vision, VISION_SIZE, False),
                            _check_vec("motor", motor, MOTOR_SIZE, False),
                            _check_vec("language", language, LANGUAGE_SIZE, False)])
        return self.learn_block(z[None, :], np.array([bool(motor_changed)]))

    def fit(self, demos, n_steps=None, progress=None, chunk=None):
        """Learn from a whole demonstration dataset (one pass, in order).

        Runs ``learn_block`` per ``chunk`` steps (default 5000; by default, with
        ``init_from_data``, the first block is ``init_block`` steps long if that is longer, as
        in the online learner; an explicit ``chunk`` cuts every block, the first too).

        Parameters
        ----------
        demos : dict of arrays as ``sequencer.demonstrations()``, or a tuple
            ``(Z (n, 180), motor_changed (n,))`` of already-encoded steps.
        n_steps : int, optional
            Use the first ``n_steps`` steps only.
        progress : callable, optional
            Called with the number of steps done after every chunk.
        """
        Z, changed = self._encoded(demos, n_steps)
        self._initialise()
        leading = ()
        if chunk is None:
            chunk = 5000
            leading = self.leading_blocks(chunk) if self.n_steps_seen_ == 0 else ()
        for s, e in _blocks(len(Z), leading, chunk):
            self.learn_block(Z[s:e], changed[s:e])
            if progress is not None:
                progress(e - s)
        return self

    def init_source(self, first):
        """What ``init_from_data`` draws the units from, the first block ``first`` steps long.

        Said in the weights' ``training_`` and by the student node.
        """
        return f"units drawn from the stream's first {first} steps"

    def leading_blocks(self, block):
        """Lengths of the stream's leading blocks when the later ones are ``block`` long.

        ``(first_block(block),)``; the online learner and ``fit`` both cut so.
        """
        return (self.first_block(block),)

    def first_block(self, block):
        """Length of the stream's first learned block when the later ones are ``block`` long.

        With ``init_from_data`` the units are drawn from that block, so it is at least
        ``init_block`` steps; otherwise it is ``block``. The online learner and ``fit``
        both cut the stream so.
        """
        if self.params.get("init_from_data"):
            return max(int(block), int(self.params["init_block"]))
        return int(block)

    @staticmethod
    def _encoded(demos, n_steps):
        """``(Z (n, 180) float32, motor_changed (n,) bool)`` of ``fit``'s ``demos``."""
        if not isinstance(demos, tuple):
            return encode_demos(demos, n_steps)
        Z, changed = demos
        Z = np.asarray(Z, dtype=np.float32)
        if Z.ndim != 2 or Z.shape[1] != INPUT_SIZE:
            raise ValueError(f"Z must have shape (n, {INPUT_SIZE}), got {Z.shape}")
        changed = np.asarray(changed, dtype=bool)
        if n_steps is not None:
            Z, changed = Z[:n_steps], changed[:n_steps]
        return Z, changed

    # -- convenience read-outs -------------------------------------------------
    def recognise_word(self, vision, motor):
        """Word recognised from one step of vision + motor: ``(word, confidence)``."""
        act = self.recognise(_check_vec("vision", vision, VISION_SIZE, False)[None],
                             _check_vec("motor", motor, MOTOR_SIZE, False)[None])[0]
        return decode_word(act)

    def new_memory(self, seed=None, motor_readout=None, network_only=False):
        """A fresh :class:`ActionMemory` for one performed behaviour, per this model's options.

        ``seed`` seeds the sampled read-out (``motor_readout="sample"``); None: fresh entropy.
        ``motor_readout``: this behaviour's read-out instead of the model's (None: the model's).
        ``network_only``: without the controller memories (``no_turn_reversal``,
        ``cycle_escape``) whatever the model's options, as every network-only figure runs.
        """
        memories = {k: not network_only and bool(self.params.get(k, False))
                    for k in MEMORY_OPTIONS}
        return ActionMemory(**memories, seed=seed,
                            motor_readout=motor_readout or self.params.get("motor_readout",
                                                                           "argmax"))

    def act(self, vision, word, memory=None):
        """Action (0..3) for one state and instruction word: the strongest motor unit.

        ``memory`` (from :meth:`new_memory`, one per episode) applies the controller options
        ``no_turn_reversal`` and ``cycle_escape`` (an action history; the paper notes history
        would disambiguate, section 7) and holds the random stream of ``motor_readout=
        "sample"``; without it the choice is memoryless and the strongest unit.
        """
        from .codes import language_code
        lang = np.asarray(language_code(word), dtype=np.float32)
        v = _check_vec("vision", vision, VISION_SIZE, False)
        return _execute(self.perform(v[None], lang[None])[0], v, memory)

    def choices(self):
        """What the learner chose among its draws, by its own practice: ``{name: dict}``.

        ``{"som_map_choice": ...}`` (hierarchical, ``som_maps`` > 1) or ``{"candidate_choice":
        ...}`` (single layer, ``candidates`` > 1) once made; ``{}`` otherwise.
        """
        return {}

    # -- persistence -----------------------------------------------------------
    def _other_generators(self):
        """Generators besides ``rng_`` that training draws from (saved with the weights)."""
        return []

    def _meta(self):
        return {"model": self.MODEL, "code_version": CODE_VERSION, "params": self.get_params(),
                "input_layout": INPUT_LAYOUT, "n_steps_seen": int(self.n_steps_seen_),
                "rng_state": self.rng_.bit_generator.state,
                "other_rng_states": [g.bit_generator.state for g in self._other_generators()],
                "shapes": {k: list(getattr(self, k).shape) for k in self.ARRAYS},
                # how it was trained (stream, blocks, what a config option became): a dict
                # the trainers fill in, saved as is
                "training": dict(getattr(self, "training_", {}))}

    def save(self, path):
        """Write weights, hyperparameters, step count and generator state to ``path`` (.npz).

        Everything training depends on is saved, so a loaded model fed the following steps
        in the same blocks ends bit-identical to one trained straight through.  Atomic: the
        file is written to a temporary file in the same directory, flushed and fsynced,
        renamed over ``path`` and the directory fsynced; if anything fails the previous
        ``path`` is left as it was.  Returns ``path``.
        """
        self._check_fitted()
        arrays = {k: np.ascontiguousarray(getattr(self, k)) for k in self.ARRAYS}
        meta = self._meta()
        meta["checksum"] = _checksum(arrays)
        path = os.fspath(path)
        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp_", suffix=".npz", dir=d)
        umask = os.umask(0)
        os.umask(umask)
        try:
            with os.fdopen(fd, "wb") as f:
                os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes 0600; a weight file is shareable
                np.savez(f, meta=np.array(json.dumps(meta, default=_json_default)), **arrays)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        _fsync_dir(d)
        return path


def _fsync_dir(d):
    """Make a rename in directory ``d`` durable (where the file system supports it)."""
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _checksum(arrays):
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _stacked_array(others, name, kept, what):
    """A model array: ``name`` of each draw in the model's list ``others``, stacked.

    Shape ``(len(others), *kept(model).shape)`` (``kept`` gives the kept draw's array, the
    shape of an empty stack); assigning puts one array back into each draw (and drops its
    cached read-out).  ``what`` names the draws in the error.  The other SOM maps
    (``som_maps``) and the other single layers (``candidates``) are saved so.
    """
    label = f"{others.rstrip('_')}_{name}"

    def get(self):
        draws = self.__dict__.get(others)
        if draws is None:
            raise AttributeError(label)
        if not draws:
            return np.zeros((0, *kept(self).shape), np.float32)
        return np.stack([getattr(d, name) for d in draws])

    def put(self, value):
        draws = self.__dict__[others]
        if len(value) != len(draws):
            raise ValueError(f"{label}: {len(value)} {what} given, the model has "
                             f"{len(draws)}")
        for d, v in zip(draws, value):
            setattr(d, name, np.ascontiguousarray(v, dtype=np.float32))
            d.__dict__.pop("_proto", None)
    return property(get, put, doc=f"``{others}``' ``{name}`` stacked, (draws - 1, ...)")


# --------------------------------------------------------------------------- single layer
@_document
class SingleLayerStudent(_StudentBase):
    """Single-layer associator (Fig. 5a): one hidden area over vision + motor + language.

    Wake-sleep learning (section 5.3): wake, the winner k = argmax W^bu z with a Gaussian
    envelope r^c around it, reconstruction z~ = W^td r^c and Eq. (1) on W^td; sleep, a
    binary blob r^r at a random centre, z^r = W^td r^r, its envelope r~ and Eq. (2) on W^bu
    (sign corrected, ``eq2_sign``).  Rates constant, then linearly to 0 over the last
    ``anneal_fraction``; eta 5x at a motor change; weights non-negative, W^bu rows unit length.
    Recognition / performance read the omitted language / motor part of W^td r^c back.

    <<parameters>>

    Attributes
    ----------
    w_bu_ : ndarray float32, shape (H, 180)
        Bottom-up weights W^bu (H = rows * cols of ``grid_shape``), rows unit length.
    w_td_ : ndarray float32, shape (180, H)
        Top-down weights W^td; column k is hidden unit k's generated input.
    n_steps_seen_ : int
        Demonstration steps learned so far (the rate schedule's clock).
    rng_ : numpy.random.Generator
        The model's only source of randomness (initial weights, sleep centres, data
        initialisation), seeded with ``seed``; its state is saved with the weights.

    Examples
    --------
    >>> from mirrorbot_teacher.sequencer import demonstrations
    >>> demos = demonstrations(2000, seed=0)
    >>> model = SingleLayerStudent(config="best", total_steps=2000, grid_shape=(8, 12),
    ...                            candidate_validation_episodes=5).fit(demos)
    >>> model.w_bu_.shape, model.w_td_.shape, model.n_steps_seen_
    ((96, 180), (180, 96), 2000)
    >>> model.params["candidates"], model.candidate_choice()["draw"] in range(5)   # kept of five
    (5, True)
    >>> Z, motor_changed = encode_demos(demos)
    >>> word, confidence = model.recognise_word(Z[0, :96], Z[0, 96:100])
    >>> word in WORDS
    True
    >>> model.act(Z[0, :96], "go") in (0, 1, 2, 3)
    True
    """

    MODEL = "single"
    PAPER = dict(grid_shape=(16, 48), eta=0.001, eps=0.01, motor_boost=5.0, anneal_fraction=0.25,
                 sigma_wake=1.0, sigma_sleep=1.0, trunc=1e-6, eq2_sign="corrected", init_td=0.01,
                 modality_weights=(1.0, 1.0, 1.0), winner_rule="dot", sigma_wake_start=None,
                 recovery=0.0, recovery_run=1.0, init_from_data=False, init_selection="random",
                 init_order="random", init_block=5000, no_turn_reversal=False,
                 cycle_escape=False, motor_readout="argmax", candidates=1,
                 candidate_validation_episodes=200, candidate_start="first",
                 candidate_readout="kept")
    # recovery perturbations as runs (mean 3 steps), so the teacher also shows the way back
    # from the walls the student pressed against, and five layers on that stream, of which the
    # student keeps the one it performs best with: runs alone cut the wall contacts but left
    # one training seed in three with a weak 'go'; another layer on the same stream does not
    # have it (twenty-third session, docs/models.md "Three candidate layers"); with three
    # layers one seed's kept 'go' stayed below 0.90, with five its fourth layer is kept
    # (twenty-fourth session, "Five candidate layers"); since the twenty-eighth session the
    # layers start from their own stretches of the stream and all their units answer, the
    # nearest of them winning: the union covers the states one first block missed
    # (docs/models.md "The union of five staggered layers")
    BEST = dict(winner_rule="reconstruction", modality_weights=(2.0, 3.0, 1.0),
                init_from_data=True, init_selection="condensed", init_order="principal",
                sigma_wake=0.5, sigma_sleep=0.5, recovery=0.1, recovery_run=3.0,
                no_turn_reversal=True, cycle_escape=True, candidates=5,
                candidate_start="staggered", candidate_readout="union")
    #: 'best' trains 1M steps (fourteenth session): success as 500k's or better, fewer wall
    #: contacts, on six evaluation seeds (docs/models.md "Twice the training")
    TOTAL_STEPS = {"paper": COMMON["total_steps"], "best": 1_000_000}
    ARRAYS = ("w_bu_", "w_td_", "candidates_w_bu_", "candidates_w_td_", "candidate_validation_")
    _practising = False     # True while the candidate layers practise one by one
    CONSTRAINTS = _constraints((*COMMON, *PAPER))

    def __init__(self, config="paper", seed=0, total_steps=CONFIG_DEFAULT, backend="auto", *,
                 grid_shape=CONFIG_DEFAULT, eta=CONFIG_DEFAULT, eps=CONFIG_DEFAULT,
                 motor_boost=CONFIG_DEFAULT, anneal_fraction=CONFIG_DEFAULT,
                 sigma_wake=CONFIG_DEFAULT, sigma_sleep=CONFIG_DEFAULT, trunc=CONFIG_DEFAULT,
                 eq2_sign=CONFIG_DEFAULT, init_td=CONFIG_DEFAULT, modality_weights=CONFIG_DEFAULT,
                 winner_rule=CONFIG_DEFAULT, sigma_wake_start=CONFIG_DEFAULT,
                 recovery=CONFIG_DEFAULT, recovery_run=CONFIG_DEFAULT,
                 init_from_data=CONFIG_DEFAULT,
                 init_selection=CONFIG_DEFAULT, init_order=CONFIG_DEFAULT,
                 init_block=CONFIG_DEFAULT, no_turn_reversal=CONFIG_DEFAULT,
                 cycle_escape=CONFIG_DEFAULT, motor_readout=CONFIG_DEFAULT,
                 candidates=CONFIG_DEFAULT, candidate_validation_episodes=CONFIG_DEFAULT,
                 candidate_start=CONFIG_DEFAULT, candidate_readout=CONFIG_DEFAULT, **unknown):
        self._set_hyperparameters(locals())

    def _init_weights(self):
        p = self.params
        H = self.n_hidden
        w = self.rng_.random((H, INPUT_SIZE)).astype(np.float32)
        self.w_bu_ = w / np.linalg.norm(w, axis=1, keepdims=True)
        self.w_td_ = (self.rng_.random((INPUT_SIZE, H)) * p["init_td"]).astype(np.float32)
        # each other candidate is a whole layer with its own generator, so rng_ runs as with
        # one candidate: candidate 0 is what candidates=1 learns
        self.candidates_ = [SingleLayerStudent(**self._candidate_params(k))
                            for k in range(1, int(p["candidates"]))]
        for c in self.candidates_:
            c._initialise()
        # -1: no practice yet (a success rate is >= 0)
        self.candidate_validation_ = np.full((int(p["candidates"]), len(WORDS)), -1.0,
                                             np.float32)

    def _candidate_seed(self, k):
        return None if self.seed is None else int(self.seed) + CANDIDATE_SEED_STEP * k

    def candidate_offset(self, k):
        """Stream step at which candidate layer k starts (``candidate_start``)."""
        return int(k) * int(self.params["init_block"]) if self._staggered() else 0

    def _staggered(self):
        """True when the layers start ``init_block`` steps apart (``candidate_start``).

        A run too short for the last layer to start (``(candidates - 1) * init_block >=
        total_steps``) starts every layer at step 0, as ``"first"``: shorter starts would
        hold fewer steps than units, and the units could not be drawn from them.
        """
        K = int(self.params["candidates"])
        return (self.params["candidate_start"] == "staggered" and K > 1
                and (K - 1) * int(self.params["init_block"]) < int(self.total_steps))

    def _candidate_params(self, k):
        """Hyperparameters of candidate layer k >= 1.

        One layer, its own seed, and the training left from where it starts on the stream.
        """
        return {**self.get_params(), "candidates": 1, "seed": self._candidate_seed(k),
                "total_steps": int(self.total_steps) - self.candidate_offset(k)}

    # the other candidates' W^bu (candidates - 1, H, 180) and W^td (candidates - 1, 180, H)
    candidates_w_bu_ = _stacked_array("candidates_", "w_bu_", lambda m: m.w_bu_, "layers")
    candidates_w_td_ = _stacked_array("candidates_", "w_td_", lambda m: m.w_td_, "layers")

    def _other_generators(self):
        return [c.rng_ for c in self.candidates_]

    def set_params(self, **params):
        """As :meth:`_StudentBase.set_params`; the other candidates take the same values."""
        super().set_params(**params)
        shared = {k: v for k, v in params.items() if k not in ("seed", "candidates")}
        moves_start = bool({"total_steps", "init_block", "candidate_start"} & set(params))
        for k, c in enumerate(self.__dict__.get("candidates_", []), start=1):
            if moves_start:     # each layer's own training left, from where it starts
                shared["total_steps"] = self._candidate_params(k)["total_steps"]
            c.set_params(**shared)
        return self

    def learn_block(self, Z, motor_changed):
        """As :meth:`_StudentBase.learn_block`, every candidate layer on the same block.

        With ``candidates`` > 1, once ``total_steps`` are learned the model keeps the layer
        it performs best with in its own practice (:meth:`_choose_candidate`), online and
        offline alike.
        """
        start = getattr(self, "n_steps_seen_", 0)         # the block's first stream step
        super().learn_block(Z, motor_changed)
        for k, c in enumerate(self.candidates_, start=1):
            # a staggered layer learns the part of the block from its start on
            skip = max(0, self.candidate_offset(k) - start)
            if skip < len(Z):
                c.learn_block(Z[skip:], motor_changed[skip:])
        if (self.candidates_ and self.n_steps_seen_ >= self.total_steps
                and not practice.validated(self.candidate_validation_)):
            self._choose_candidate()
        return self

    def _choose_candidate(self):
        """Keep the candidate layer the student performs best with in its own practice.

        Each layer performs ``candidate_validation_episodes`` episodes per word, network
        only, from the start states of ``practice.validation_seed(seed)`` (never an
        evaluation seed), each behaviour by the words it was taught
        (``training_["vocabulary"]``, else its name), as
        :meth:`HierarchicalStudent._choose_som_map` does.  The success rates, shape
        (candidates, 3) in draw order, become ``candidate_validation_``; the layer with
        the highest mean becomes the model's ``w_bu_`` / ``w_td_`` and generator (on a tie
        the earlier draw) and the others stay in ``candidates_``, in draw order.
        """
        layers = [self, *self.candidates_]
        self._practising = True         # each layer practises alone, whatever the read-out
        try:
            self.candidate_validation_ = practice.practise_draws(
                layers, self.params["candidate_validation_episodes"],
                practice.validation_seed(self.seed), said=practice.taught_words(self))
        finally:
            self._practising = False
        state = [(m.w_bu_, m.w_td_, m.rng_) for m in layers]
        kept = state.pop(practice.kept_draw(self.candidate_validation_))
        for m, (w_bu, w_td, rng) in zip(layers, [kept, *state]):
            m.w_bu_, m.w_td_, m.rng_, m._proto = w_bu, w_td, rng, None

    def candidate_choice(self):
        """The choice of ``candidates`` > 1 as a dict, or None before it (or with one layer).

        ``{"draw": k, "validation_seed", "episodes", "words", "success": [[go, pick, lift]
        per draw]}`` (``draw`` the kept layer's index in draw order: 0 is the generator's, k
        the layer seeded seed + CANDIDATE_SEED_STEP k).
        """
        self._check_fitted()
        return practice.choice_record(self.candidate_validation_, self.seed,
                                      self.params["candidate_validation_episodes"])

    def choices(self):
        choice = self.candidate_choice()
        return {} if choice is None else {"candidate_choice": choice}

    @property
    def n_hidden(self):
        return int(self.params["grid_shape"][0]) * int(self.params["grid_shape"][1])

    def _sigma_at(self, t):
        p = self.params
        s0 = p["sigma_wake_start"]
        if s0 is None:
            return float(p["sigma_wake"])
        # exponential annealing from s0 to sigma_wake over the first 3/4 of training
        f = min(1.0, t / max(1.0, (1 - p["anneal_fraction"]) * self.total_steps))
        return float(s0 * (p["sigma_wake"] / s0) ** f)

    def _learn(self, Z, changed):
        """Eqs. (1)-(2) for the steps of one block (the kernel's per-step loop).

        An annealed envelope (``sigma_wake_start``) keeps its width for ``_anneal_every()``
        steps, counted from step 0, however the stream is cut into blocks.
        """
        every = self._anneal_every()
        start = 0
        while start < len(Z):
            end = min(len(Z), start + every - self.n_steps_seen_ % every)
            self._learn_steps(Z[start:end], changed[start:end])
            start = end

    def _anneal_every(self):
        if self.params["sigma_wake_start"] is None:
            return 1 << 62
        return max(100, self.total_steps // 200)

    def _learn_steps(self, Z, changed):
        p = self.params
        T = len(Z)
        t0 = self.n_steps_seen_
        eta = rate_schedule(t0, T, self.total_steps, p["eta"], p["anneal_fraction"])
        eta = np.where(changed, eta * p["motor_boost"], eta)
        eps = rate_schedule(t0, T, self.total_steps, p["eps"], p["anneal_fraction"])
        if p["eq2_sign"] == "printed":
            eps = -eps              # Eq. (2) as printed: eps * (w - z^r) * r~
        centres = self.rng_.integers(0, self.n_hidden, T).astype(np.int64)
        Zw = np.ascontiguousarray(Z * self._weights_vector()[None, :], dtype=np.float32)
        self._kernels.train_single(
            self.w_bu_, self.w_td_, Zw, eta.astype(np.float32), eps.astype(np.float32), centres,
            tuple(int(v) for v in p["grid_shape"]), self._sigma_at(t0), float(p["sigma_sleep"]),
            float(p["trunc"]))
        self.n_steps_seen_ += T
        self._proto = None

    def leading_blocks(self, block):
        """As :meth:`_StudentBase.leading_blocks`, or one block per layer when staggered.

        With ``candidate_start="staggered"``: one ``init_block``-step block per layer, each
        layer's start (its units drawn from it); not in a run too short for it (``_staggered``).
        """
        if self._staggered():
            return (int(self.params["init_block"]),) * int(self.params["candidates"])
        return super().leading_blocks(block)

    def init_source(self, first):
        if not self._staggered():
            return super().init_source(first)
        return (f"each layer's units drawn from its own {first} steps (layer k from step "
                f"{first} k)")

    def _init_from_block(self, Z):
        if self.params["candidate_start"] == "staggered":
            # a layer's start is init_block steps (a longer block, fit's explicit chunk,
            # holds later layers' starts too); the other layers are models of one layer, so
            # this reads the option, not _staggered()
            Z = Z[: int(self.params["init_block"])]
        if self.params["init_from_data"] and len(Z) >= self.n_hidden:
            # 'best' option: every unit starts as a training input (no dead units from a
            # random start): W^td columns = inputs, W^bu rows = the same, unit length
            X = Z * self._weights_vector()[None, :]
            if self.params["init_selection"] == "condensed":
                # the performance read-out's view: vision -> motor within each word (the
                # language part is one code per word, and far from the others')
                codes = {}
                word = np.array([codes.setdefault(r.tobytes(), len(codes)) for r in Z[:, L]])
                pick = condensed_selection(X[:, V], np.argmax(Z[:, M], axis=1),
                                           self.n_hidden, self.rng_, groups=word)
            else:
                pick = self.rng_.choice(len(Z), self.n_hidden, replace=False)
            if self.params["init_order"] == "principal":
                pick = pick[principal_grid_order(Z[pick], self.params["grid_shape"])]
            X = X[pick]
            self.w_td_[:] = X.T
            self.w_bu_[:] = X / np.maximum(np.linalg.norm(X, axis=1, keepdims=True), 1e-12)

    # -- inference -------------------------------------------------------------
    def _prototypes(self):
        """W^td r^c(k) for every winner k, shape (D, H), in the weighted input space."""
        if getattr(self, "_proto", None) is None:
            G = envelope_matrix(self.params["grid_shape"], self.params["sigma_wake"],
                                self.params["trunc"])
            self._proto = self.w_td_ @ G
        return self._proto

    def _winners(self, z, mask):
        """Winner units for inputs z (N, D) (weighted; omitted parts zero).

        mask (D,): 1 = present.
        """
        return np.argmin(self._distances(z, mask), axis=1)

    def _distances(self, z, mask):
        """Each unit's distance (N, H) to the inputs by ``winner_rule``: the winner's is least.

        The units of two layers compare on it (``candidate_readout="union"``).
        """
        rule = self.params["winner_rule"]
        if rule == "dot":
            return -(z @ self.w_bu_.T)
        if rule == "dot_present":
            # the rows are unit length over all 180 inputs; with a modality omitted, a row
            # that puts less of its length on it would win by that alone, so each row is
            # taken at unit length over the present parts (as the SOM's winner ignores the
            # omitted part). With every part present this is the "dot" winner.
            Wm = self.w_bu_ * mask[None, :]        # the omitted columns are zero here
            norms = np.maximum(np.linalg.norm(Wm, axis=1), 1e-12)
            return -(z @ Wm.T / norms[None, :])
        P = self._prototypes()                              # (D, H)
        Pm = P * mask[:, None]
        # ||z_m - P_m k||^2 = ||z_m||^2 - 2 z_m.P_k + ||P_m k||^2 ; first term is constant in k
        return -2.0 * (z * mask[None, :]) @ Pm + (Pm ** 2).sum(axis=0)[None, :]

    def _answering_layers(self):
        """The layers whose units answer (recognise, perform): the kept layer first.

        With ``candidate_readout="union"`` also every other layer that has learned a step, in
        draw order (not while the layers practise one by one for the choice).
        """
        if self.params["candidate_readout"] != "union" or self._practising:
            return [self]
        return [self, *(c for c in self.candidates_ if c.n_steps_seen_ > 0)]

    def _nearest(self, z, mask):
        """The answering unit of each input: (its layer's place, the unit in that layer).

        Both (N,); the place is in ``_answering_layers()`` (:func:`nearest_of` their
        distances, so the kept layer wins ties).
        """
        return nearest_of(m._distances(z, mask) for m in self._answering_layers())

    def _readout(self, z, mask):
        """The winner's z~ = W^td r^c (N, D), unweighted, and the winner (N,) in its layer."""
        self._check_fitted()
        at, k = self._nearest(z, mask)
        out = gather_of(at, k, [lambda units, m=m: m._prototypes()[:, units].T
                                for m in self._answering_layers()])
        return out / self._weights_vector()[None, :], k

    def layers_in_draw_order(self):
        """Every layer of the model (``candidates``), in draw order.

        Draw k is the layer seeded seed + ``CANDIDATE_SEED_STEP`` k (and started at
        :meth:`candidate_offset` (k)); the model itself holds the kept one after the choice.
        Each other layer is a one-layer ``SingleLayerStudent``, so its ``hidden_activation``,
        ``perform`` and ``w_td_`` are that layer's alone, as the model's are the kept layer's.
        """
        choice = self.candidate_choice()
        k = 0 if choice is None else choice["draw"]
        return [*self.candidates_[:k], self, *self.candidates_[k:]]

    def answering_draw(self, vision=None, motor=None, language=None):
        """The draw (:meth:`layers_in_draw_order`) of the layer whose unit answers, (N,).

        With ``candidate_readout="kept"`` that is always the kept layer's draw.
        """
        z, mask = self._input(vision, motor, language)
        self._check_fitted()
        draw = {id(m): d for d, m in enumerate(self.layers_in_draw_order())}
        at, _ = self._nearest(z, mask)
        return np.array([draw[id(m)] for m in self._answering_layers()], np.intp)[at]

    def _input(self, vision=None, motor=None, language=None, n=None):
        """The weighted input (N, D) and the mask (D,) of the present parts.

        ``n`` rows; by default vision's (one row without vision).
        """
        if n is None:
            n = len(_check_vec("vision", vision, VISION_SIZE, True)) if vision is not None else 1
        z = np.zeros((n, INPUT_SIZE), dtype=np.float32)
        mask = np.zeros(INPUT_SIZE, dtype=np.float32)
        for part, sl, size, name in ((vision, V, VISION_SIZE, "vision"),
                                     (motor, M, MOTOR_SIZE, "motor"),
                                     (language, L, LANGUAGE_SIZE, "language")):
            if part is not None:
                part = _check_vec(name, part, size, True)
                if len(part) != n:
                    raise ValueError(f"{name} has {len(part)} rows, expected {n}")
                z[:, sl] = part
                mask[sl] = 1.0
        return z * self._weights_vector()[None, :], mask

    def recognise(self, vision, motor):
        """Language activation read back through W^td, language omitted.

        Parameters
        ----------
        vision : array (N, 96) ; motor : array (N, 4)

        Returns
        -------
        ndarray (N, 80)
        """
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        z, mask = self._input(vision, motor, None, n=len(vision))
        return self._readout(z, mask)[0][:, L]

    def perform(self, vision, language):
        """Motor activation read back through W^td, motor omitted: (N, 96), (N, 80) -> (N, 4)."""
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        z, mask = self._input(vision, None, language, n=len(vision))
        return self._readout(z, mask)[0][:, M]

    def hidden_activation(self, vision=None, motor=None, language=None):
        """Competitive hidden activation r^c for the given (partial) input, shape (N, H)."""
        z, mask = self._input(vision, motor, language)
        self._check_fitted()
        k = self._winners(z, mask)
        G = envelope_matrix(self.params["grid_shape"], self.params["sigma_wake"],
                            self.params["trunc"])
        return G[:, k].T

    def sleep_consistency(self, n=500, seed=0):
        """Fraction of random sleep blobs whose generated input W^bu maps back near the centre.

        Near is within one unit of the blob centre: how well W^bu recognises what W^td generates
        (Eq. 2 sign check).
        """
        self._check_fitted()
        rng = np.random.default_rng(seed)
        gs = tuple(int(v) for v in self.params["grid_shape"])
        cols = gs[1]
        hits = 0
        for c in rng.integers(0, self.n_hidden, n):
            z_r = self.w_td_ @ _ref_kernels.blob(gs, c, self.params["sigma_sleep"])
            k = int(np.argmax(self.w_bu_ @ z_r))
            hits += (k // cols - c // cols) ** 2 + (k % cols - c % cols) ** 2 <= 2
        return hits / n


# --------------------------------------------------------------------------- areas
def hm_eq2_form(params):
    """The HM kernels' form of Eq. (2) (``kernels.HM_EQ2_FORMS``) for ``eq2_rule``, ``eq2_sign``.

    The printed sign is "toward" with ``(w - z^r)``; its decay stays a decay (negating eps,
    as the single layer does, would turn the HM area's decay into growth).  The delta rule
    has no printed sign: ValueError.
    """
    rule, sign = params["eq2_rule"], params["eq2_sign"]
    if sign != "printed":
        return rule
    if rule == "delta":
        raise ValueError("eq2_sign='printed' is a sign of the 'toward' rule of Eq. (2); "
                         "with eq2_rule='delta' use eq2_sign='corrected'")
    return "printed"


class HMArea:
    """The HM area of Fig. 5b (sections 5.1, 5.3): a Helmholtz machine over [vision | motor].

    Wake: r^l = W^bu z, sparse transfer r^s = e^(beta r^l) / (e^(beta r^l) + n) (section
    5.3, read with x_j = r^l_j), z~ = W^td r^s and Eq. (1) with the decay term on W^td;
    sleep: a binary blob r^r, z^r = W^td r^r, r~ = transfer(W^bu z^r) and Eq. (2) with the
    decay term on W^bu.  Used by :class:`HMAreaStudent` ('hm-pick') and
    :class:`HierarchicalStudent`.  The area keeps no clock: its owner passes the step
    number ``t0`` and the schedule length with every block.

    Parameters
    ----------
    params : mapping
        The hyperparameters named in :attr:`PARAMS` (read when used, so an owner's
        ``set_params`` applies).

    Attributes
    ----------
    w_bu_ : ndarray float32, shape (H, 100)
        Bottom-up weights over [vision 96 | motor 4] (H = rows * cols of ``grid_shape``).
    w_td_ : ndarray float32, shape (100, H)
        Top-down weights.
    hm_n_ : ndarray float32, shape (2,)
        Transfer sparseness n with the motor input present / omitted (both the printed
        ``n`` unless ``target_activity`` adapts them).
    """

    D = VISION_SIZE + MOTOR_SIZE
    PARAMS = ("grid_shape", "eta", "eps", "motor_boost", "anneal_fraction", "beta", "n", "decay",
              "decay_mode", "sigma_sleep", "init_bu", "init_td", "eq2_sign", "modality_weights",
              "bu_norm", "norm_every", "target_activity", "eq2_rule")

    def __init__(self, params):
        self.params = params

    @property
    def n_hidden(self):
        return int(self.params["grid_shape"][0]) * int(self.params["grid_shape"][1])

    def input_weights(self):
        """Scale of the 100 inputs (modality_weights' vision and motor parts), float32 (100,)."""
        w = np.ones(self.D, dtype=np.float32)
        vw, mw = self.params["modality_weights"][:2]
        w[V], w[M] = vw, mw
        return w

    def init_weights(self, rng):
        """Initial W^bu, W^td uniform in [0, init_bu) / [0, init_td) (drawn in that order)."""
        p = self.params
        H = self.n_hidden
        self.w_bu_ = (rng.random((H, self.D)) * p["init_bu"]).astype(np.float32)
        self.w_td_ = (rng.random((self.D, H)) * p["init_td"]).astype(np.float32)
        self.hm_n_ = np.array([p["n"], p["n"]], np.float32)   # [with motor, motor omitted]
        if p["bu_norm"] is not None:
            self._renorm_bu()

    def learn(self, Zhm, changed, t0, total, rng, kernels):
        """Eqs. (1)-(2) with decay for the steps ``t0 .. t0+T-1`` of a ``total``-step schedule.

        Parameters
        ----------
        Zhm : array (T, 100) float32 ; changed : array (T,) bool ; t0, total : int
        rng : numpy.random.Generator (draws the T sleep centres) ; kernels : kernel module
        """
        p = self.params
        T = len(Zhm)
        eta = rate_schedule(t0, T, total, p["eta"], p["anneal_fraction"])
        eta = np.where(changed, eta * p["motor_boost"], eta)
        eps = rate_schedule(t0, T, total, p["eps"], p["anneal_fraction"])
        decay = p["decay"]
        if p["decay_mode"] == "outside":
            # the kernel multiplies decay by the step's rate; undo it for the base rate
            decay = p["decay"] / p["eta"]
        centres = rng.integers(0, self.n_hidden, T).astype(np.int64)
        Zw = np.ascontiguousarray(Zhm * self.input_weights()[None, :], dtype=np.float32)
        eta, eps = eta.astype(np.float32), eps.astype(np.float32)
        args = (tuple(int(v) for v in p["grid_shape"]), float(p["beta"]), float(self.hm_n_[0]),
                float(decay), float(p["sigma_sleep"]), hm_eq2_form(p), p["decay_mode"] == "gated")
        if p["bu_norm"] is None and p["target_activity"] is None:
            out = kernels.train_hm(self.w_bu_, self.w_td_, Zw, eta, eps, centres, *args)
        else:
            out = self._learn_chunked(Zw, eta, eps, centres, args, t0, kernels)
        if p["target_activity"] is not None:
            # the same lateral inhibition when the motor input is omitted (performance):
            # its own sparseness, so the HM code keeps its activity level (section 7)
            Zv = Zw[-500:].copy()
            Zv[:, M] = 0
            self.hm_n_[1] = np.float32(np.exp(self._solve_log_n(Zv)))
        else:
            self.hm_n_[1] = self.hm_n_[0]
        return out

    def _learn_chunked(self, Zw, eta, eps, centres, args, t0, kernels):
        """The 'best' options acting between ``norm_every``-step kernel calls."""
        p = self.params
        T = len(Zw)
        # 'best' option bu_norm: W^bu rows rescaled to length bu_norm every norm_every
        # steps, so r^l = W^bu z can reach the steep part of the transfer function
        out = np.empty(T)
        step = max(1, int(p["norm_every"]))
        for s in range(0, T, step):
            e = min(T, s + step)
            if p["target_activity"] is not None:
                # 'best' option: lateral inhibition as an adaptive sparseness n, chosen so
                # the mean activity on these inputs is target_activity
                self._adapt_n(Zw[s:e:max(1, step // 8)], fresh=(t0 + s == 0))  # a few inputs (EMA)
                args = (args[0], args[1], float(self.hm_n_[0])) + args[3:]
            out[s:e] = kernels.train_hm(self.w_bu_, self.w_td_, Zw[s:e], eta[s:e], eps[s:e],
                                        centres[s:e], *args)
            if p["bu_norm"] is not None:
                self._renorm_bu()
        return out

    def _solve_log_n(self, Zw):
        """log n such that mean r_s over the inputs Zw equals target_activity (bisection)."""
        bl = float(self.params["beta"]) * (Zw @ self.w_bu_.T)
        lo, hi = -20.0, 60.0
        for _ in range(24):            # brackets log n to 5e-6
            mid = 0.5 * (lo + hi)
            act = np.mean(1.0 / (1.0 + np.exp(np.clip(mid - bl, -60, 60))))
            lo, hi = (mid, hi) if act > self.params["target_activity"] else (lo, mid)
        return 0.5 * (lo + hi)

    def _adapt_n(self, Zw, fresh):
        """Lateral inhibition as an adaptive sparseness n (smoothed over chunks).

        The very first chunk of training, ``fresh``, sets it outright.
        """
        log_n = self._solve_log_n(Zw)
        if not fresh:
            log_n = 0.9 * np.log(self.hm_n_[0]) + 0.1 * log_n
        self.hm_n_[0] = np.float32(np.exp(log_n))

    def _renorm_bu(self):
        norms = np.linalg.norm(self.w_bu_, axis=1, keepdims=True)
        np.divide(self.w_bu_ * np.float32(self.params["bu_norm"]), norms, out=self.w_bu_,
                  where=norms > 0)

    def activation(self, vision, motor=None):
        """Sparse activation r^s (N, H) of checked float32 vision (N, 96) (+ motor (N, 4)).

        With motor None: zeros and the motor-omitted sparseness.
        """
        z = np.zeros((len(vision), self.D), dtype=np.float32)
        z[:, V] = vision
        if motor is not None:
            z[:, M] = motor
        z *= self.input_weights()[None, :]
        n = self.hm_n_[0] if motor is not None else self.hm_n_[1]
        return _ref_kernels.transfer(z @ self.w_bu_.T, self.params["beta"], float(n))

    def motor(self, r):
        """Motor part of the top-down reconstruction W^td r (N, 4) of activations r (N, H)."""
        return (r @ self.w_td_[M].T) / self.input_weights()[M][None, :]


class SOMArea:
    """The SOM area of Fig. 5b (section 5.3): a Kohonen map over i = [language 80 | HM r^s].

    Winner k' = argmin_k ||w_k - i||; Delta w_k = alpha T_kk' (i - w_k) with the Gaussian
    neighbourhood T_kk' = exp(-d^2 / 2 sigma^2) (the unnumbered SOM rule of section 5.3);
    sigma falls exponentially 12 -> 0.1 over the first ``som_coarse_fraction`` of the SOM
    steps, then 0.1 -> 0.01 ("finer training").  The top-down direction is the transpose: a
    winner's weight vector gives its language and HM patterns.

    Parameters
    ----------
    params : mapping
        The hyperparameters named in :attr:`PARAMS`.

    Attributes
    ----------
    w_som_ : ndarray float32, shape (K, 80 + H)
        Unit weights (K = rows * cols of ``som_grid``, H the HM area's units).
    key_sum_, key_count_ : ndarray float32, shapes (K, H) and (K,)
        Per unit, the sum and number of the motor-omitted HM codes of the fine-phase inputs
        it won (the ``som_key`` read-out; they do not change the weights).
    """

    PARAMS = ("som_grid", "som_alpha", "som_sigma", "som_coarse_fraction", "som_trunc", "som_init",
              "som_language_weight", "som_mask_omitted", "som_key")

    def __init__(self, params):
        self.params = params
        self._learned = 0              # learn() calls: the keyed weights' cache is of one
        self._keyed = (None, None)

    @property
    def n_units(self):
        return int(self.params["som_grid"][0]) * int(self.params["som_grid"][1])

    def init_weights(self, rng, n_hm):
        D = LANGUAGE_SIZE + n_hm
        self.w_som_ = (rng.random((self.n_units, D)) * self.params["som_init"]).astype(np.float32)
        self.key_sum_ = np.zeros((self.n_units, n_hm), np.float32)
        self.key_count_ = np.zeros(self.n_units, np.float32)

    def schedule(self, t0, T, total):
        """``(alpha (T,), sigma (T,))`` float32 for SOM steps ``t0 ..`` of ``total``."""
        p = self.params
        s0, s1, s2 = (float(v) for v in p["som_sigma"])
        t = np.arange(t0, t0 + T, dtype=np.float64)
        nc = p["som_coarse_fraction"] * total
        f1 = np.clip(t / max(nc, 1.0), 0, 1)
        f2 = np.clip((t - nc) / max(total - nc, 1.0), 0, 1)
        sigma = np.where(t < nc, s0 * (s1 / s0) ** f1, s1 * (s2 / s1) ** f2)
        alpha = np.full(T, float(p["som_alpha"]))
        return alpha.astype(np.float32), sigma.astype(np.float32)

    def input(self, language, r_hm):
        lw = float(self.params["som_language_weight"])
        return np.concatenate([np.asarray(language, np.float32) * lw, r_hm],
                              axis=1).astype(np.float32)

    def learn(self, language, r_hm, t0, total, kernels, r_key=None):
        """The SOM rule for the steps ``t0 ..`` of a ``total``-step SOM schedule.

        ``r_key(mask)`` gives the motor-omitted HM codes (n, H) of the steps in the boolean
        ``mask``; they are added to the keys of the fine-phase winners.
        """
        self._learned += 1
        inputs = self.input(language, r_hm)
        alpha, sigma = self.schedule(t0, len(inputs), total)
        won = kernels.train_som(self.w_som_, inputs, alpha, sigma,
                                tuple(int(v) for v in self.params["som_grid"]),
                                float(self.params["som_trunc"]))
        fine = t0 + np.arange(len(inputs)) >= self.params["som_coarse_fraction"] * total
        if r_key is not None and fine.any():
            # why the fine phase: the map has settled, so a unit's winning inputs stay its own
            np.add.at(self.key_sum_, won[fine], np.asarray(r_key(fine), np.float32))
            self.key_count_ += np.bincount(won[fine], minlength=self.n_units).astype(np.float32)

    def keys(self):
        """Each unit's key (K, H): mean motor-omitted HM code it won; its HM weights if none."""
        keys = self.w_som_[:, LANGUAGE_SIZE:].copy()
        won = self.key_count_ > 0
        keys[won] = self.key_sum_[won] / self.key_count_[won, None]
        return keys

    def _keyed_weights(self):
        """[language weights | keys] (K, 80 + H), kept until learn() or new arrays.

        Why kept: performing asks for a winner at every step, and the keys change only when
        the SOM learns (in place, counted) or its arrays are replaced (loading).
        """
        stamp = (self._learned, self.w_som_, self.key_sum_, self.key_count_)
        cached, weights = self._keyed
        if cached is None or cached[0] != stamp[0] or any(
                a is not b for a, b in zip(cached[1:], stamp[1:])):
            weights = np.concatenate([self.w_som_[:, :LANGUAGE_SIZE], self.keys()], axis=1)
            self._keyed = (stamp, weights)
        return weights

    def winner(self, language, r_hm, present, keyed=False):
        """SOM winner for [language, HM]; ``present`` in {"both", "hm", "language"}.

        ``keyed``: the HM part is matched on the units' :meth:`keys` (an HM code computed
        with the motor input omitted).
        """
        return np.argmin(self.distances(language, r_hm, present, keyed), axis=1)

    def distances(self, language, r_hm, present, keyed=False):
        """Each unit's distance (N, K) to [language, HM], as :meth:`winner` ranks them.

        ``||w_k - i||^2`` less ``||i||^2`` (the same for every unit), over the present parts
        with ``som_mask_omitted``; the maps of one model compare on it.
        """
        inputs = self.input(language, r_hm)
        W = self.w_som_
        if keyed:
            W = self._keyed_weights()
        if self.params["som_mask_omitted"] and present != "both":
            mask = np.zeros(W.shape[1], np.float32)
            if present == "hm":
                mask[LANGUAGE_SIZE:] = 1
            else:
                mask[:LANGUAGE_SIZE] = 1
            W = W * mask[None, :]
            inputs = inputs * mask[None, :]
        return -2.0 * inputs @ W.T + (W ** 2).sum(axis=1)[None, :]

    def language(self, k):
        """Language pattern (N, 80) of winners k (the transpose read-out)."""
        return self.w_som_[k, :LANGUAGE_SIZE] / float(self.params["som_language_weight"])

    def hm_pattern(self, k):
        """HM pattern (N, H) of winners k."""
        return self.w_som_[k, LANGUAGE_SIZE:]


def _area_array(area, name):
    """A model attribute ``name`` that is the array of the same name of its ``area``."""
    def get(self):
        a = self.__dict__.get(area)
        if a is None:
            raise AttributeError(name)
        return getattr(a, name)

    def put(self, value):
        setattr(self.__dict__[area], name, value)
    return property(get, put, doc=f"``{area}.{name}``")


class _HMOwner:
    """What a model with an HM area (``hm_area_``) exposes of it."""

    def _validate(self):
        super()._validate()
        hm_eq2_form(self.params)      # the one combination the rule table cannot say

    w_bu_ = _area_array("hm_area_", "w_bu_")
    w_td_ = _area_array("hm_area_", "w_td_")
    hm_n_ = _area_array("hm_area_", "hm_n_")

    @property
    def n_hidden(self):
        return int(self.params["grid_shape"][0]) * int(self.params["grid_shape"][1])

    def _hm_weights(self):
        return self._weights_vector()[: HMArea.D]

    def hm_activation(self, vision, motor=None):
        """Sparse HM activation r^s from vision (+ motor, zeros when omitted), shape (N, H)."""
        self._check_fitted()
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        if motor is not None:
            motor = _check_vec("motor", motor, MOTOR_SIZE, True)
        return self.hm_area_.activation(vision, motor)

    def _learn_hm(self, Z, changed):
        """The HM area on steps ``n_steps_seen_ ..`` of ``total_steps``."""
        self.hm_area_.learn(Z[:, : HMArea.D], changed, self.n_steps_seen_, self.total_steps,
                            self.rng_, self._kernels)
        self.n_steps_seen_ += len(Z)


# --------------------------------------------------------------------------- HM area
@_document
class HMAreaStudent(_HMOwner, _StudentBase):
    """The HM area alone (Fig. 5b lower half) over vision + motor: the 'hm-pick' experiment.

    Trained on 'pick' only (section 7, self-imitation): :class:`HMArea` learning for
    ``total_steps`` steps; performance reads the motor part of W^td r^s from the
    vision-only activation (the behaviour is implicit, there is no language area), or with
    ``omitted_readout`` (``best``) a read-out learned on that vision-only code.

    <<parameters>>

    Attributes
    ----------
    hm_area_ : HMArea
        The area; its arrays are also the model's ``w_bu_`` (H, 100), ``w_td_`` (100, H)
        and ``hm_n_`` (2,) (H = rows * cols of ``grid_shape``).
    w_td_omitted_ : ndarray float32, shape (4, H)
        Top-down weights from the HM area to the motor units learned, step by step beside
        Eq. (1), on the code of vision alone (:func:`kernels.train_readout`); the read-out
        of ``omitted_readout``.  They change no other weight and draw no random number.
    n_steps_seen_ : int
        Steps learned so far.
    rng_ : numpy.random.Generator
        Seeded with ``seed``; initial weights and sleep centres; saved with the weights.

    Examples
    --------
    >>> from mirrorbot_teacher.sequencer import demonstrations
    >>> model = HMAreaStudent(config="best", total_steps=600, grid_shape=(8, 8))
    >>> model = model.fit(demonstrations(2000, seed=0))          # its 'pick' steps only
    >>> model.w_bu_.shape, model.w_td_.shape, model.hm_n_.shape
    ((64, 100), (100, 64), (2,))
    >>> Z, _ = encode_demos(demonstrations(10, seed=1))
    >>> model.perform(Z[:, :96]).shape
    (10, 4)
    """

    MODEL = "hm-pick"
    #: The HM area's hyperparameters (shared with :class:`HierarchicalStudent`).  The
    #: faithful reading that learns (issue 16, docs/models.md): Eq. (2) as the standard
    #: wake-sleep delta rule with a sleep blob wide enough (sigma 2 = 21 units); 'hm-pick'
    #: reads it so too since the fifteenth issue-16 session (before: "toward", sigma 1).
    HM_PAPER = dict(grid_shape=(32, 32), eta=0.001, eps=0.01, motor_boost=5.0,
                    anneal_fraction=0.25, beta=2.0, n=64.0, decay=0.015, decay_mode="inside",
                    sigma_sleep=2.0, init_bu=0.01, init_td=0.01, eq2_sign="corrected",
                    modality_weights=(1.0, 1.0, 1.0), recovery=0.0, recovery_run=1.0,
                    bu_norm=None, norm_every=50, target_activity=None, no_turn_reversal=False,
                    cycle_escape=False, eq2_rule="delta", motor_readout="argmax")
    HM_BEST = dict(bu_norm=1.0, target_activity=0.02, beta=20.0, no_turn_reversal=True,
                   cycle_escape=True, recovery=0.2, eq2_rule="toward", sigma_sleep=1.0)
    PAPER = dict(HM_PAPER, omitted_readout=False)
    # performing reads the motor from the vision-only code, so 'best' learns its read-out on
    # that code: W^td's rows, learned on the code with the motor, pick the vision-driven
    # majority action (network-only pick 0.08-0.78 against 0.995-1.00, docs/models.md)
    BEST = dict(HM_BEST, omitted_readout=True)
    ARRAYS = ("w_bu_", "w_td_", "hm_n_", "w_td_omitted_")
    CONSTRAINTS = _constraints((*COMMON, *PAPER))

    def __init__(self, config="paper", seed=0, total_steps=CONFIG_DEFAULT, backend="auto", *,
                 grid_shape=CONFIG_DEFAULT, eta=CONFIG_DEFAULT, eps=CONFIG_DEFAULT,
                 motor_boost=CONFIG_DEFAULT, anneal_fraction=CONFIG_DEFAULT, beta=CONFIG_DEFAULT,
                 n=CONFIG_DEFAULT, decay=CONFIG_DEFAULT, decay_mode=CONFIG_DEFAULT,
                 sigma_sleep=CONFIG_DEFAULT, init_bu=CONFIG_DEFAULT, init_td=CONFIG_DEFAULT,
                 eq2_sign=CONFIG_DEFAULT, modality_weights=CONFIG_DEFAULT, recovery=CONFIG_DEFAULT,
                 recovery_run=CONFIG_DEFAULT,
                 bu_norm=CONFIG_DEFAULT, norm_every=CONFIG_DEFAULT, target_activity=CONFIG_DEFAULT,
                 no_turn_reversal=CONFIG_DEFAULT, cycle_escape=CONFIG_DEFAULT,
                 eq2_rule=CONFIG_DEFAULT, motor_readout=CONFIG_DEFAULT,
                 omitted_readout=CONFIG_DEFAULT, **unknown):
        self._set_hyperparameters(locals())

    def _init_weights(self):
        self.hm_area_ = HMArea(self.params)
        self.hm_area_.init_weights(self.rng_)
        self.w_td_omitted_ = np.zeros((MOTOR_SIZE, self.n_hidden), np.float32)

    def _learn(self, Z, changed):
        t0 = self.n_steps_seen_
        self._learn_hm(Z, changed)
        # learned whatever omitted_readout says (like the SOM keys): it only picks the
        # read-out that performs, so it can be switched on a loaded model for an ablation
        self._learn_omitted_readout(Z, changed, t0)

    def _learn_omitted_readout(self, Z, changed, t0):
        """The motor read-out from the vision-only HM code, on the block's steps.

        Eq. (1)'s rate schedule and motor boost; the code is the area's after the block
        (so a block's steps are read out by the weights they trained).  Draws no random
        numbers and changes no HM weight.
        """
        p = self.params
        eta = rate_schedule(t0, len(Z), self.total_steps, p["eta"], p["anneal_fraction"])
        eta = np.where(changed, eta * p["motor_boost"], eta).astype(np.float32)
        vision = np.ascontiguousarray(Z[:, V], np.float32)
        motor = np.ascontiguousarray(Z[:, M], np.float32)
        for s in range(0, len(Z), 500):     # 500 steps' codes stay in cache (2x faster)
            r = self.hm_area_.activation(vision[s:s + 500])
            self._kernels.train_readout(self.w_td_omitted_, r, motor[s:s + 500],
                                        eta[s:s + 500])

    def fit(self, demos, n_steps=None, progress=None, chunk=5000, word="pick"):
        """Learn from demonstrations; by default only the steps of 'pick' are used."""
        if not isinstance(demos, tuple) and word is not None:
            words = np.asarray(demos["word"]).astype(str)
            keep = np.nonzero(words == word)[0]
            if n_steps is not None:
                keep = keep[:n_steps]
            act = np.asarray(demos["action"])[keep]
            ep = np.asarray(demos["episode"])[keep] if "episode" in demos else np.zeros(len(keep))
            changed = np.r_[False, (act[1:] != act[:-1]) & (ep[1:] == ep[:-1])]
            demos = {"pose": np.asarray(demos["pose"])[keep], "action": act,
                     "word": words[keep], "motor_changed": changed}
            n_steps = None
        return super().fit(demos, n_steps=n_steps, progress=progress, chunk=chunk)

    # -- inference -------------------------------------------------------------
    def perform(self, vision, language=None):
        """Motor activation from vision alone (the behaviour is implicit), (N, 4).

        ``W^td r^s`` (its motor rows), or with ``omitted_readout`` the read-out learned on
        the vision-only code, ``w_td_omitted_ r^s``.
        """
        r = self.hm_activation(vision)
        if self.params["omitted_readout"]:
            return r @ self.w_td_omitted_.T
        return self.hm_area_.motor(r)

    def act(self, vision, word="pick", memory=None):
        v = _check_vec("vision", vision, VISION_SIZE, False)
        return _execute(self.perform(v[None])[0], v, memory)

    def recognise(self, vision, motor):
        raise ValueError("an HM area alone has no language area: it cannot recognise words "
                         "(train the 'hierarchical' model for recognition)")

    def hidden_activation(self, vision=None, motor=None, language=None):
        return self.hm_activation(vision, motor)


# --------------------------------------------------------------------------- hierarchical
@_document
class HierarchicalStudent(_HMOwner, _StudentBase):
    """HM area (vision + motor, sparse) + SOM area over [language, HM activation] (Fig. 5b).

    Composed of an :class:`HMArea` (``hm_area_``) and a :class:`SOMArea` (``som_area_``).
    Training: the HM area for ``total_steps`` steps first, then the SOM (HM frozen) for
    ``min(som_steps, total_steps)`` steps (som_steps default 500k, the paper's training
    length) on the same stream (section 5.3: "after the HM area weight learning was
    completed").  Online (``learn_block``) the steps after the first ``total_steps`` train
    the SOM; ``fit`` passes over its data twice, HM then SOM.  Section 7 read-outs:
    recognition = SOM winner from the HM code of vision + motor, language via the
    transpose; performance = HM from vision alone -> SOM winner from [language, HM] -> the
    winner's HM pattern -> motor through W^td.  The SOM also keeps, per unit, the mean
    vision-only HM code of the inputs it won in its fine phase (its key; ``som_key`` matches
    the performance winner on it); the keys never change the weights.  With ``som_maps`` > 1
    several maps learn side by side and, when the SOM schedule ends, the model keeps the one
    it performs best with in its own practice (:meth:`_choose_som_map`, online and offline
    alike); with ``som_stagger`` > 0 map k starts ``som_offset(k)`` SOM steps into the
    stream, and with ``som_readout="union"`` every map's units answer, the nearest winning
    ('mean': every map's winner, averaged; 'practised': whichever of the three did best in
    the practice that chose the map, :meth:`som_readout_in_use`).

    <<parameters>>

    Attributes
    ----------
    hm_area_ : HMArea
        Its arrays are also the model's ``w_bu_`` (H, 100), ``w_td_`` (100, H) and
        ``hm_n_`` (2,) (H = rows * cols of ``grid_shape``).
    som_area_ : SOMArea
        The map the model answers with.  Its ``w_som_`` (K, 80 + H) is also the model's
        (K = rows * cols of ``som_grid``), and so are its keys' ``som_key_sum_`` (K, H) and
        ``som_key_count_`` (K,).
    som_others_ : list of SOMArea
        The other ``som_maps - 1`` maps, learned on the same blocks: draws 1 .. M - 1 until
        the choice, then the draws not chosen, in draw order.  Their arrays stacked are
        ``som_others_w_`` (M - 1, K, 80 + H), ``som_others_key_sum_`` (M - 1, K, H) and
        ``som_others_key_count_`` (M - 1, K).
    som_validation_ : ndarray float32, shape (M, 3)
        Each map's network-only success per word in the model's practice, in draw order
        (-1 until the choice; -1 for good with one map); :meth:`som_map_choice`.
    som_readout_validation_ : ndarray float32, shape (2, 3)
        The 'union' and 'mean' read-outs' network-only success per word in the same
        practice, after the map choice (the kept map's is its row of ``som_validation_``);
        -1 until practised; :meth:`som_readout_in_use`.
    n_steps_seen_ : int
        Steps learned: HM steps, then SOM steps (SOM step = ``n_steps_seen_ - total_steps``).
    rng_ : numpy.random.Generator
        Seeded with ``seed``; initial weights (HM, then SOM) and sleep centres.

    Examples
    --------
    >>> from mirrorbot_teacher.sequencer import demonstrations
    >>> demos = demonstrations(2000, seed=0)
    >>> model = HierarchicalStudent(config="best", total_steps=2000, grid_shape=(8, 8),
    ...                             som_grid=(6, 6), som_validation_episodes=5).fit(demos)
    >>> model.w_bu_.shape, model.w_som_.shape, model.n_steps_seen_
    ((64, 100), (36, 144), 4000)
    >>> Z, _ = encode_demos(demos)
    >>> model.recognise_word(Z[0, :96], Z[0, 96:100])[0] in WORDS
    True
    """

    MODEL = "hierarchical"
    # som_mask_omitted: the SOM winner ignores the omitted modality (the Euclidean reading of
    # 'omitted', issue 16)
    PAPER = dict(HMAreaStudent.HM_PAPER, som_grid=(24, 24), som_alpha=0.01,
                 som_sigma=(12.0, 0.1, 0.01), som_coarse_fraction=0.8, som_trunc=0.01,
                 som_steps=500_000, som_init=0.01, som_language_weight=1.0, som_mask_omitted=True,
                 som_key=False, som_maps=1, som_validation_episodes=200, som_stagger=0.0,
                 som_readout="kept")
    # a larger SOM area than printed: with the keys, 1024 units place enough prototypes for
    # 'pick' (24 x 24: 0.90, 32 x 32: 0.96 on the same HM areas); recovery perturbations as
    # runs (mean 3 steps), so the teacher also shows the way back from the walls the memoryless
    # student used to press against (docs/models.md)
    # three SOM maps, the student keeps the one it performs best with: the stream decides the
    # map and about one map in 16 loses a word the HM area can do (docs/models.md)
    # since the thirtieth session the maps start 100k SOM steps apart and all their units
    # answer, the nearest of them winning: maps learned on the same blocks were often one map
    # up to a symmetry of the grid, and one of them lost 'pick' on a fresh evaluation seed
    # (docs/models.md "Staggered SOM maps, read out as one"); since the thirty-first the
    # practice that chooses the map also practises the union and the maps' mean, and the best
    # of the three answers: the union lost a word on one fresh cell that its kept map and the
    # mean perform (docs/models.md "The read-out the student practises")
    BEST = dict(HMAreaStudent.HM_BEST, som_mask_omitted=True, som_key=True, som_grid=(32, 32),
                som_sigma=(16.0, 0.1, 0.01), recovery_run=3.0, som_maps=3, som_stagger=0.2,
                som_readout="practised")
    ARRAYS = ("w_bu_", "w_td_", "hm_n_", "w_som_", "som_key_sum_", "som_key_count_",
              "som_others_w_", "som_others_key_sum_", "som_others_key_count_", "som_validation_",
              "som_readout_validation_")
    CONSTRAINTS = _constraints((*COMMON, *PAPER))

    w_som_ = _area_array("som_area_", "w_som_")
    som_key_sum_ = _area_array("som_area_", "key_sum_")
    som_key_count_ = _area_array("som_area_", "key_count_")
    som_others_w_ = _stacked_array("som_others_", "w_som_", lambda m: m.som_area_.w_som_, "maps")
    som_others_key_sum_ = _stacked_array("som_others_", "key_sum_",
                                         lambda m: m.som_area_.key_sum_, "maps")
    som_others_key_count_ = _stacked_array("som_others_", "key_count_",
                                           lambda m: m.som_area_.key_count_, "maps")

    def __init__(self, config="paper", seed=0, total_steps=CONFIG_DEFAULT, backend="auto", *,
                 grid_shape=CONFIG_DEFAULT, eta=CONFIG_DEFAULT, eps=CONFIG_DEFAULT,
                 motor_boost=CONFIG_DEFAULT, anneal_fraction=CONFIG_DEFAULT, beta=CONFIG_DEFAULT,
                 n=CONFIG_DEFAULT, decay=CONFIG_DEFAULT, decay_mode=CONFIG_DEFAULT,
                 sigma_sleep=CONFIG_DEFAULT, init_bu=CONFIG_DEFAULT, init_td=CONFIG_DEFAULT,
                 eq2_sign=CONFIG_DEFAULT, modality_weights=CONFIG_DEFAULT, recovery=CONFIG_DEFAULT,
                 recovery_run=CONFIG_DEFAULT,
                 bu_norm=CONFIG_DEFAULT, norm_every=CONFIG_DEFAULT, target_activity=CONFIG_DEFAULT,
                 no_turn_reversal=CONFIG_DEFAULT, cycle_escape=CONFIG_DEFAULT,
                 eq2_rule=CONFIG_DEFAULT, motor_readout=CONFIG_DEFAULT, som_grid=CONFIG_DEFAULT,
                 som_alpha=CONFIG_DEFAULT,
                 som_sigma=CONFIG_DEFAULT,
                 som_coarse_fraction=CONFIG_DEFAULT, som_trunc=CONFIG_DEFAULT,
                 som_steps=CONFIG_DEFAULT, som_init=CONFIG_DEFAULT,
                 som_language_weight=CONFIG_DEFAULT, som_mask_omitted=CONFIG_DEFAULT,
                 som_key=CONFIG_DEFAULT, som_maps=CONFIG_DEFAULT,
                 som_validation_episodes=CONFIG_DEFAULT, som_stagger=CONFIG_DEFAULT,
                 som_readout=CONFIG_DEFAULT, **unknown):
        self._set_hyperparameters(locals())

    _practising = False     # True while the SOM maps practise one by one for the choice

    def _validate(self):
        super()._validate()
        maps, stagger = int(self.params["som_maps"]), float(self.params["som_stagger"])
        if (maps - 1) * stagger >= 1:
            raise ValueError(f"{type(self).__name__}: som_stagger={stagger!r} with "
                             f"som_maps={maps}: expected (som_maps - 1) * som_stagger < 1 (the "
                             "last map must start before the SOM schedule ends)")

    def som_offset(self, k):
        """SOM step at which map k (in draw order) starts: ``k som_stagger som_total_steps``."""
        return int(round(int(k) * float(self.params["som_stagger"]) * self.som_total_steps))

    def som_maps_in_draw_order(self):
        """Every SOM map (``som_maps``) in draw order: map k from ``default_rng(k)`` (0: rng_).

        Before the choice the kept map ``som_area_`` is draw 0; after it, the chosen draw.
        """
        choice = practice.kept_draw(self.som_validation_) if practice.validated(
            self.som_validation_) else 0
        others = list(self.som_others_)
        return [*others[:choice], self.som_area_, *others[choice:]]

    @property
    def n_som(self):
        return int(self.params["som_grid"][0]) * int(self.params["som_grid"][1])

    @property
    def som_total_steps(self):
        """SOM training steps: ``min(som_steps, total_steps)``.

        Short runs keep the whole sigma schedule.
        """
        s = self.params["som_steps"]
        return self.total_steps if s is None else min(int(s), int(self.total_steps))

    @property
    def n_training_steps(self):
        return int(self.total_steps) + int(self.som_total_steps)

    def _init_weights(self):
        self.hm_area_ = HMArea(self.params)
        self.hm_area_.init_weights(self.rng_)
        self.som_area_ = SOMArea(self.params)
        self.som_area_.init_weights(self.rng_, self.n_hidden)
        # the other maps have their own generators, so rng_ (the HM area's sleep centres)
        # runs as with one map: map 0 and the HM area are those som_maps=1 learns
        self.som_others_ = []
        for k in range(1, int(self.params["som_maps"])):
            area = SOMArea(self.params)
            area.init_weights(np.random.default_rng(k), self.n_hidden)
            self.som_others_.append(area)
        # -1: no practice yet (a success rate is >= 0)
        self.som_validation_ = np.full((int(self.params["som_maps"]), len(WORDS)), -1.0,
                                       np.float32)
        self.som_readout_validation_ = np.full((len(SOM_ANSWERS) - 1, len(WORDS)), -1.0,
                                               np.float32)

    def _learn(self, Z, changed):
        """Online: the first total_steps steps train the HM area, the next som_steps the SOM."""
        hm_left = max(0, self.total_steps - self.n_steps_seen_)
        if hm_left > 0:
            k = min(hm_left, len(Z))
            self._learn_hm(Z[:k], changed[:k])
            Z, changed = Z[k:], changed[k:]
        if len(Z):
            self._learn_som(Z)

    def _learn_som(self, Z):
        """Every SOM map on the block (HM frozen); the map choice once the schedule ends.

        Map k learns the part of the block from its start (:meth:`som_offset`) on, on a
        schedule of the ``som_total_steps - som_offset(k)`` SOM steps from there.
        """
        t0 = self.n_steps_seen_ - self.total_steps
        r = self.hm_activation(Z[:, V], Z[:, M])
        keys = {}

        def r_key(skip):
            def coded(steps):           # maps with the same fine-phase steps: coded once
                key = (skip, steps.tobytes())
                if key not in keys:
                    keys[key] = self.hm_activation(Z[skip:][steps][:, V])
                return keys[key]
            return coded
        for k, area in enumerate(self.som_maps_in_draw_order()):
            start = self.som_offset(k)
            # map 0 learns every SOM block (t0 < 0 when fit had fewer steps than total_steps)
            skip = max(0, start - t0) if start else 0
            if skip < len(Z):           # a later map starts further on the stream
                area.learn(Z[skip:, L], r[skip:], t0 + skip - start,
                           self.som_total_steps - start, self._kernels, r_key=r_key(skip))
        self.n_steps_seen_ += len(Z)
        if (self.som_others_ and self.n_steps_seen_ >= self.n_training_steps
                and not practice.validated(self.som_validation_)):
            self._choose_som_map()

    def _choose_som_map(self):
        """Keep the SOM map the student performs best with in its own practice (``som_maps``).

        Each map performs ``som_validation_episodes`` episodes per word, network only, from
        the start states of ``practice.validation_seed(seed)`` (never an evaluation seed), each
        behaviour by the words it was taught (``training_["vocabulary"]``, recorded before
        learning by ``train_one`` and the student node; else its name).  The success rates,
        shape (som_maps, 3) in draw order, become ``som_validation_``; the map with the
        highest mean becomes ``som_area_`` (on a tie the earlier draw) and the others stay in
        ``som_others_``, in draw order.  Why practice and not per-state agreement: a map that
        loses a word is invisible in the agreement (0.967 against 0.960-0.974) and plain in
        closed-loop success (docs/models.md).
        """
        maps = [self.som_area_, *self.som_others_]
        # the words it learned (a vocabulary the trainer or the node recorded before learning)
        said = practice.taught_words(self)
        scores = np.empty((len(maps), len(WORDS)), np.float32)
        self._practising = True         # each map practises alone, whatever the read-out
        try:
            for k, area in enumerate(maps):
                self.som_area_ = area
                scores[k] = practice_success(self, WORDS, self.params["som_validation_episodes"],
                                             practice.validation_seed(self.seed), said=said)
        finally:
            self.som_area_ = maps[0]
            self._practising = False
        self.som_validation_ = scores
        chosen = practice.kept_draw(scores)
        self.som_area_ = maps[chosen]
        self.som_others_ = maps[:chosen] + maps[chosen + 1:]
        self._practise_readouts()

    def _practise_readouts(self):
        """The 'union' and 'mean' read-outs practised as the maps were.

        Their success per word becomes ``som_readout_validation_``.

        Run after the choice (the union's ties go to the kept map), on the same start
        states and words; 'practised' then answers with the best of kept, union and mean.
        Why: the union can lose a word that its kept map performs (seed 210's 'lift' at
        0.555 on a fresh evaluation seed, the kept map 0.995), and the practice that chose
        the map saw each map alone (docs/models.md).
        """
        self.som_readout_validation_ = self.readout_success(
            SOM_ANSWERS[1:], practice.validation_seed(self.seed),
            self.params["som_validation_episodes"], said=practice.taught_words(self))

    def readout_success(self, readouts, seed, episodes, said=None):
        """Network-only success per word of each SOM read-out, shape (len(readouts), 3).

        ``practice_success`` on ``seed``'s start states with ``som_readout`` set to each of
        ``readouts`` in turn (the model's own value after); ``said`` as there.
        """
        own = self.params["som_readout"]
        scores = np.empty((len(readouts), len(WORDS)), np.float32)
        try:
            for i, readout in enumerate(readouts):
                self.params["som_readout"] = readout
                scores[i] = practice_success(self, WORDS, episodes, seed, said=said)
        finally:
            self.params["som_readout"] = own
        return scores

    def _readout_rows(self):
        """The practised success (3, 3) of kept (the kept map's row), union and mean."""
        kept = self.som_validation_[practice.kept_draw(self.som_validation_)]
        return np.vstack([kept, self.som_readout_validation_])

    def som_readout_in_use(self):
        """The read-out that answers now: 'kept', 'union' or 'mean' (``som_readout``).

        'practised' resolves to the one with the highest mean practice success (kept: the
        kept map's row of ``som_validation_``; the earlier of :data:`SOM_ANSWERS` on a tie).
        A file learned before the read-outs practised (its record at -1) practises them on
        first use: the practice is a fixed function of the weights, seconds long.
        With one map, or while the maps practise one by one, it is 'kept'.
        """
        readout = self.params["som_readout"]
        if self._practising or not self.som_others_:
            return "kept"
        if readout != "practised":
            return readout
        if not practice.validated(self.som_validation_):
            return "kept"                               # no choice yet: the map of draw 0
        if not practice.validated(self.som_readout_validation_):
            self._practise_readouts()
        return SOM_ANSWERS[practice.kept_draw(self._readout_rows())]

    def som_map_choice(self):
        """The map choice of ``som_maps`` > 1 as a dict, or None before it (or with one map).

        ``{"draw": k, "validation_seed", "episodes", "success": [[go, pick, lift] per draw]}``
        (``draw`` the chosen map's index in draw order: 0 is the generator's, k the
        ``default_rng(k)`` draw).
        """
        self._check_fitted()
        return practice.choice_record(self.som_validation_, self.seed,
                                      self.params["som_validation_episodes"])

    def som_readout_choice(self):
        """The practised read-outs as a dict, or None before they practised.

        ``{"readout": the one 'practised' answers with, "success": {kept, union, mean:
        [go, pick, lift]}}`` (kept: the kept map's row of the map choice).  With
        'practised' a file from before practises now (:meth:`som_readout_in_use`).
        """
        self._check_fitted()
        if self.params["som_readout"] == "practised":
            self.som_readout_in_use()
        if not (practice.validated(self.som_validation_) and self.som_others_
                and practice.validated(self.som_readout_validation_)):
            return None
        rows = self._readout_rows()
        return {"readout": SOM_ANSWERS[practice.kept_draw(rows)],
                "success": {r: [round(float(v), 4) for v in row]
                            for r, row in zip(SOM_ANSWERS, rows)}}

    def choices(self):
        choice, readout = self.som_map_choice(), self.som_readout_choice()
        return {**({} if choice is None else {"som_map_choice": choice}),
                **({} if readout is None else {"som_readout_choice": readout})}

    def fit(self, demos, n_steps=None, progress=None, chunk=5000):
        """HM area on the stream, then the SOM on the same stream (HM frozen)."""
        Z, changed = self._encoded(demos, n_steps)
        self._initialise()
        n_hm = min(len(Z), max(0, self.total_steps - self.n_steps_seen_))
        for s in range(0, n_hm, chunk):
            e = min(s + chunk, n_hm)
            self.learn_block(Z[s:e], changed[s:e])          # all HM steps (e <= total_steps)
            if progress is not None:
                progress(e - s)
        # the SOM sees the stream again with the trained HM area
        n_som = min(len(Z), self.som_total_steps)
        for s in range(0, n_som, chunk):
            e = min(s + chunk, n_som)
            self._learn_som(_check_block(Z[s:e], changed[s:e])[0])
            if progress is not None:
                progress(e - s)
        return self

    # -- inference (section 7) -------------------------------------------------
    def _som_winner(self, language, r_hm, present, motor_omitted=False):
        # an HM code of vision alone (performing) with som_key: match the units' keys
        keyed = motor_omitted and bool(self.params["som_key"])
        return self.som_area_.winner(language, r_hm, present, keyed=keyed)

    def answering_maps(self):
        """The SOM maps whose units answer (recognise, perform): the kept map first.

        With ``som_readout="union"`` also every other map that has learned a step (its start,
        :meth:`som_offset`, passed), in draw order; not while the maps practise one by one
        for the choice.
        """
        if self.som_readout_in_use() == "kept":
            return [self.som_area_]
        t = self.n_steps_seen_ - self.total_steps           # SOM steps learned
        return [self.som_area_, *(a for k, a in enumerate(self.som_maps_in_draw_order())
                                  if a is not self.som_area_ and t > self.som_offset(k))]

    def _som_nearest(self, language, r_hm, present, keyed):
        """``(maps, map place (N,), unit (N,))``: each row's nearest unit over the maps.

        Over :meth:`answering_maps`, by :func:`nearest_of` (so the kept map wins ties).
        """
        maps = self.answering_maps()
        return (maps, *nearest_of(a.distances(language, r_hm, present, keyed) for a in maps))

    def _som_read(self, language, r_hm, present, read, motor_omitted=False):
        """``read(map, units)`` of each row's answering unit (:meth:`_som_nearest`).

        With the 'mean' read-out, the mean over :meth:`answering_maps` of each map's read
        of its own winner (:meth:`SOMArea.winner`, the nearest unit as :func:`nearest_of`
        ranks).
        """
        keyed = motor_omitted and bool(self.params["som_key"])
        if self.som_readout_in_use() == "mean":
            reads = [read(a, a.winner(language, r_hm, present, keyed=keyed))
                     for a in self.answering_maps()]
            return np.mean(reads, axis=0, dtype=np.float64).astype(reads[0].dtype)
        maps, at, k = self._som_nearest(language, r_hm, present, keyed)
        return gather_of(at, k, [lambda units, a=a: read(a, units) for a in maps])

    def answering_draw(self, vision, motor=None, language=None):
        """The draw (:meth:`som_maps_in_draw_order`) of the map whose unit answers, (N,).

        For the parts given: vision + motor (recognising), vision + language (performing:
        the motor-omitted HM code, on the keys with ``som_key``) or all three (the SOM's
        training input).  With ``som_readout="kept"`` that is always the kept map's draw;
        with the 'mean' read-out every map answers every row, so it is refused.
        """
        self._check_fitted()
        if self.som_readout_in_use() == "mean":
            raise ValueError("answering_draw: with the 'mean' SOM read-out every map answers "
                             "every row; expected the 'kept' or 'union' read-out")
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        if motor is None and language is None:
            raise ValueError("answering_draw: give motor, language or both besides vision")
        r = self.hm_activation(vision, motor)
        present = "hm" if language is None else "both"
        if language is None:
            language = np.zeros((len(r), LANGUAGE_SIZE), np.float32)
        language = _check_vec("language", language, LANGUAGE_SIZE, True)
        keyed = motor is None and bool(self.params["som_key"])
        maps, at, _ = self._som_nearest(language, r, present, keyed)
        draw = {id(a): d for d, a in enumerate(self.som_maps_in_draw_order())}
        return np.array([draw[id(a)] for a in maps], np.intp)[at]

    def with_map(self, area):
        """A view of the model answering with the SOM map ``area`` alone (its HM area shared).

        For reading one map as the model (the analysis' word regions); it does not learn.
        """
        view = copy.copy(self)
        view.som_area_, view.som_others_ = area, []
        view.params["som_readout"] = "kept"
        return view

    def recognise(self, vision, motor):
        """HM from vision + motor, SOM winner with language omitted, language via the transpose.

        (N, 96), (N, 4) -> (N, 80); the winner over every map with ``som_readout="union"``.
        """
        self._check_fitted()
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        r = self.hm_activation(vision, motor)
        return self._som_read(np.zeros((len(r), LANGUAGE_SIZE), np.float32), r, "hm",
                              SOMArea.language)

    def perform(self, vision, language):
        """Section 7: motor from vision and language, through HM, the SOM winner and W^td.

        HM from vision alone -> SOM winner from language + HM (with ``som_key``: matched on
        the units' keys) -> HM pattern from the winner's weights -> motor through W^td.
        (N, 96), (N, 80) -> (N, 4).
        """
        self._check_fitted()
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        language = _check_vec("language", language, LANGUAGE_SIZE, True)
        r = self.hm_activation(vision)
        return self.hm_area_.motor(self._som_read(language, r, "both", SOMArea.hm_pattern,
                                                  motor_omitted=True))

    def hidden_activation(self, vision=None, motor=None, language=None, area="hm"):
        """HM activation, or the SOM winner one-hot.

        HM activation in observation is from vision + motor; in performance it is the SOM
        winner's HM pattern when language is given and motor is not (with
        ``som_readout="union"`` the answering unit's, which drives the motor).  The SOM
        one-hot is the kept map's winner (the map the figures draw), as single `best`'s
        hidden activation is its kept layer's.  With the 'mean' read-out the HM activation
        is the mean of the maps' winners' patterns.
        """
        self._check_fitted()
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        if language is not None and motor is None:
            language = _check_vec("language", language, LANGUAGE_SIZE, True)
            r = self.hm_activation(vision)
            k = self._som_winner(language, r, "both", motor_omitted=True)
            hm = self._som_read(language, r, "both", SOMArea.hm_pattern, motor_omitted=True)
        else:
            hm = self.hm_activation(vision, motor)
            k = self._som_winner(np.zeros((len(hm), LANGUAGE_SIZE), np.float32), hm, "hm")
        if area == "hm":
            return hm
        out = np.zeros((len(k), self.n_som), np.float32)
        out[np.arange(len(k)), k] = 1
        return out


MODELS = {"single": SingleLayerStudent, "hierarchical": HierarchicalStudent,
          "hm-pick": HMAreaStudent}


def make_model(name, **kwargs):
    """Construct a model by its command-line name ('single', 'hierarchical', 'hm-pick')."""
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}: expected one of {sorted(MODELS)}")
    return MODELS[name](**kwargs)


def _one_line(exc):
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _read_weight_file(path):
    """``(arrays, meta)`` of a weight file, or a one-line ``ValueError`` saying what is wrong."""
    with open(path, "rb") as fh:                    # FileNotFoundError etc. pass through
        head = fh.read(4)
    if head[:2] != b"PK":                           # every .npz is a zip archive
        raise ValueError(f"{path}: not a MirrorBot weight file (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except Exception as exc:  # zip/npy errors: a cut-short or damaged file
        why = "it holds Python objects, not arrays" if "pickle" in str(exc) else _one_line(exc)
        raise ValueError(f"{path}: not a readable MirrorBot weight file (truncated or "
                         f"corrupted: {why})") from None
    if "meta" not in data:
        raise ValueError(f"{path}: no 'meta' entry -- not a MirrorBot weight file")
    try:
        meta = json.loads(str(data.pop("meta")))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: corrupted metadata ({exc})") from None
    return data, meta


#: Hyperparameters added after weight files were shipped, and the value that is the behaviour
#: before they existed (a file without the key was trained so).
LEGACY_DEFAULTS = {"init_selection": "random", "init_order": "random", "som_key": False,
                   "recovery_run": 1.0, "init_block": 5000, "motor_readout": "argmax",
                   "omitted_readout": False, "som_maps": 1, "candidates": 1,
                   "candidate_readout": "kept", "som_stagger": 0.0, "som_readout": "kept"}
#: Arrays added after weight files were shipped: a file without them loads them as initialised
#: (zeros: no key was learned, so ``som_key`` reads the units' weights; no read-out was
#: learned, so ``omitted_readout`` is off, from LEGACY_DEFAULTS; one SOM map, ``som_maps``
#: 1 from LEGACY_DEFAULTS, so no other maps and no validation; likewise one single layer,
#: ``candidates`` 1).
LEGACY_ARRAYS = ("som_key_sum_", "som_key_count_", "w_td_omitted_", "som_others_w_",
                 "som_others_key_sum_", "som_others_key_count_", "som_validation_",
                 "candidates_w_bu_", "candidates_w_td_", "candidate_validation_",
                 "som_readout_validation_")


def _check_meta_fields(path, meta):
    """The metadata fields ``load_model`` reads, of the types it needs (one-line ValueError).

    The checksum covers the arrays only, so an edited metadata entry is caught here.
    """
    if not isinstance(meta.get("params"), dict):
        raise ValueError(f"{path}: metadata 'params' is {type(meta.get('params')).__name__}, "
                         "expected an object of hyperparameters")
    steps = meta.get("n_steps_seen")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ValueError(f"{path}: metadata 'n_steps_seen' is {steps!r}, expected an int >= 0")
    if not isinstance(meta.get("training", {}), dict):
        raise ValueError(f"{path}: metadata 'training' is "
                         f"{type(meta.get('training')).__name__}, expected an object")


def load_model(path):
    """Load a model saved with ``save``; picks the class from the file.

    The loaded model answers exactly as the saved one and, fed the steps that follow in
    the same blocks, keeps learning exactly as the saved one would have (weights, step
    count and generator state are restored).

    Raises
    ------
    ValueError
        One line naming the file: not an .npz archive, truncated or corrupted, of an
        unknown model or code version, hyperparameters out of range, arrays of the wrong
        shape, or a checksum that does not match.
    """
    path = os.fspath(path)
    data, meta = _read_weight_file(path)
    model = meta.get("model")
    if model not in MODELS:
        raise ValueError(f"{path}: unknown model {model!r}, expected one of {sorted(MODELS)}")
    if meta.get("code_version") != CODE_VERSION:
        raise ValueError(f"{path}: written by code version {meta.get('code_version')!r}, "
                         f"this code reads version {CODE_VERSION}")
    if meta.get("input_layout") != INPUT_LAYOUT:
        raise ValueError(
            f"{path}: input layout {meta.get('input_layout')} differs from {INPUT_LAYOUT}")
    cls = MODELS[model]
    missing = [k for k in cls.ARRAYS if k not in data and k not in LEGACY_ARRAYS]
    if missing:
        raise ValueError(f"{path}: model {model!r} needs arrays {missing}, the file lacks them")
    if _checksum({k: data[k] for k in cls.ARRAYS if k in data}) != meta.get("checksum"):
        raise ValueError(f"{path}: checksum mismatch -- the weights are corrupted or were edited")
    _check_meta_fields(path, meta)
    # a file written before a hyperparameter existed was trained as its old behaviour
    params = {**{k: v for k, v in LEGACY_DEFAULTS.items() if k in cls.PAPER}, **meta["params"]}
    try:
        obj = cls(**params)
        obj._initialise()        # validates; the expected shapes from the hyperparameters
    except (ValueError, TypeError, KeyError) as exc:
        raise ValueError(f"{path}: {_one_line(exc)}") from None
    for k in cls.ARRAYS:
        if k not in data:                  # a LEGACY_ARRAYS entry: keep it as initialised
            continue
        expected = getattr(obj, k).shape
        if data[k].shape != expected:
            raise ValueError(f"{path}: array {k} has shape {data[k].shape}, the model's "
                             f"hyperparameters need {expected}")
        setattr(obj, k, np.ascontiguousarray(data[k], dtype=np.float32))
    obj.n_steps_seen_ = int(meta["n_steps_seen"])
    obj.training_ = dict(meta.get("training", {}))
    others = obj._other_generators()
    states = meta.get("other_rng_states", [])
    if not isinstance(states, list) or len(states) != len(others):
        raise ValueError(f"{path}: metadata 'other_rng_states' holds "
                         f"{len(states) if isinstance(states, list) else states!r} generator "
                         f"states, the model's hyperparameters need {len(others)}")
    try:
        obj.rng_.bit_generator.state = meta["rng_state"]
        for g, state in zip(others, states):
            g.bit_generator.state = state
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: unreadable generator state ({_one_line(exc)})") from None
    for k, c in enumerate(getattr(obj, "candidates_", []), start=1):
        # the other layers are where the model is, each from where it started
        c.n_steps_seen_ = max(0, obj.n_steps_seen_ - obj.candidate_offset(k))
    return obj
