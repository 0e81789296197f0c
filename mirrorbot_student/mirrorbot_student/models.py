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

The module imports no ROS.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile

import numpy as np

from . import kernels as _ref_kernels

#: Version of the weight-file format and of the learning code that writes it.
CODE_VERSION = 1

VISION_SIZE, MOTOR_SIZE, LANGUAGE_SIZE = 96, 4, 80
INPUT_SIZE = VISION_SIZE + MOTOR_SIZE + LANGUAGE_SIZE
V = slice(0, VISION_SIZE)
M = slice(VISION_SIZE, VISION_SIZE + MOTOR_SIZE)
L = slice(VISION_SIZE + MOTOR_SIZE, INPUT_SIZE)
INPUT_LAYOUT = {"vision": [0, VISION_SIZE], "motor": [VISION_SIZE, VISION_SIZE + MOTOR_SIZE],
                "language": [VISION_SIZE + MOTOR_SIZE, INPUT_SIZE]}
WORDS = ("go", "pick", "lift")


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
                raise ValueError(f"backend='fast' requested but kernels_fast is unavailable: {exc}")
            return _ref_kernels
    raise ValueError(f"backend must be 'auto', 'reference' or 'fast', got {backend!r}")


def rate_schedule(start, n, total, base, anneal_fraction):
    """Per-step factor of the learning rates: 1, then linearly to 0 over the last
    ``anneal_fraction`` of ``total`` steps (section 5.3).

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
    """All winner envelopes at once: column ``k`` is ``kernels.envelope(grid, k)``, shape (H, H)."""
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
    from .codes import motor_code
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
    Z = np.zeros((n, INPUT_SIZE), dtype=np.float32)
    Z[:, V] = vision_batch(pose)
    mcodes = np.stack([motor_code(a) for a in range(MOTOR_SIZE)]).astype(np.float32)
    Z[:, M] = mcodes[action.astype(int)]
    lcodes = word_codes()
    idx = np.array([WORDS.index(str(w)) for w in word]) if n else np.zeros(0, int)
    Z[:, L] = lcodes[idx]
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


#: The string-valued hyperparameters and the values each may take.
CHOICES = {"eq2_sign": ("corrected", "printed"), "winner_rule": ("dot", "reconstruction"),
           "decay_mode": ("inside", "outside"), "eq2_rule": _ref_kernels.EQ2_RULES}


def check_choice(name, value):
    """ValueError unless ``value`` is one of :data:`CHOICES` ``[name]``."""
    allowed = CHOICES[name]
    if value not in allowed:
        raise ValueError(f"{name} must be {' or '.join(repr(a) for a in allowed)}, got {value!r}")


def _check_params(p, positive):
    """The string choices present in ``p`` and the ``positive`` numbers, with clear errors."""
    for name in CHOICES:
        if name in p:
            check_choice(name, p[name])
    for k in positive:
        if not p[k] > 0:
            raise ValueError(f"{k} must be > 0, got {p[k]!r}")


def _choose(motor, previous_action, no_turn_reversal):
    a = int(np.argmax(motor))
    # turn right = 2, turn left = 3: a right-left-right... 2-cycle is absorbing
    if no_turn_reversal and previous_action in (2, 3) and a in (2, 3) and a != previous_action:
        a = int(previous_action)
    return a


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

    Parameters
    ----------
    no_turn_reversal, cycle_escape : bool
    """

    def __init__(self, no_turn_reversal=False, cycle_escape=False):
        self.no_turn_reversal = bool(no_turn_reversal)
        self.cycle_escape = bool(cycle_escape)
        self.previous_action = None
        self.tried_ = {}             # perceived state (vision code bytes) -> actions taken there

    def choose(self, motor, vision):
        """Action to execute for motor activations ``motor`` (4,) in state ``vision`` (96,)."""
        motor = np.asarray(motor, dtype=np.float64)
        a = _choose(motor, self.previous_action, self.no_turn_reversal)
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
    """The action executed for motor activations (4,): the strongest unit, or the
    :class:`ActionMemory`'s choice when there is one."""
    return int(np.argmax(motor)) if memory is None else memory.choose(motor, vision)


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {o!r}")


