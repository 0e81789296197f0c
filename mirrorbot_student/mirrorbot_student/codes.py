# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The student's input codes: high-level vision, motor and language areas (paper section 5.2).

One input vector ``z`` (180 units) per step, laid out as::

    z = [ vision 0:96 | motor 96:100 | language 100:180 ]
          x 0:36, y 36:72, phi 72:96

* **Vision** (96): x on 36 units, y on 36 units, phi on 24 units, each a
  Gaussian bump on the unit grid of :mod:`mirrorbot_sim.frame`
  (``X_CENTRES``, ``Y_CENTRES``, ``PHI_CENTRES``), in the perceptual frame
  (x = distance from the front wall, y = lateral offset from the table, phi =
  heading relative to facing the front wall).  Unit ``i`` of a code of centres
  ``c`` with spacing ``h`` takes ``exp(-((v - c_i) / h)^2 / (2 s^2))`` with the
  width ``s = VISION_SIGMA = 1`` unit spacing (0.051 m for x and y, 15 degrees for
  phi): the bump covers about 3 units above 0.6 and reaches 1 exactly when the
  value sits on a unit centre.  phi is circular: its distances wrap at +-180
  degrees, so -180 and 179 degrees are neighbours.
* **Motor** (4): one-hot, in the frame's action order forward, backward, turn
  right, turn left.
* **Language** (80): 4 phoneme slots x 20 binary phonetic features
  (:mod:`mirrorbot_student.phonemes`); a word with fewer than 4 phonemes
  leaves its trailing slots zero (Fig. 6: 'go' has two).

