# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Reference (plain NumPy) step-batch kernels of the student's learning rules.

These implement, one training step after another, the wake-sleep rules of the
paper's section 5.3 (Eqs. 1 and 2), the HM area's sparse transfer function and
the SOM update, exactly per the "Step-batch kernel contract" of
``docs/DESIGN.md``.  ``kernels_fast.py`` provides Numba versions with the same
signatures; the estimators in ``models.py`` pick one with their ``backend``
hyperparameter.

Randomness (the sleep-blob centres) is drawn by the caller and passed in, so the
reference and fast kernels agree step for step.  All weight arrays are float32
and are updated **in place**.

Hidden unit ``j`` sits at grid position ``(j // cols, j % cols)`` of
``grid_shape = (rows, cols)``; ``d2(j, k)`` is the squared grid distance
(no wrap-around).
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "grid_coords", "grid_d2", "envelope", "blob", "transfer", "winner",
    "winner_masked", "train_single", "train_hm", "train_som", "train_readout", "EQ2_RULES",
    "HM_EQ2_FORMS",
]


def grid_coords(grid_shape):
    """Row and column of every unit of a ``(rows, cols)`` grid.

    Returns
    -------
    rows, cols : ndarray of float64, shape (rows*cols,)
    """
    rows, cols = (int(v) for v in grid_shape)
    if rows <= 0 or cols <= 0:
        raise ValueError(f"grid_shape must be two positive ints, got {grid_shape!r}")
    j = np.arange(rows * cols)
    return (j // cols).astype(np.float64), (j % cols).astype(np.float64)


def grid_d2(grid_shape, k):
    """Squared grid distance of every unit to unit ``k``, shape (H,) float64."""
    r, c = grid_coords(grid_shape)
    cols = int(grid_shape[1])
    return (r - (k // cols)) ** 2 + (c - (k % cols)) ** 2


def envelope(grid_shape, k, sigma, trunc):
    """Gaussian envelope around winner ``k`` (the competitive activation r^c).

    ``r_c[j] = exp(-d2(j, k) / (2 sigma^2))``, set to 0 where it is ``< trunc``.

    Returns
    -------
    ndarray of float32, shape (H,)
    """
    g = np.exp(-grid_d2(grid_shape, k) / (2.0 * float(sigma) ** 2))
    g[g < trunc] = 0.0
    return g.astype(np.float32)


def blob(grid_shape, c, sigma):
    """Binary sleep-phase blob r^r: 1 where the Gaussian around ``c`` is >= 0.5.

    Returns
    -------
    ndarray of float32, shape (H,)
    """
    g = np.exp(-grid_d2(grid_shape, c) / (2.0 * float(sigma) ** 2))
    return (g >= 0.5).astype(np.float32)


def transfer(r_l, beta, n):
    """Sparse transfer of the HM area, ``r_s = e^{beta r_l} / (e^{beta r_l} + n)``.

    The paper prints ``e^{beta x_j}``; ``x_j`` is read as the unit's own linear
    activation ``r^l_j`` (see docs/models.md).  Computed as a logistic of
    ``beta r_l - ln n`` so large activations cannot overflow.
    """
    r_l = np.asarray(r_l, dtype=np.float64)
    return (1.0 / (1.0 + np.exp(np.log(float(n)) - float(beta) * r_l))).astype(np.float32)


def winner(w_bu, z):
    """``argmax(w_bu @ z)``, first index on ties."""
    return int(np.argmax(w_bu @ z))


def winner_masked(w, i, mask):
    """SOM winner ``argmin_k ||(w_k - i) * mask||`` (mask = 1 for present inputs)."""
    d = ((w - i[None, :]) * mask[None, :]) ** 2
    return int(np.argmin(d.sum(axis=1)))


def _check_single(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape):
    H, D = w_bu.shape
    if w_td.shape != (D, H):
        raise ValueError(f"w_td must have shape {(D, H)} (transpose of w_bu), got {w_td.shape}")
    if Z.ndim != 2 or Z.shape[1] != D:
        raise ValueError(f"Z must have shape (T, {D}), got {Z.shape}")
    T = Z.shape[0]
    for name, a in (("eta", eta), ("eps", eps), ("sleep_centre", sleep_centre)):
        if np.shape(a) != (T,):
            raise ValueError(f"{name} must have shape ({T},), got {np.shape(a)}")
    if int(grid_shape[0]) * int(grid_shape[1]) != H:
        raise ValueError(f"grid_shape {tuple(grid_shape)} does not hold {H} hidden units")
    return H, D, T


def train_single(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape,
                 sigma_wake, sigma_sleep, trunc):
    """Wake-sleep training of the single-layer model (Fig. 5a), T steps.

    Parameters
    ----------
    w_bu : ndarray float32, shape (H, D)
        Bottom-up weights, updated in place (rows kept at unit length).
    w_td : ndarray float32, shape (D, H)
        Top-down weights, updated in place.
    Z : ndarray float32, shape (T, D)
        Input vectors z = [vision | motor | language].
    eta, eps : ndarray, shape (T,)
        Per-step wake / sleep rates, schedule and motor-change boost applied.
    sleep_centre : ndarray int64, shape (T,)
        Centre unit of each step's sleep blob.
    grid_shape : (rows, cols)
    sigma_wake, sigma_sleep : float
        Widths of the wake envelope and the sleep blob, grid units.
    trunc : float
        Envelope values below this are set to 0.

    Returns
    -------
    wake_winner, sleep_winner : ndarray int64, shape (T,)
    """
    H, D, T = _check_single(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape)
    wake_w = np.empty(T, dtype=np.int64)
    sleep_w = np.empty(T, dtype=np.int64)
    for t in range(T):
        z = Z[t]
        # wake phase: winner-take-all with a Gaussian envelope, then Eq. (1)
        k = winner(w_bu, z)
        r_c = envelope(grid_shape, k, sigma_wake, trunc)
        z_rec = w_td @ r_c
        w_td += np.float32(eta[t]) * np.outer(z - z_rec, r_c)          # Eq. (1)
        np.maximum(w_td, 0, out=w_td)
        # sleep phase: W^td dreams an input from a random blob, W^bu learns to
        # recognise it -- Eq. (2) with the sign that makes it learn (models.md)
        r_r = blob(grid_shape, sleep_centre[t], sigma_sleep)
        z_r = w_td @ r_r
        k2 = winner(w_bu, z_r)
        r_t = envelope(grid_shape, k2, sigma_wake, trunc)
        act = np.nonzero(r_t > 0)[0]
        w_bu[act] += np.float32(eps[t]) * r_t[act, None] * (z_r[None, :] - w_bu[act])  # Eq. (2)
        np.maximum(w_bu, 0, out=w_bu)
        norms = np.linalg.norm(w_bu[act], axis=1, keepdims=True)
        w_bu[act] /= np.maximum(norms, np.float32(1e-12))
        wake_w[t] = k
        sleep_w[t] = k2
    return wake_w, sleep_w


#: Readings of Eq. (2) in the HM area (``train_hm``'s ``eq2_rule``): "toward" moves W^bu
#: rows toward the dream, ``eps * (r~ (z_r - w) - decay w)`` (the sign-corrected printed
#: rule); "delta" is the standard wake-sleep delta rule, the recognition weights learn to
#: reproduce the dream's hidden code, ``eps * ((r_r - r~) z_r - decay w)``.
EQ2_RULES = ("toward", "delta")
#: What ``train_hm`` also takes: "printed" is "toward" with Eq. (2)'s printed sign,
#: ``eps * (r~ (w - z_r) - decay w)`` -- the decay stays a decay, as printed (the HM area's
#: ``eq2_sign="printed"``; a negated eps would turn it into growth).
HM_EQ2_FORMS = EQ2_RULES + ("printed",)


def train_hm(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape, beta, n, decay, sigma_sleep,
             eq2_rule="toward", gated=False, wake_sample=None):
    """Wake-sleep training of the hierarchical model's HM area (Fig. 5b), T steps.

    Same rules as :func:`train_single` but with the sparse transfer function in
    place of the winner's envelope and a weight decay ``-decay * w`` inside
    both rate products (Eqs. 1 and 2; the decay is multiplied by the step's rate).
    With ``gated`` the decay is also multiplied by the unit's activity, the factor
    Eqs. (1) and (2) carry: ``r^s_j`` in Eq. (1), ``r~_j`` in Eq. (2) (``"td"`` / ``"bu"``:
    in that equation only, a probe's reading).

    Parameters
    ----------
    w_bu : ndarray float32, shape (H, D)
    w_td : ndarray float32, shape (D, H)
    Z : ndarray float32, shape (T, D)
    eta, eps : ndarray, shape (T,)
    sleep_centre : ndarray int64, shape (T,)
    grid_shape : (rows, cols)
    beta, n : float
        Transfer function parameters.
    decay : float
        Weight-decay coefficient (0.015 in the paper).
    sigma_sleep : float
        Width of the sleep blob.
    eq2_rule : "toward", "delta" or "printed"
        Reading of Eq. (2), see :data:`EQ2_RULES` and :data:`HM_EQ2_FORMS`.
    gated : bool, "td" or "bu"
        Decay gated by the unit's activity (True: ``decay_mode="gated"``, in both
        equations); ``"td"`` gates it in Eq. (1) only, ``"bu"`` in Eq. (2) only (not a model
        option: ``scripts/probe_sleep_blob.py --decay-mode gated-td / gated-bu``).
    wake_sample : np.random.Generator or None
        A probe's reading, not a model option (``scripts/probe_sleep_blob.py --wake
        sample``): Eq. (1) and its reconstruction use binary stochastic hidden units drawn
        with probability r^s instead of r^s itself (None: r^s, as printed).

    Returns
    -------
    ndarray float64, shape (T,)
        Mean wake activation ``r_s`` of each step (a sparseness trace).
    """
    H, D, T = _check_single(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape)
    if eq2_rule not in HM_EQ2_FORMS:
        raise ValueError(f"eq2_rule must be one of {HM_EQ2_FORMS}, got {eq2_rule!r}")
    if gated not in (False, True, "td", "bu"):
        raise ValueError(f"gated must be False, True, 'td' or 'bu', got {gated!r}")
    gate_td, gate_bu = gated in (True, "td"), gated in (True, "bu")
    mean_rs = np.empty(T, dtype=np.float64)
    dec = np.float32(decay)
    for t in range(T):
        z = Z[t]
        r_s = transfer(w_bu @ z, beta, n)
        h = r_s if wake_sample is None else (wake_sample.random(H) < r_s).astype(np.float32)
        z_rec = w_td @ h
        d_td = dec * (h[None, :] if gate_td else np.float32(1.0))
        w_td += np.float32(eta[t]) * (np.outer(z - z_rec, h) - d_td * w_td)   # Eq. (1) + decay
        np.maximum(w_td, 0, out=w_td)
        r_r = blob(grid_shape, sleep_centre[t], sigma_sleep)
        z_r = w_td @ r_r
        r_t = transfer(w_bu @ z_r, beta, n)
        d_bu = dec * (r_t[:, None] if gate_bu else np.float32(1.0))
        if eq2_rule == "delta":      # wake-sleep delta rule: W^bu reproduces the dream's code
            # Eq. (2) + decay
            w_bu += np.float32(eps[t]) * (np.outer(r_r - r_t, z_r) - d_bu * w_bu)
        elif eq2_rule == "printed":  # the printed sign: away from the dream
            # Eq. (2) + decay
            w_bu += np.float32(eps[t]) * (r_t[:, None] * (w_bu - z_r[None, :]) - d_bu * w_bu)
        else:
            # Eq. (2) + decay
            w_bu += np.float32(eps[t]) * (r_t[:, None] * (z_r[None, :] - w_bu) - d_bu * w_bu)
        np.maximum(w_bu, 0, out=w_bu)
        mean_rs[t] = float(r_s.mean())
    return mean_rs


def _check_readout(w, R, Y, eta):
    """ValueError unless w (K, H), R (T, H), Y (T, K) are float32 arrays and eta is (T,)."""
    if any(getattr(a, "dtype", None) != np.float32 for a in (w, R, Y)):
        raise ValueError("train_readout needs float32 w, R and Y")
    T, H = R.shape
    if w.shape != (Y.shape[1], H) or Y.shape[0] != T or np.shape(eta) != (T,):
        raise ValueError(f"train_readout: w {w.shape}, R {R.shape}, Y {Y.shape} and eta "
                         f"{np.shape(eta)} do not fit (K, H), (T, H), (T, K), (T,)")


def train_readout(w, R, Y, eta):
    """Delta-rule read-out of targets from hidden codes, T steps in order (Eq. 1's form).

    ``w += eta_t (y_t - w r_t) r_t^T`` -- Eq. (1) for a separate set of top-down weights
    (the ``omitted_readout`` of 'hm-pick': the motor units learn from the HM code of vision
    alone), with signed weights and no decay: the read-out must subtract the vision part the
    actions share (docs/models.md, the 'hm-pick' experiment).

    Parameters
    ----------
    w : ndarray float32, shape (K, H)
        Read-out weights, updated in place.
    R : ndarray float32, shape (T, H)
        Hidden codes, one per step.
    Y : ndarray float32, shape (T, K)
        Targets (the teacher's motor units).
    eta : ndarray float32, shape (T,)
        Learning rate of each step.
    """
    _check_readout(w, R, Y, eta)
    for t in range(len(R)):
        r = R[t]
        w += np.float32(eta[t]) * np.outer(Y[t] - w @ r, r)


def train_som(w, inputs, alpha, sigma, grid_shape, trunc):
    """Kohonen SOM training (the hierarchical model's upper area), T steps.

    ``k' = argmin_k ||w_k - i||``; ``T_k = exp(-d2(k, k') / (2 sigma^2))``, 0 where
    ``< trunc``; ``w_k += alpha T_k (i - w_k)``.

    Parameters
    ----------
    w : ndarray float32, shape (K, D)
        SOM weights, updated in place.
    inputs : ndarray float32, shape (T, D)
        Inputs I = [language | HM activation].
    alpha, sigma : ndarray, shape (T,)
        Per-step learning rate and neighbourhood width.
    grid_shape : (rows, cols)
    trunc : float

    Returns
    -------
    ndarray int64, shape (T,)
        The winner of each step.
    """
    K, D = w.shape
    if inputs.ndim != 2 or inputs.shape[1] != D:
        raise ValueError(f"I must have shape (T, {D}), got {inputs.shape}")
    T = inputs.shape[0]
    if np.shape(alpha) != (T,) or np.shape(sigma) != (T,):
        raise ValueError(f"alpha and sigma must have shape ({T},), got "
                         f"{np.shape(alpha)} and {np.shape(sigma)}")
    if int(grid_shape[0]) * int(grid_shape[1]) != K:
        raise ValueError(f"grid_shape {tuple(grid_shape)} does not hold {K} SOM units")
    out = np.empty(T, dtype=np.int64)
    for t in range(T):
        i = inputs[t]
        k = int(np.argmin(((w - i[None, :]) ** 2).sum(axis=1)))
        g = envelope(grid_shape, k, sigma[t], trunc)
        act = np.nonzero(g > 0)[0]
        w[act] += np.float32(alpha[t]) * g[act, None] * (i[None, :] - w[act])
        out[t] = k
    return out