# --------------------------------------------------------------------------- base
class _StudentBase:
    """Shared machinery: configs, schedules, save/load, convenience read-outs."""

    MODEL = None          # name in the weight file
    PAPER = {}            # hyperparameters as printed
    BEST = {}             # overrides of the 'best' configuration
    ARRAYS = ()           # learned arrays saved to .npz

    def __init__(self, config="paper", seed=0, total_steps=500_000, backend="auto", **overrides):
        if config not in ("paper", "best"):
            raise ValueError(f"config must be 'paper' or 'best', got {config!r}")
        params = dict(self.PAPER)
        if config == "best":
            params.update(self.BEST)
        unknown = set(overrides) - set(params)
        if unknown:
            raise ValueError(f"unknown hyperparameter(s) {sorted(unknown)} for {type(self).__name__}; "
                             f"known: {sorted(params)}")
        params.update(overrides)
        self.config = config
        self.seed = seed
        self.total_steps = total_steps
        self.backend = backend
        self.params = params

    # -- hyperparameters -------------------------------------------------------
    def get_params(self):
        """All hyperparameters as a JSON-serialisable dict."""
        return {"config": self.config, "seed": self.seed, "total_steps": self.total_steps,
                "backend": self.backend, **self.params}

    def __getattr__(self, name):
        params = self.__dict__.get("params")
        if params is not None and name in params:
            return params[name]
        raise AttributeError(name)

    def _validate_common(self):
        if not isinstance(self.total_steps, (int, np.integer)) or self.total_steps <= 0:
            raise ValueError(f"total_steps must be a positive int, got {self.total_steps!r}")
        self._kernels = get_kernels(self.backend)

    def _ensure_init(self):
        if not hasattr(self, "n_steps_seen_"):
            self._validate_common()
            self.rng_ = np.random.default_rng(self.seed)
            self._init_weights()
            self.n_steps_seen_ = 0
        elif not hasattr(self, "_kernels"):
            self._kernels = get_kernels(self.backend)

    def _check_fitted(self):
        if not hasattr(self, "n_steps_seen_"):
            raise ValueError(f"this {type(self).__name__} is not trained yet: call fit or partial_fit")
        if not hasattr(self, "_kernels"):
            self._kernels = get_kernels(self.backend)

    # -- input weighting (a 'best' option; identity in 'paper') ----------------
    def _weights_vector(self):
        w = np.ones(INPUT_SIZE, dtype=np.float32)
        vw, mw, lw = self.params.get("modality_weights", (1.0, 1.0, 1.0))
        w[V], w[M], w[L] = vw, mw, lw
        return w

    # -- training --------------------------------------------------------------
    def partial_fit(self, vision, motor, language, motor_changed=False):
        """Learn from one demonstration step.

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
        self._ensure_init()
        self._train_block(z[None, :], np.array([bool(motor_changed)]))
        return self

    def fit(self, demos, n_steps=None, progress=None, chunk=5000):
        """Learn from a whole demonstration dataset (one pass, in order).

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
        self._ensure_init()
        self._fit_encoded(Z, changed, progress, chunk)
        return self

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

    def _fit_encoded(self, Z, changed, progress, chunk):
        for s in range(0, len(Z), chunk):
            self._train_block(Z[s:s + chunk], changed[s:s + chunk])
            if progress is not None:
                progress(min(chunk, len(Z) - s))

    # -- convenience read-outs -------------------------------------------------
    def recognise_word(self, vision, motor):
        """Word recognised from one step of vision + motor: ``(word, confidence)``."""
        act = self.recognise(_check_vec("vision", vision, VISION_SIZE, False)[None],
                             _check_vec("motor", motor, MOTOR_SIZE, False)[None])[0]
        return decode_word(act)

    def new_memory(self):
        """A fresh :class:`ActionMemory` for one performed behaviour, per this model's options."""
        return ActionMemory(self.params.get("no_turn_reversal", False),
                            self.params.get("cycle_escape", False))

    def act(self, vision, word, memory=None):
        """Action (0..3) for one state and instruction word: the strongest motor unit.

        ``memory`` (from :meth:`new_memory`, one per episode) applies the controller options
        ``no_turn_reversal`` and ``cycle_escape`` (an action history; the paper notes history
        would disambiguate, section 7); without it the choice is memoryless."""
        from .codes import language_code
        lang = np.asarray(language_code(word), dtype=np.float32)
        v = _check_vec("vision", vision, VISION_SIZE, False)
        return _execute(self.perform(v[None], lang[None])[0], v, memory)

    # -- persistence -----------------------------------------------------------
    def _meta(self):
        return {"model": self.MODEL, "code_version": CODE_VERSION, "params": self.get_params(),
                "input_layout": INPUT_LAYOUT, "n_steps_seen": int(self.n_steps_seen_),
                "rng_state": self.rng_.bit_generator.state,
                "shapes": {k: list(getattr(self, k).shape) for k in self.ARRAYS}}

    def save(self, path):
        """Write weights + hyperparameters to ``path`` (.npz) atomically."""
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
        os.chmod(tmp, 0o666 & ~umask)       # mkstemp makes 0600; a weight file is shareable
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, meta=np.array(json.dumps(meta, default=_json_default)), **arrays)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path