All codes are float32 (the kernels' dtype), values in [0, 1].  Every function
has a vectorised path (arrays in, ``(N, size)`` out) for coding 500k training
steps at once; the language codes of words are cached.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from mirrorbot_sim import frame
from mirrorbot_teacher.behaviours import WORDS as _BEHAVIOUR_WORDS
from mirrorbot_student.phonemes import (  # noqa: F401  (re-exported)
    N_FEATURES,
    N_SLOTS,
    UncodableWordError,
    feature_table,
    normalise_word,
    phoneme_pattern,
    phonemes,
)

VISION_SIZE = frame.N_X + frame.N_Y + frame.N_PHI  # 96
MOTOR_SIZE = frame.N_ACTIONS  # 4
LANGUAGE_SIZE = N_SLOTS * N_FEATURES  # 80
INPUT_SIZE = VISION_SIZE + MOTOR_SIZE + LANGUAGE_SIZE  # 180

#: Slices of the input vector z.
VISION = slice(0, VISION_SIZE)
MOTOR = slice(VISION_SIZE, VISION_SIZE + MOTOR_SIZE)
LANGUAGE = slice(VISION_SIZE + MOTOR_SIZE, INPUT_SIZE)
#: Slices of the vision code.
VISION_X = slice(0, frame.N_X)
VISION_Y = slice(frame.N_X, frame.N_X + frame.N_Y)
VISION_PHI = slice(frame.N_X + frame.N_Y, VISION_SIZE)

#: Width of the vision Gaussians, in unit spacings (documented choice: ~1 unit).
VISION_SIGMA = 1.0
#: The words of the teacher's behaviours (defined once, by the teacher's behaviours).
WORDS = _BEHAVIOUR_WORDS

_DX = float(frame.X_CENTRES[1] - frame.X_CENTRES[0])
_DY = float(frame.Y_CENTRES[1] - frame.Y_CENTRES[0])
# Perceptual values a robot inside the arena can have (plus rounding slack).
_X_RANGE = (0.0, frame.ARENA_SIZE)
_Y_RANGE = (-frame.HALF, frame.HALF)
_TOL = 1e-6


def _as_float(name, v):
    try:
        a = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or an array of numbers, got {v!r}") from None
    if a.ndim > 1:
        raise ValueError(f"{name} must be a scalar or a 1-D array, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = a if a.ndim == 0 else a[~np.isfinite(a)][0]
        raise ValueError(f"{name} must be finite, got {float(bad)}")
    return a


def _check_range(name, a, lo, hi, what):
    if a.size and (a.min() < lo - _TOL or a.max() > hi + _TOL):
        bad = a.min() if a.min() < lo - _TOL else a.max()
        raise ValueError(
            f"{name}={float(bad):g} is outside the arena: expected {what} in [{lo:g}, {hi:g}]"
        )


_XC = frame.X_CENTRES.astype(np.float32)
_YC = frame.Y_CENTRES.astype(np.float32)
_PC = frame.PHI_CENTRES.astype(np.float32)
_CHUNK = 65536  # rows per block of the vectorised path (keeps temporaries in cache-sized pieces)


def _vision_scalar(x, y, phi):
    """Fast path for one pose (Python floats, already validated): ~10 us instead of ~40."""
    out = np.empty(VISION_SIZE, dtype=np.float32)
    out[VISION_X] = (_XC - np.float32(x)) / np.float32(_DX)
    out[VISION_Y] = (_YC - np.float32(y)) / np.float32(_DY)
    dphi = (phi - _PC + 180.0) % 360.0 - 180.0  # circular distance, degrees
    out[VISION_PHI] = dphi / frame.TURN_DEG
    out *= out
    out *= np.float32(-0.5 / VISION_SIGMA**2)
    return np.exp(out, out=out)


def vision_code(x, y, phi, *, out=None):
    """High-level vision code of a perceptual pose (paper section 5.2).

    Parameters
    ----------
    x : float or ndarray, shape (N,)
        Distance of the robot centre from the front wall, metres, in [0, 2].
    y : float or ndarray, shape (N,)
        Lateral offset from the table, metres, + right, in [-1, 1].
    phi : float or ndarray, shape (N,)
        Heading relative to facing the front wall, degrees (any value; wrapped).
    out : ndarray of float32, shape (N, 96), optional
        Write the codes of array input here (e.g. the vision slice of a ``z`` batch).

    Returns
    -------
    ndarray of float32, shape (96,) or (N, 96)
        ``[x code (36) | y code (36) | phi code (24)]``, values in [0, 1].

    Raises
    ------
    ValueError
        Non-finite values, mismatched shapes, or x / y outside the arena.
    """
    if all(type(v) in (float, int) for v in (x, y, phi)):
        if not all(math.isfinite(v) for v in (x, y, phi)):
            raise ValueError(f"x, y, phi must be finite, got ({x}, {y}, {phi})")
        if not (_X_RANGE[0] - _TOL <= x <= _X_RANGE[1] + _TOL):
            _check_range(
                "x", np.asarray(x, float), *_X_RANGE, "the distance from the front wall (m)"
            )
        if not (_Y_RANGE[0] - _TOL <= y <= _Y_RANGE[1] + _TOL):
            _check_range(
                "y", np.asarray(y, float), *_Y_RANGE, "the lateral offset from the table (m)"
            )
        return _vision_scalar(x, y, phi)
    xa, ya, pa = _as_float("x", x), _as_float("y", y), _as_float("phi", phi)
    try:
        xa, ya, pa = np.broadcast_arrays(xa, ya, pa)
    except ValueError:
        raise ValueError(
            f"x, y, phi must have the same shape, got {xa.shape}, {ya.shape}, {pa.shape}"
        ) from None
    _check_range("x", xa, *_X_RANGE, "the distance from the front wall (m)")
    _check_range("y", ya, *_Y_RANGE, "the lateral offset from the table (m)")
    if xa.ndim == 0:
        return _vision_scalar(float(xa), float(ya), float(pa))
    n = xa.shape[0]
    if out is None:
        out = np.empty((n, VISION_SIZE), dtype=np.float32)
    elif out.shape != (n, VISION_SIZE) or out.dtype != np.float32:
        raise ValueError(
            f"out must be a float32 array of shape ({n}, 96), got {out.dtype} {out.shape}"
        )
    k = np.float32(-0.5 / VISION_SIGMA**2)
    for s in range(0, n, _CHUNK):
        e = min(n, s + _CHUNK)
        blk = out[s:e]
        blk[:, VISION_X] = (xa[s:e, None].astype(np.float32) - _XC) / np.float32(_DX)
        blk[:, VISION_Y] = (ya[s:e, None].astype(np.float32) - _YC) / np.float32(_DY)
        # circular: the signed angular distance wraps into [-180, 180) (in float64: exact wrap)
        blk[:, VISION_PHI] = (
            (pa[s:e, None] - frame.PHI_CENTRES + 180.0) % 360.0 - 180.0
        ) / frame.TURN_DEG
        blk *= blk
        blk *= k
        np.exp(blk, out=blk)
    return out


def vision_code_world(pose, *, out=None):
    """Vision code of a world pose ``(X, Y, theta)`` (or an array of them).

    Parameters
    ----------
    pose : sequence of 3 floats or ndarray, shape (N, 3)
        World-frame pose(s): X, Y in metres, theta in radians CCW from +X.

    out : ndarray of float32, shape (N, 96), optional
        Destination for an (N, 3) input.

    Returns
    -------
    ndarray of float32, shape (96,) or (N, 96)
    """
    try:
        p = np.asarray(pose, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"pose must be (X, Y, theta) or an (N, 3) array, got {pose!r}") from None
    if p.shape[-1:] != (3,) or p.ndim > 2:
        raise ValueError(f"pose must be (X, Y, theta) or an (N, 3) array, got shape {p.shape}")
    if p.ndim == 1:  # one pose: Python floats take vision_code's fast path
        X, Y, theta = (float(v) for v in p)
        if not all(math.isfinite(v) for v in (X, Y, theta)):
            raise ValueError(f"pose must be finite, got (X={X}, Y={Y}, theta={theta})")
        # world_to_perceived, inlined: x = HALF - Y, y = X, phi = theta - 90 deg
        return vision_code(frame.HALF - Y, X, math.degrees(theta) - 90.0)
    x, y, phi = frame.world_to_perceived(p[:, 0], p[:, 1], p[:, 2])
    return vision_code(x, y, phi, out=out)


_EYE4 = np.eye(MOTOR_SIZE, dtype=np.float32)
_EYE4.setflags(write=False)


def motor_code(action):
    """One-hot motor code (forward, backward, turn right, turn left).

    Parameters
    ----------
    action : int or array of int, shape (N,)
        Action index in 0..3 (:data:`mirrorbot_sim.frame.FORWARD` ...).

    Returns
    -------
    ndarray of float32, shape (4,) or (N, 4)
    """
    a = np.asarray(action)
    if a.dtype == bool or not (
        np.issubdtype(a.dtype, np.integer)
        or (
            np.issubdtype(a.dtype, np.floating)
            and np.all(np.isfinite(a))
            and np.all(a == np.round(a))
        )
    ):
        raise ValueError(
            "action must be an integer 0..3 (forward, backward, turn right, turn left), got "
            f"{action!r}"
        )
    if a.ndim > 1:
        raise ValueError(f"action must be a scalar or a 1-D array, got shape {a.shape}")
    a = a.astype(np.int64)
    if a.size and (a.min() < 0 or a.max() >= MOTOR_SIZE):
        bad = a.min() if a.min() < 0 else a.max()
        raise ValueError(
            f"action must be in 0..3 (forward, backward, turn right, turn left), got {int(bad)}"
        )
    return _EYE4[a].copy()


@lru_cache(maxsize=4096)
def _language_code_cached(w):
    ph = phonemes(w)
    if len(ph) > N_SLOTS:
        raise UncodableWordError(
            f"cannot code {w!r}: it has {len(ph)} phonemes /{' '.join(ph)}/ but the language "
            f"area has {N_SLOTS} phoneme slots")
    code = np.zeros((N_SLOTS, N_FEATURES), dtype=np.float32)
    for slot, p in enumerate(ph):
        code[slot] = phoneme_pattern(p)
    code = code.reshape(LANGUAGE_SIZE)
    code.setflags(write=False)  # shared by the cache: callers must not modify it
    return code


def language_code(word):
    """Language code of a word: 4 phoneme slots x 20 binary features (Fig. 6).

    Parameters
    ----------
    word : str
        An English word of at most 4 phonemes (case-insensitive).

    Returns
    -------
    ndarray of float32, shape (80,)
        Read-only (cached); slot ``s`` is ``code[20*s : 20*s + 20]``; trailing
        slots of a shorter word are zero.

    Raises
    ------
    UncodableWordError
        Empty, non-alphabetic, not in the dictionary, or more than 4 phonemes.
    """
    return _language_code_cached(normalise_word(word))


def language_codes(words, *, out=None):
    """Language codes of many words (each distinct word coded once).

    Parameters
    ----------
    words : sequence of str, shape (N,)
    out : ndarray of float32, shape (N, 80), optional
        Destination (e.g. the language slice of a ``z`` batch).

    Returns
    -------
    ndarray of float32, shape (N, 80)
    """
    words = np.asarray(words)
    if words.ndim != 1:
        raise ValueError(f"words must be a 1-D sequence of strings, got shape {words.shape}")
    n = words.shape[0]
    if out is None:
        out = np.empty((n, LANGUAGE_SIZE), dtype=np.float32)
    elif out.shape != (n, LANGUAGE_SIZE):
        raise ValueError(f"out must have shape ({n}, 80), got {out.shape}")
    uniq, inv = np.unique(words, return_inverse=True)
    inv = inv.reshape(-1)
    for k, w in enumerate(uniq):  # a few distinct words: one masked fill each
        out[inv == k] = language_code(str(w))
    return out


def word_only_units(words=WORDS):
    """The language units each word alone switches on (the three left panels of Fig. 8).

    Parameters
    ----------
    words : sequence of str, shape (W,)

    Returns
    -------
    list of W int arrays -- entry w: the units of the 80-unit code that are on for
    ``words[w]`` and off for every other word (empty when the word has none of its own).
    """
    on = language_codes(list(words)) > 0                              # (W, 80)
    return [np.flatnonzero(on[w] & ~np.delete(on, w, axis=0).any(axis=0))
            for w in range(len(on))]


def encode(pose, action, word):
    """Full input vectors ``z`` for world poses, actions and words.

    Parameters
    ----------
    pose : ndarray, shape (3,) or (N, 3)
        World poses (X, Y, theta).
    action : int or ndarray of int, shape (N,)
    word : str or sequence of str, shape (N,)

    Returns
    -------
    ndarray of float32, shape (180,) or (N, 180)
        ``[vision | motor | language]`` as :data:`VISION`, :data:`MOTOR`, :data:`LANGUAGE`.
    """
    p = np.asarray(pose, dtype=np.float64)
    if p.ndim == 1:
        return np.concatenate([vision_code_world(p), motor_code(action), language_code(word)])
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"pose must be (X, Y, theta) or an (N, 3) array, got shape {p.shape}")
    n = p.shape[0]
    z = np.empty((n, INPUT_SIZE), dtype=np.float32)
    vision_code_world(pose, out=z[:, VISION])
    z[:, MOTOR] = motor_code(np.broadcast_to(action, (n,)))
    language_codes(np.broadcast_to(np.asarray(word), (n,)), out=z[:, LANGUAGE])
    return z


def decode_word(activation, words=WORDS, metric="euclidean"):
    """The known word whose language code is nearest to an 80-unit activation.

    Confidence is the relative margin between the nearest and the second
    nearest word, ``(d2 - d1) / (d2 + d1)`` in [0, 1]: 1 when the activation
    equals a word's code exactly, 0 when it is equally close to two words (and
    0 for an all-zero activation equidistant from everything).  With a single
    candidate word the silent (all-zero) pattern plays the second word.

    Parameters
    ----------
    activation : array_like, shape (80,) or (N, 80)
        Language-area activation, e.g. a top-down reconstruction.
    words : sequence of str
        Candidate words (default: the three behaviours).
    metric : {'euclidean', 'cosine'}
        Distance: Euclidean, or cosine distance ``1 - cos`` (insensitive to the
        activation's overall scale).

    Returns
    -------
    word : str, or ndarray of str (N,)
    confidence : float, or ndarray of float64 (N,)
    """
    a = np.asarray(activation, dtype=np.float64)
    if a.shape[-1:] != (LANGUAGE_SIZE,) or a.ndim > 2:
        raise ValueError(f"activation must have shape (80,) or (N, 80), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("activation must be finite")
    if isinstance(words, str):
        words = (words,)
    words = tuple(words)
    if not words:
        raise ValueError("words must name at least one candidate word")
    if metric not in ("euclidean", "cosine"):
        raise ValueError(f"metric must be 'euclidean' or 'cosine', got {metric!r}")
    codes = np.stack([language_code(w) for w in words]).astype(np.float64)
    if len(words) == 1:
        codes = np.vstack([codes, np.zeros(LANGUAGE_SIZE)])
    a2 = np.atleast_2d(a)
    if metric == "euclidean":
        d = np.sqrt(np.maximum(((a2[:, None, :] - codes[None]) ** 2).sum(-1), 0.0))
    else:
        na = np.linalg.norm(a2, axis=1, keepdims=True)
        nc = np.linalg.norm(codes, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = (a2 @ codes.T) / (na * nc[None])
        d = 1.0 - np.nan_to_num(cos, nan=0.0)  # zero vectors: no similarity
    if len(words) == 1:
        # the word against silence: confident only when nearer the word than the zero pattern
        dw, dz = d[:, 0], d[:, 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            conf = np.where(dw + dz > 0, np.maximum(dz - dw, 0.0) / (dw + dz), 0.0)
        names = np.full(d.shape[0], words[0], dtype=object)
    else:
        order = np.argsort(d, axis=1, kind="stable")
        rows = np.arange(d.shape[0])
        d1, d2 = d[rows, order[:, 0]], d[rows, order[:, 1]]
        with np.errstate(invalid="ignore", divide="ignore"):
            conf = np.where(d1 + d2 > 0, (d2 - d1) / (d1 + d2), 0.0)
        names = np.array(words, dtype=object)[order[:, 0]]
    if a.ndim == 1:
        return str(names[0]), float(conf[0])
    return names.astype(str), conf