def _checksum(arrays):
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


# --------------------------------------------------------------------------- single layer
class SingleLayerStudent(_StudentBase):
    """Single-layer associator (Fig. 5a): one hidden area over vision + motor + language.

    Hyperparameters (``paper`` values; ``best`` deviations in :attr:`BEST`)
    ----------------------------------------------------------------------
    grid_shape : (16, 48)      hidden area
    eta : 0.001                wake rate, Eq. (1)
    eps : 0.01                 sleep rate, Eq. (2)
    motor_boost : 5.0          eta factor when the teacher's motor unit changes
    anneal_fraction : 0.25     rates fall linearly to 0 over this last fraction
    sigma_wake : 1.0           wake/sleep envelope width (grid units; not printed)
    sigma_sleep : 1.0          sleep blob width (not printed)
    trunc : 1e-6               envelope window (the paper prints none; 1e-6 is indistinguishable
                               from none, 0.01 is not: docs/performance.md)
    eq2_sign : "corrected"     "printed" runs Eq. (2) as printed, eps (w - z^r) r~
    init_td : 0.01             W^td initialised uniform in [0, init_td)
    modality_weights : (1, 1, 1)   scale of (vision, motor, language) in z  [best option]
    winner_rule : "dot"        "reconstruction": test-time winner by the smallest
                               reconstruction error on the present modalities   [best option]
    sigma_wake_start : None    anneal the envelope from this width to sigma_wake   [best option]
    recovery : 0.0             fraction of recovery demonstrations (used by the trainer)  [best]
    """

    MODEL = "single"
    PAPER = dict(grid_shape=(16, 48), eta=0.001, eps=0.01, motor_boost=5.0, anneal_fraction=0.25,
                 sigma_wake=1.0, sigma_sleep=1.0, trunc=1e-6, eq2_sign="corrected", init_td=0.01,
                 modality_weights=(1.0, 1.0, 1.0), winner_rule="dot", sigma_wake_start=None,
                 recovery=0.0, init_from_data=False, no_turn_reversal=False, cycle_escape=False)
    BEST = dict(winner_rule="reconstruction", modality_weights=(2.0, 3.0, 1.0), init_from_data=True,
                sigma_wake=0.5, sigma_sleep=0.5, recovery=0.1, no_turn_reversal=True,
                cycle_escape=True)
    ARRAYS = ("w_bu_", "w_td_")

    def _init_weights(self):
        p = self.params
        rows, cols = (int(v) for v in p["grid_shape"])
        if rows <= 0 or cols <= 0:
            raise ValueError(f"grid_shape must be two positive ints, got {p['grid_shape']!r}")
        _check_params(p, positive=("eta", "eps", "sigma_wake", "sigma_sleep"))
        H = rows * cols
        w = self.rng_.random((H, INPUT_SIZE)).astype(np.float32)
        self.w_bu_ = w / np.linalg.norm(w, axis=1, keepdims=True)
        self.w_td_ = (self.rng_.random((INPUT_SIZE, H)) * p["init_td"]).astype(np.float32)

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

    def _train_block(self, Z, changed):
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
        wk, sk = self._kernels.train_single(
            self.w_bu_, self.w_td_, Zw, eta.astype(np.float32), eps.astype(np.float32), centres,
            tuple(int(v) for v in p["grid_shape"]), self._sigma_at(t0), float(p["sigma_sleep"]),
            float(p["trunc"]))
        self.n_steps_seen_ += T
        self._proto = None
        return wk, sk

    def _fit_encoded(self, Z, changed, progress, chunk):
        if self.params["init_from_data"] and self.n_steps_seen_ == 0 and len(Z) >= self.n_hidden:
            # 'best' option: every unit starts as a random training input (no dead units
            # from a random start): W^td columns = inputs, W^bu rows = the same, unit length
            pick = self.rng_.choice(len(Z), self.n_hidden, replace=False)
            X = Z[pick] * self._weights_vector()[None, :]
            self.w_td_[:] = X.T
            self.w_bu_[:] = X / np.maximum(np.linalg.norm(X, axis=1, keepdims=True), 1e-12)
        if self.params["sigma_wake_start"] is not None:
            chunk = min(chunk, max(100, self.total_steps // 200))  # envelope annealed per chunk
        super()._fit_encoded(Z, changed, progress, chunk)

    # -- inference -------------------------------------------------------------
    def _prototypes(self):
        """W^td r^c(k) for every winner k, shape (D, H), in the weighted input space."""
        if getattr(self, "_proto", None) is None:
            G = envelope_matrix(self.params["grid_shape"], self.params["sigma_wake"],
                                self.params["trunc"])
            self._proto = self.w_td_ @ G
        return self._proto

    def _winners(self, z, mask):
        """Winner units for inputs z (N, D) (weighted; omitted parts zero); mask (D,) 1 = present."""
        if self.params["winner_rule"] == "dot":
            return np.argmax(z @ self.w_bu_.T, axis=1)
        P = self._prototypes()                              # (D, H)
        Pm = P * mask[:, None]
        # ||z_m - P_m k||^2 = ||z_m||^2 - 2 z_m.P_k + ||P_m k||^2 ; first term is constant in k
        d = -2.0 * (z * mask[None, :]) @ Pm + (Pm ** 2).sum(axis=0)[None, :]
        return np.argmin(d, axis=1)

    def _readout(self, z, mask):
        self._check_fitted()
        k = self._winners(z, mask)
        out = self._prototypes()[:, k].T                    # z~ = W^td r^c   (N, D)
        return out / self._weights_vector()[None, :], k

    def _input(self, vision=None, motor=None, language=None, n=None):
        z = np.zeros((n, INPUT_SIZE), dtype=np.float32)
        mask = np.zeros(INPUT_SIZE, dtype=np.float32)
        for part, sl, size, name in ((vision, V, VISION_SIZE, "vision"), (motor, M, MOTOR_SIZE, "motor"),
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
        n = len(_check_vec("vision", vision, VISION_SIZE, True)) if vision is not None else 1
        z, mask = self._input(vision, motor, language, n=n)
        self._check_fitted()
        k = self._winners(z, mask)
        G = envelope_matrix(self.params["grid_shape"], self.params["sigma_wake"], self.params["trunc"])
        return G[:, k].T

    def sleep_consistency(self, n=500, seed=0):
        """Fraction of random sleep blobs whose generated input W^bu maps back within one unit
        of the blob centre (how well W^bu recognises what W^td generates; Eq. 2 sign check)."""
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


# --------------------------------------------------------------------------- HM area
class HMAreaStudent(_StudentBase):
    """The HM area alone (Fig. 5b lower half) over vision + motor: the 'hm-pick' experiment.

    Hyperparameters: grid_shape (32, 32), eta 0.001, eps 0.01, motor_boost 5, anneal_fraction 0.25,
    beta 2, n 64 (sparse transfer), decay 0.015 with decay_mode "inside" (Δw = η(… − 0.015 w))
    or "outside" (Δw = η(…) − 0.015 w), sigma_sleep 1.0, init_bu / init_td 0.01,
    eq2_sign "corrected", modality_weights (vision, motor) scale.
    """

    MODEL = "hm-pick"
    PAPER = dict(grid_shape=(32, 32), eta=0.001, eps=0.01, motor_boost=5.0, anneal_fraction=0.25,
                 beta=2.0, n=64.0, decay=0.015, decay_mode="inside", sigma_sleep=1.0,
                 init_bu=0.01, init_td=0.01, eq2_sign="corrected", modality_weights=(1.0, 1.0, 1.0),
                 recovery=0.0, bu_norm=None, norm_every=50, target_activity=None,
                 no_turn_reversal=False, cycle_escape=False, eq2_rule="toward",
                 init_bu_from_data=False, init_td_from_data=False)
    BEST = dict(bu_norm=1.0, target_activity=0.02, beta=20.0, no_turn_reversal=True,
                cycle_escape=True, recovery=0.2, eq2_rule="toward", sigma_sleep=1.0)
    ARRAYS = ("w_bu_", "w_td_", "hm_n_")
    HM_D = VISION_SIZE + MOTOR_SIZE

    @property
    def n_hidden(self):
        return int(self.params["grid_shape"][0]) * int(self.params["grid_shape"][1])

    def _init_weights(self):
        p = self.params
        _check_params(p, positive=("beta", "n", "eta", "eps"))
        H = self.n_hidden
        self.w_bu_ = (self.rng_.random((H, self.HM_D)) * p["init_bu"]).astype(np.float32)
        self.w_td_ = (self.rng_.random((self.HM_D, H)) * p["init_td"]).astype(np.float32)
        self.hm_n_ = np.array([p["n"], p["n"]], np.float32)   # [with motor, motor omitted]
        self._n_fresh = True
        if p["bu_norm"] is not None:
            self._renorm_bu()

    def _hm_weights(self):
        return self._weights_vector()[: self.HM_D]

    def _init_hm_from_data(self, Zhm):
        """Data initialisation of the HM area (options ``init_bu_from_data`` /
        ``init_td_from_data``), once, before the first step: every unit starts tuned to one
        random training input [vision, motor] (W^bu row = it at unit length, W^td column = it).
        With tiny uniform weights all units start identical and receive identical updates."""
        p = self.params
        if self.n_steps_seen_ or getattr(self, "_hm_data_init_done", False) or len(Zhm) == 0 \
                or not (p["init_bu_from_data"] or p["init_td_from_data"]):
            return
        H = self.n_hidden
        pick = self.rng_.choice(len(Zhm), H, replace=len(Zhm) < H)
        X = np.asarray(Zhm[pick, : self.HM_D], np.float32) * self._hm_weights()[None, :]
        if p["init_bu_from_data"]:
            self.w_bu_[:] = X / np.maximum(np.linalg.norm(X, axis=1, keepdims=True), 1e-12)
            if p["bu_norm"] is not None:
                self._renorm_bu()
        if p["init_td_from_data"]:
            self.w_td_[:] = X.T
        self._hm_data_init_done = True

    def _train_hm_block(self, Zhm, changed):
        p = self.params
        self._init_hm_from_data(Zhm)
        T = len(Zhm)
        t0 = self.n_steps_seen_
        total = self._hm_total()
        eta = rate_schedule(t0, T, total, p["eta"], p["anneal_fraction"])
        eta = np.where(changed, eta * p["motor_boost"], eta)
        eps = rate_schedule(t0, T, total, p["eps"], p["anneal_fraction"])
        if p["eq2_sign"] == "printed":
            eps = -eps
        decay = p["decay"]
        if p["decay_mode"] == "outside":
            # the kernel multiplies decay by the step's rate; undo it for the base rate
            decay = p["decay"] / p["eta"]
        centres = self.rng_.integers(0, self.n_hidden, T).astype(np.int64)
        Zw = np.ascontiguousarray(Zhm * self._hm_weights()[None, :], dtype=np.float32)
        eta, eps = eta.astype(np.float32), eps.astype(np.float32)
        args = (tuple(int(v) for v in p["grid_shape"]), float(p["beta"]), float(self.hm_n_[0]),
                float(decay), float(p["sigma_sleep"]), p["eq2_rule"])
        if p["bu_norm"] is None and p["target_activity"] is None:
            out = self._kernels.train_hm(self.w_bu_, self.w_td_, Zw, eta, eps, centres, *args)
        else:
            # 'best' option bu_norm: W^bu rows rescaled to length bu_norm every norm_every
            # steps, so r^l = W^bu z can reach the steep part of the transfer function
            out = np.empty(T)
            step = max(1, int(p["norm_every"]))
            for s in range(0, T, step):
                e = min(T, s + step)
                if p["target_activity"] is not None:
                    # 'best' option: lateral inhibition as an adaptive sparseness n, chosen so
                    # the mean activity on these inputs is target_activity
                    self._adapt_n(Zw[s:e:max(1, step // 8)])   # a few inputs suffice (EMA)
                    args = (args[0], args[1], float(self.hm_n_[0])) + args[3:]
                out[s:e] = self._kernels.train_hm(self.w_bu_, self.w_td_, Zw[s:e], eta[s:e], eps[s:e],
                                                  centres[s:e], *args)
                if p["bu_norm"] is not None:
                    self._renorm_bu()
        if p["target_activity"] is not None:
            # the same lateral inhibition when the motor input is omitted (performance):
            # its own sparseness, so the HM code keeps its activity level (section 7)
            Zv = Zw[-500:].copy()
            Zv[:, M] = 0
            self.hm_n_[1] = np.float32(np.exp(self._solve_log_n(Zv)))
        else:
            self.hm_n_[1] = self.hm_n_[0]
        self.n_steps_seen_ += T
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

    def _adapt_n(self, Zw):
        """Lateral inhibition as an adaptive sparseness n (smoothed over chunks)."""
        log_n = self._solve_log_n(Zw)
        if not self._n_fresh:
            log_n = 0.9 * np.log(self.hm_n_[0]) + 0.1 * log_n
        self.hm_n_[0] = np.float32(np.exp(log_n))
        self._n_fresh = False

    def _renorm_bu(self):
        norms = np.linalg.norm(self.w_bu_, axis=1, keepdims=True)
        np.divide(self.w_bu_ * np.float32(self.params["bu_norm"]), norms, out=self.w_bu_, where=norms > 0)

    def _hm_total(self):
        return self.total_steps

    def _fit_encoded(self, Z, changed, progress, chunk):
        self._init_hm_from_data(Z[:, : self.HM_D])       # from the whole stream, not one chunk
        super()._fit_encoded(Z, changed, progress, chunk)

    def _train_block(self, Z, changed):
        return self._train_hm_block(Z[:, : self.HM_D], changed)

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
    def hm_activation(self, vision, motor=None):
        """Sparse HM activation r^s from vision (+ motor, zeros when omitted), shape (N, 1024)."""
        self._check_fitted()
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        z = np.zeros((len(vision), self.HM_D), dtype=np.float32)
        z[:, V] = vision
        if motor is not None:
            z[:, M] = _check_vec("motor", motor, MOTOR_SIZE, True)
        z *= self._hm_weights()[None, :]
        n = self.hm_n_[0] if motor is not None else self.hm_n_[1]
        return _ref_kernels.transfer(z @ self.w_bu_.T, self.params["beta"], float(n))

    def perform(self, vision, language=None):
        """Motor activation W^td r^s from vision alone (the behaviour is implicit), (N, 4)."""
        r = self.hm_activation(vision)
        return (r @ self.w_td_[M].T) / self._hm_weights()[M][None, :]

    def act(self, vision, word="pick", memory=None):
        v = _check_vec("vision", vision, VISION_SIZE, False)
        return _execute(self.perform(v[None])[0], v, memory)

    def recognise(self, vision, motor):
        raise ValueError("an HM area alone has no language area: it cannot recognise words "
                         "(train the 'hierarchical' model for recognition)")

    def hidden_activation(self, vision=None, motor=None, language=None):
        return self.hm_activation(vision, motor)


# --------------------------------------------------------------------------- hierarchical
class HierarchicalStudent(HMAreaStudent):
    """HM area (vision + motor, sparse) + SOM area over [language, HM activation] (Fig. 5b).

    Training: the HM area for ``total_steps`` steps first, then the SOM (frozen HM) for
    ``min(som_steps, total_steps)`` steps (som_steps default 500k, the paper's training length) on the same stream.  SOM: alpha 0.01,
    sigma 12 -> 0.1 exponentially over the first ``som_coarse_fraction`` of its steps,
    then 0.1 -> 0.01 ("finer training").

    Extra hyperparameters: som_grid (24, 24), som_alpha 0.01, som_sigma (12, 0.1, 0.01),
    som_coarse_fraction 0.8, som_trunc 0.01, som_steps 500000, som_init 0.01,
    som_language_weight 1.0 (scale of the language part of the SOM input)  [best option],
    som_mask_omitted False (winner ignores the omitted part instead of matching zeros) [best].
    """

    MODEL = "hierarchical"
    PAPER = dict(HMAreaStudent.PAPER, som_grid=(24, 24), som_alpha=0.01,
                 som_sigma=(12.0, 0.1, 0.01), som_coarse_fraction=0.8, som_trunc=0.01,
                 som_steps=500_000, som_init=0.01, som_language_weight=1.0, som_mask_omitted=True,
                 # the faithful reading that learns (issue 16, docs/models.md): Eq. (2) as the
                 # standard wake-sleep delta rule with a sleep blob wide enough (sigma 2 = 21
                 # units); the SOM winner ignores the omitted modality (Euclidean 'omitted')
                 eq2_rule="delta", sigma_sleep=2.0)
    BEST = dict(HMAreaStudent.BEST, som_mask_omitted=True)
    ARRAYS = ("w_bu_", "w_td_", "hm_n_", "w_som_")

    @property
    def n_som(self):
        return int(self.params["som_grid"][0]) * int(self.params["som_grid"][1])

    def _som_total(self):
        s = self.params["som_steps"]
        # never more SOM steps than the HM area had (short runs keep the whole sigma schedule)
        return self.total_steps if s is None else min(int(s), int(self.total_steps))

    def _init_weights(self):
        super()._init_weights()
        D = LANGUAGE_SIZE + self.n_hidden
        self.w_som_ = (self.rng_.random((self.n_som, D)) * self.params["som_init"]).astype(np.float32)

    def _som_schedule(self, t0, T):
        p = self.params
        s0, s1, s2 = (float(v) for v in p["som_sigma"])
        total = self._som_total()
        t = np.arange(t0, t0 + T, dtype=np.float64)
        nc = p["som_coarse_fraction"] * total
        f1 = np.clip(t / max(nc, 1.0), 0, 1)
        f2 = np.clip((t - nc) / max(total - nc, 1.0), 0, 1)
        sigma = np.where(t < nc, s0 * (s1 / s0) ** f1, s1 * (s2 / s1) ** f2)
        alpha = np.full(T, float(p["som_alpha"]))
        return alpha.astype(np.float32), sigma.astype(np.float32)

    def _som_input(self, language, r_hm):
        lw = float(self.params["som_language_weight"])
        return np.concatenate([np.asarray(language, np.float32) * lw, r_hm], axis=1).astype(np.float32)

    def _train_block(self, Z, changed):
        """Online: the first total_steps steps train the HM area, the next som_steps the SOM."""
        hm_left = max(0, self.total_steps - self.n_steps_seen_)
        if hm_left > 0:
            k = min(hm_left, len(Z))
            self._train_hm_block(Z[:k, : self.HM_D], changed[:k])
            Z, changed = Z[k:], changed[k:]
        if len(Z):
            self._train_som_block(Z)

    def _train_som_block(self, Z):
        t0 = self.n_steps_seen_ - self.total_steps
        r = self.hm_activation(Z[:, V], Z[:, M])
        I = self._som_input(Z[:, L], r)
        alpha, sigma = self._som_schedule(t0, len(Z))
        self._kernels.train_som(self.w_som_, I, alpha, sigma, tuple(int(v) for v in self.params["som_grid"]),
                                float(self.params["som_trunc"]))
        self.n_steps_seen_ += len(Z)

    def fit(self, demos, n_steps=None, progress=None, chunk=5000):
        """HM area on the stream, then the SOM on the same stream (HM frozen)."""
        Z, changed = self._encoded(demos, n_steps)
        self._ensure_init()
        n_hm = min(len(Z), max(0, self.total_steps - self.n_steps_seen_))
        self._init_hm_from_data(Z[:n_hm, : self.HM_D])
        for s in range(0, n_hm, chunk):
            e = min(s + chunk, n_hm)
            self._train_hm_block(Z[s:e, : self.HM_D], changed[s:e])
            if progress is not None:
                progress(e - s)
        # the SOM sees the stream again with the trained HM area
        n_som = min(len(Z), self._som_total())
        for s in range(0, n_som, chunk):
            e = min(s + chunk, n_som)
            self._train_som_block(Z[s:e])
            if progress is not None:
                progress(e - s)
        return self

    # -- inference (section 7) -------------------------------------------------
    def _som_winner(self, language, r_hm, present):
        """SOM winner for [language, HM]; ``present`` in {"both", "hm", "language"}."""
        I = self._som_input(language, r_hm)
        W = self.w_som_
        if self.params["som_mask_omitted"] and present != "both":
            mask = np.zeros(W.shape[1], np.float32)
            if present == "hm":
                mask[LANGUAGE_SIZE:] = 1
            else:
                mask[:LANGUAGE_SIZE] = 1
            W = W * mask[None, :]
            I = I * mask[None, :]
        d = -2.0 * I @ W.T + (W ** 2).sum(axis=1)[None, :]
        return np.argmin(d, axis=1)

    def recognise(self, vision, motor):
        """HM from vision + motor, SOM winner with language omitted, language via the transpose."""
        self._check_fitted()
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        r = self.hm_activation(vision, motor)
        k = self._som_winner(np.zeros((len(r), LANGUAGE_SIZE), np.float32), r, "hm")
        return self.w_som_[k, :LANGUAGE_SIZE] / float(self.params["som_language_weight"])

    def perform(self, vision, language):
        """Section 7: HM from vision alone -> SOM winner from language + HM -> HM pattern from
        the winner's weights -> motor through W^td.  (N, 96), (N, 80) -> (N, 4)."""
        self._check_fitted()
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        language = _check_vec("language", language, LANGUAGE_SIZE, True)
        r = self.hm_activation(vision)
        k = self._som_winner(language, r, "both")
        hm_pattern = self.w_som_[k, LANGUAGE_SIZE:]
        return (hm_pattern @ self.w_td_[M].T) / self._hm_weights()[M][None, :]

    def act(self, vision, word, memory=None):
        return _StudentBase.act(self, vision, word, memory)

    def hidden_activation(self, vision=None, motor=None, language=None, area="hm"):
        """HM activation (observation: from vision + motor; performance: the SOM winner's HM
        pattern when language is given and motor is not), or the SOM winner one-hot."""
        self._check_fitted()
        vision = _check_vec("vision", vision, VISION_SIZE, True)
        if language is not None and motor is None:
            r = self.hm_activation(vision)
            k = self._som_winner(_check_vec("language", language, LANGUAGE_SIZE, True), r, "both")
            hm = self.w_som_[k, LANGUAGE_SIZE:]
        else:
            hm = self.hm_activation(vision, motor)
            k = self._som_winner(np.zeros((len(hm), LANGUAGE_SIZE), np.float32), hm, "hm")
        if area == "hm":
            return hm
        out = np.zeros((len(k), self.n_som), np.float32)
        out[np.arange(len(k)), k] = 1
        return out


MODELS = {"single": SingleLayerStudent, "hierarchical": HierarchicalStudent, "hm-pick": HMAreaStudent}


def make_model(name, **kwargs):
    """Construct a model by its command-line name ('single', 'hierarchical', 'hm-pick')."""
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}: expected one of {sorted(MODELS)}")
    return MODELS[name](**kwargs)


def load_model(path):
    """Load a model saved with ``save``; picks the class from the file.

    Raises
    ------
    ValueError
        If the file is unreadable, of an unknown model or code version, has arrays of the
        wrong shape, or its checksum does not match.
    """
    path = os.fspath(path)
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except FileNotFoundError:
        raise
    except Exception as exc:  # zip/npy errors: corrupted file
        raise ValueError(f"{path}: not a readable MirrorBot weight file ({exc})") from None
    if "meta" not in data:
        raise ValueError(f"{path}: no 'meta' entry -- not a MirrorBot weight file")
    try:
        meta = json.loads(str(data.pop("meta")))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: corrupted metadata ({exc})") from None
    model = meta.get("model")
    if model not in MODELS:
        raise ValueError(f"{path}: unknown model {model!r}, expected one of {sorted(MODELS)}")
    if meta.get("code_version") != CODE_VERSION:
        raise ValueError(f"{path}: written by code version {meta.get('code_version')!r}, "
                         f"this code reads version {CODE_VERSION}")
    if meta.get("input_layout") != INPUT_LAYOUT:
        raise ValueError(f"{path}: input layout {meta.get('input_layout')} differs from {INPUT_LAYOUT}")
    cls = MODELS[model]
    params = dict(meta["params"])
    kw = {k: params.pop(k) for k in ("config", "seed", "total_steps", "backend")}
    for k in ("grid_shape", "som_grid", "modality_weights", "som_sigma"):
        if k in params and params[k] is not None:
            params[k] = tuple(params[k])
    obj = cls(**kw, **params)
    missing = [k for k in cls.ARRAYS if k not in data]
    if missing:
        raise ValueError(f"{path}: model {model!r} needs arrays {missing}, the file lacks them")
    if _checksum({k: data[k] for k in cls.ARRAYS}) != meta.get("checksum"):
        raise ValueError(f"{path}: checksum mismatch -- the weights are corrupted or were edited")
    obj.rng_ = np.random.default_rng(obj.seed)
    obj._validate_common()
    obj._init_weights()          # expected shapes from the hyperparameters
    for k in cls.ARRAYS:
        expected = getattr(obj, k).shape
        if data[k].shape != expected:
            raise ValueError(f"{path}: array {k} has shape {data[k].shape}, the model's "
                             f"hyperparameters need {expected}")
        setattr(obj, k, np.ascontiguousarray(data[k], dtype=np.float32))
    obj.n_steps_seen_ = int(meta["n_steps_seen"])
    try:
        obj.rng_.bit_generator.state = meta["rng_state"]
    except Exception:
        pass
    return obj
