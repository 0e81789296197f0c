# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Fast (Numba) step-batch kernels, same signatures and semantics as ``kernels.py``.

The reference kernels in :mod:`mirrorbot_student.kernels` implement the paper's
learning rules (section 5.3, Eqs. 1 and 2, the HM transfer function and the SOM
rule) as whole-array NumPy expressions: every step touches every weight.  The
versions here do the same arithmetic but only where it can change anything:

* **Single layer.**  The competitive code ``r^c`` is a Gaussian envelope that is
  0 where it falls below ``trunc`` (the contract's window), so Eq. (1) only
  changes the ``w_td`` columns and Eq. (2) only the ``w_bu`` rows under the
  window; the non-negativity clip is then only needed there (after one full
  clip at the first step, exactly as the reference's global clip).  Inside the
  kernel ``w_bu`` and the transpose of ``w_td`` (so a window column is a
  contiguous row) are copied into rows padded with zeros to a multiple of 16
  floats.  One sweep over ``w_bu`` computes this step's sleep activation
  ``w_bu @ z_r`` and the next step's wake activation ``w_bu @ z`` as row dot
  products, four rows at a time (the loads of ``z_r`` and ``z`` are shared by
  the four rows, the eight sums stay in registers), and tracks both winners on
  the way.  A ``w_bu`` row is stored unnormalised together with its norm: the
  reference's division by the norm is done, correctly rounded, when the row is
  next read by Eq. (2), so Eq. (2), the clip, the new norm and the row's next
  wake activation are a single pass over each window row; the wake winner is
  then patched for those rows (a full rescan only when the winner's own row
  changed).  The envelope and the sleep blob are table lookups over their
  bounding boxes.
* **HM area.**  ``r^s`` is dense, so nothing can be skipped, but the updates are
  separable: row ``i`` of Eq. (1) needs only ``z~_i``, so each ``W^td`` row is
  dotted and updated while it sits in L1; ``W^bu`` is kept transposed so the
  sleep activation and the Eq. (2) update (fused with the next step's wake
  activation) are unit-stride sweeps; the transfer function uses a SIMD exp.
* **SOM.**  A full winner search reads all 24x24 x 1,104 weights (2.5 MB, more
  than one core's L2).  The neighbourhood update only touches rows under the
  truncated Gaussian and, in the same visit, computes those rows' distances to
  the next input; the search then skips every row whose triangle-inequality
  lower bound already exceeds the best distance found (exact: same winner).
* **Read-out** (``train_readout``, the ``omitted_readout`` of 'hm-pick').  The reference's
  loop of two (4 x H) NumPy operations per step, compiled: the step's four dot products,
  then the four row updates.

Every kernel is plain float32 arithmetic like the reference; results agree with
it to rounding (summation order differs), see ``tests/test_kernels_fast.py``.

Compilation is lazy and cached: importing this module imports only NumPy; the
first call imports Numba and compiles (``cache=True``, so later processes load
the machine code from ``NUMBA_CACHE_DIR`` or ``__pycache__``).  :func:`warmup`
forces it.
"""
from __future__ import annotations

import importlib.util
import math
import os
import sys

import numpy as np

from .kernels import HM_EQ2_FORMS, _check_readout

# Fail at import (so ``models.get_kernels("auto")`` falls back to the reference) when
# Numba is missing, without importing it: that costs ~0.5 s and is deferred to first use.
if importlib.util.find_spec("numba") is None:
    raise ImportError("kernels_fast needs numba (pip install numba)")

__all__ = ["train_single", "train_hm", "train_som", "train_readout", "warmup", "is_compiled",
           "DEFAULT_TRUNC"]

#: Recommended envelope truncation for the single layer: 1e-6 (everything within
#: 5.3 sigma of the winner).  Over 8 seeds x 200k steps, trunc=0.01 lowered episode
#: recognition, action agreement and 'lift' success measurably against untruncated
#: training; 1e-6 matched it at ~1.3x the cost of 0.01 (docs/performance.md).
DEFAULT_TRUNC = 1e-6

# Only the reductions (dot products, squared distances) are allowed to be
# re-associated so they vectorise; no finite-math or reciprocal tricks.
_FASTMATH = {"reassoc", "contract", "nsz"}

#: Inputs and weights smaller than this in magnitude are flushed to 0.  Products of
#: two such small normals are denormal, and denormal arithmetic takes a microcode
#: assist on x86: the vision bumps' far tails (exp(-d^2/2) ~ 1e-30 at 11 units) made
#: the W^bu sweep 14x slower.  The change to any weight is < 1e-15 per step, far below
#: the 1e-5 agreement with the reference (tests/test_kernels_fast.py).
TINY = 1e-15


# ---------------------------------------------------------------------------
# Helpers (compiled on first use; plain Python until then)
# ---------------------------------------------------------------------------

def _window(k, rows, cols, sigma, trunc):
    """Bounding box (r0, r1, c0, c1), inclusive, of units whose envelope can be >= trunc."""
    kr = k // cols
    kc = k % cols
    if trunc <= 0.0:
        return 0, rows - 1, 0, cols - 1
    # exp(-d2 / (2 s^2)) >= trunc  <=>  d2 <= -2 s^2 ln(trunc); + 1e-9 guards rounding
    rad2 = -2.0 * sigma * sigma * math.log(trunc)
    if rad2 < 0.0:
        rad2 = 0.0
    rad = int(math.floor(math.sqrt(rad2) + 1e-9)) + 1   # one spare ring; exact test follows
    r0 = max(kr - rad, 0)
    r1 = min(kr + rad, rows - 1)
    c0 = max(kc - rad, 0)
    c1 = min(kc + rad, cols - 1)
    return r0, r1, c0, c1


def _envelope_window(k, rows, cols, sigma, trunc, idx, val):
    """Units under the truncated envelope around ``k`` and their float32 values.

    Writes the unit indices to ``idx`` and the values to ``val`` (both length >= H)
    and returns their count.  Same arithmetic as ``kernels.envelope``: the
    Gaussian in float64, zeroed where ``< trunc``, cast to float32, kept where
    the float32 value is > 0.
    """
    r0, r1, c0, c1 = _window(k, rows, cols, sigma, trunc)
    kr = k // cols
    kc = k % cols
    inv = 1.0 / (2.0 * sigma * sigma)
    m = 0
    for r in range(r0, r1 + 1):
        dr = float(r - kr)
        for c in range(c0, c1 + 1):
            dc = float(c - kc)
            g = math.exp(-(dr * dr + dc * dc) * inv)
            if g < trunc:
                continue
            g32 = np.float32(g)
            if g32 > 0:
                idx[m] = r * cols + c
                val[m] = g32
                m += 1
    return m


def _blob_units(c, rows, cols, sigma, idx):
    """Units of the binary sleep blob around ``c`` (Gaussian >= 0.5); returns the count."""
    cr = c // cols
    cc = c % cols
    inv = 1.0 / (2.0 * sigma * sigma)
    rad = int(math.floor(math.sqrt(2.0 * sigma * sigma * math.log(2.0)) + 1e-9)) + 1
    m = 0
    for r in range(max(cr - rad, 0), min(cr + rad, rows - 1) + 1):
        dr = float(r - cr)
        for q in range(max(cc - rad, 0), min(cc + rad, cols - 1) + 1):
            dc = float(q - cc)
            if math.exp(-(dr * dr + dc * dc) * inv) >= 0.5:
                idx[m] = r * cols + q
                m += 1
    return m


def _argmax_first(x):
    best = 0
    bv = x[0]
    for j in range(1, x.shape[0]):
        if x[j] > bv:
            bv = x[j]
            best = j
    return best


# ---------------------------------------------------------------------------
# Single layer (Fig. 5a)
# ---------------------------------------------------------------------------

def _envelope_table(rows, cols, sigma, trunc):
    """``G[dr, dc]``: the float32 envelope at grid offset (dr, dc), 0 where truncated.

    Same arithmetic as ``kernels.envelope`` (float64 Gaussian, ``< trunc`` -> 0, cast).
    """
    G = np.zeros((rows, cols), np.float32)
    inv = 1.0 / (2.0 * sigma * sigma)
    for dr in range(rows):
        for dc in range(cols):
            g = math.exp(-float(dr * dr + dc * dc) * inv)
            if g >= trunc:
                G[dr, dc] = np.float32(g)
    return G


def _argmax_vec(x):
    """First index of the maximum of ``x`` (as ``np.argmax`` for finite ``x``).

    The maximum is found in 8 independent lanes (no loop-carried compare chain),
    then its first occurrence; any miss (NaN) falls back to the plain scan.
    """
    n = x.shape[0]
    n8 = n - n % 8
    m0 = x[0]
    m1 = m0
    m2 = m0
    m3 = m0
    m4 = m0
    m5 = m0
    m6 = m0
    m7 = m0
    for j in range(0, n8, 8):
        v = x[j]
        m0 = v if v > m0 else m0
        v = x[j + 1]
        m1 = v if v > m1 else m1
        v = x[j + 2]
        m2 = v if v > m2 else m2
        v = x[j + 3]
        m3 = v if v > m3 else m3
        v = x[j + 4]
        m4 = v if v > m4 else m4
        v = x[j + 5]
        m5 = v if v > m5 else m5
        v = x[j + 6]
        m6 = v if v > m6 else m6
        v = x[j + 7]
        m7 = v if v > m7 else m7
    m0 = m1 if m1 > m0 else m0
    m2 = m3 if m3 > m2 else m2
    m4 = m5 if m5 > m4 else m4
    m6 = m7 if m7 > m6 else m6
    m0 = m2 if m2 > m0 else m0
    m4 = m6 if m6 > m4 else m4
    m = m4 if m4 > m0 else m0
    for j in range(n8, n):
        m = x[j] if x[j] > m else m
    for j in range(n):
        if x[j] == m:
            return j
    return _argmax_first(x)


def _blob_table(rows, cols, sigma):
    """``B[dr, dc]``: True where the sleep blob (Gaussian >= 0.5) covers offset (dr, dc).

    Same arithmetic as :func:`_blob_units`; returns the table and its radius.
    """
    inv = 1.0 / (2.0 * sigma * sigma)
    rad = int(math.floor(math.sqrt(2.0 * sigma * sigma * math.log(2.0)) + 1e-9)) + 1
    B = np.zeros((rows, cols), np.bool_)
    for dr in range(min(rad + 1, rows)):
        for dc in range(min(rad + 1, cols)):
            B[dr, dc] = math.exp(-(float(dr) * float(dr) + float(dc) * float(dc)) * inv) >= 0.5
    return B, rad


def _blob_units_table(c, rows, cols, B, rad, idx):
    """``_blob_units`` from the table of :func:`_blob_table` (same units, same order)."""
    cr = c // cols
    cc = c % cols
    m = 0
    for r in range(max(cr - rad, 0), min(cr + rad, rows - 1) + 1):
        dr = abs(r - cr)
        for q in range(max(cc - rad, 0), min(cc + rad, cols - 1) + 1):
            if B[dr, abs(q - cc)]:
                idx[m] = r * cols + q
                m += 1
    return m


def _table_radii(G):
    """Largest row and column offsets with a non-zero envelope in table ``G``."""
    rr = 0
    while rr + 1 < G.shape[0] and G[rr + 1, 0] > 0:
        rr += 1
    rc = 0
    while rc + 1 < G.shape[1] and G[0, rc + 1] > 0:
        rc += 1
    return rr, rc


def _table_window_box(k, rows, cols, G, rr, rc, idx, val):
    """Units with a non-zero envelope around ``k`` (from table ``G``) and their values.

    Visits only the box of offsets (+-rr, +-rc) of :func:`_table_radii` (the envelope
    decreases with each offset), in increasing unit order; returns the count.
    """
    kr = k // cols
    kc = k % cols
    c0 = max(kc - rc, 0)
    c1 = min(kc + rc, cols - 1)
    m = 0
    for r in range(max(kr - rr, 0), min(kr + rr, rows - 1) + 1):
        dr = abs(r - kr)
        for c in range(c0, c1 + 1):
            g = G[dr, abs(c - kc)]
            if g > 0:
                idx[m] = r * cols + c
                val[m] = g
                m += 1
    return m


def _div_exact(u, d, r):
    """``u / d`` from ``r = 1 / d`` (rounded): the product ``u r`` plus one FMA correction.

    The correction makes it the IEEE quotient (it matched ``np.float32`` division bit
    for bit on 4.5e7 random quotients; in theory it can miss by 1 ulp in rare cases)
    at three FMA-unit operations instead of a division (measured ~0.6 us/step faster
    than dividing: the divider is not fully pipelined).  A plain ``u * r`` is *not* good
    enough: its bias near ``d = 1`` drifts the rows (8e-6 from the reference after 3,000
    steps).  Compiled without ``reassoc``, which would cancel the correction.
    """
    q = u * r
    e = u - q * d
    return q + e * r


def _sweep2(wb, rc, za, zb, xa, xb, H, Dp):
    """``xa = (wb @ za) * rc`` and ``xb = (wb @ zb) * rc``; returns their first argmax.

    Four rows at a time, so that the loads of ``za`` and ``zb`` are shared by four
    rows and the eight dot products stay in registers; the maxima are tracked on
    the way (strict ``>`` in increasing row order: the first index, as ``np.argmax``).
    """
    H4 = H - H % 4
    ba = np.float32(-np.inf)
    bb = np.float32(-np.inf)
    ka = 0
    kb = 0
    for j in range(0, H4, 4):
        a0 = np.float32(0.0)
        a1 = np.float32(0.0)
        a2 = np.float32(0.0)
        a3 = np.float32(0.0)
        b0 = np.float32(0.0)
        b1 = np.float32(0.0)
        b2 = np.float32(0.0)
        b3 = np.float32(0.0)
        for i in range(Dp):
            u = za[i]
            v = zb[i]
            w0 = wb[j, i]
            w1 = wb[j + 1, i]
            w2 = wb[j + 2, i]
            w3 = wb[j + 3, i]
            a0 += w0 * u
            b0 += w0 * v
            a1 += w1 * u
            b1 += w1 * v
            a2 += w2 * u
            b2 += w2 * v
            a3 += w3 * u
            b3 += w3 * v
        a0 *= rc[j]
        a1 *= rc[j + 1]
        a2 *= rc[j + 2]
        a3 *= rc[j + 3]
        b0 *= rc[j]
        b1 *= rc[j + 1]
        b2 *= rc[j + 2]
        b3 *= rc[j + 3]
        xa[j] = a0
        xa[j + 1] = a1
        xa[j + 2] = a2
        xa[j + 3] = a3
        xb[j] = b0
        xb[j + 1] = b1
        xb[j + 2] = b2
        xb[j + 3] = b3
        if a0 > ba:
            ba = a0
            ka = j
        if a1 > ba:
            ba = a1
            ka = j + 1
        if a2 > ba:
            ba = a2
            ka = j + 2
        if a3 > ba:
            ba = a3
            ka = j + 3
        if b0 > bb:
            bb = b0
            kb = j
        if b1 > bb:
            bb = b1
            kb = j + 1
        if b2 > bb:
            bb = b2
            kb = j + 2
        if b3 > bb:
            bb = b3
            kb = j + 3
    for j in range(H4, H):
        a0 = np.float32(0.0)
        b0 = np.float32(0.0)
        for i in range(Dp):
            w0 = wb[j, i]
            a0 += w0 * za[i]
            b0 += w0 * zb[i]
        a0 *= rc[j]
        b0 *= rc[j]
        xa[j] = a0
        xb[j] = b0
        if a0 > ba:
            ba = a0
            ka = j
        if b0 > bb:
            bb = b0
            kb = j
    return ka, kb


def _transpose_into(src, dst):
    """``dst[j, i] = src[i, j]`` over ``src``'s shape, in 16 x 16 tiles (cache friendly)."""
    n0, n1 = src.shape
    for a0 in range(0, n0, 16):
        b0 = min(a0 + 16, n0)
        for a1 in range(0, n1, 16):
            b1 = min(a1 + 16, n1)
            for i in range(a0, b0):
                for j in range(a1, b1):
                    dst[j, i] = src[i, j]


def _single_kernel(w_bu, w_td, Z, eta, eps, sleep_centre, rows, cols,
                   sigma_wake, sigma_sleep, trunc, wake_w, sleep_w, wb, wt, vec):
    # wb: W^bu, wt: W^td transposed (column j is row j); both (H, Dp) zeros, rows padded
    # to whole 64-byte vectors and 64-byte aligned (see _aligned_zeros); vec: (4, Dp) zeros
    # likewise, for z_r, the Eq. (1) error, this and the next input
    H, D = w_bu.shape
    T = Z.shape[0]
    if T == 0:
        return
    tiny = np.float32(TINY)
    Dp = wb.shape[1]
    G = _envelope_table(rows, cols, sigma_wake, trunc)
    grr, grc = _table_radii(G)
    Bt, brad = _blob_table(rows, cols, sigma_sleep)
    for j in range(H):
        for i in range(D):
            wb[j, i] = w_bu[j, i]
    _transpose_into(w_td, wt)
    x = np.zeros(H, np.float32)
    xs = np.zeros(H, np.float32)
    xn = np.zeros(H, np.float32)
    zr = vec[0]
    e = vec[1]
    zc = vec[2]
    zn = vec[3]
    win = np.empty(H, np.int64)
    gv = np.empty(H, np.float32)
    bidx = np.empty(H, np.int64)
    cs = np.ones(H, np.float32)                # row j of W^bu is wb[j] / cs[j]
    rc = np.ones(H, np.float32)                # 1 / cs (activations only)
    for i in range(D):
        zc[i] = Z[0, i]
    kx = _sweep2(wb, rc, zc, zc, x, xn, H, Dp)[1]     # winner of this step's x

    for t in range(T):
        # ---- wake: winner, envelope r^c, z~ = W^td r^c, Eq. (1) on the window ----
        k = kx
        nw = _table_window_box(k, rows, cols, G, grr, grc, win, gv)
        et = np.float32(eta[t])
        for i in range(D):
            zc[i] = Z[t, i]
        e[:] = 0
        nw4 = nw - nw % 4
        for q in range(0, nw4, 4):
            g0 = gv[q]
            g1 = gv[q + 1]
            g2 = gv[q + 2]
            g3 = gv[q + 3]
            j0 = win[q]
            j1 = win[q + 1]
            j2 = win[q + 2]
            j3 = win[q + 3]
            for i in range(Dp):
                e[i] += (g0 * wt[j0, i] + g1 * wt[j1, i]) + (g2 * wt[j2, i] + g3 * wt[j3, i])
        for q in range(nw4, nw):
            g = gv[q]
            j = win[q]
            for i in range(Dp):
                e[i] += g * wt[j, i]
        for i in range(Dp):
            e[i] = et * (zc[i] - e[i])
        for q in range(nw):
            g = gv[q]
            j = win[q]
            for i in range(Dp):
                v = wt[j, i] + e[i] * g                              # Eq. (1)
                wt[j, i] = v if v >= tiny else np.float32(0.0)
        if t == 0:                          # the reference clips all of W^td every step
            for j in range(H):
                for i in range(Dp):
                    v = wt[j, i]
                    wt[j, i] = v if v >= tiny else np.float32(0.0)
        # ---- sleep: z_r = W^td r^r from the binary blob (W^td just updated) ----
        nb = _blob_units_table(sleep_centre[t], rows, cols, Bt, brad, bidx)
        zr[:] = 0
        for q in range(nb):
            j = bidx[q]
            for i in range(Dp):
                zr[i] += wt[j, i]
        tn = t + 1 if t + 1 < T else t
        for i in range(D):
            zn[i] = Z[tn, i]
        k2, kx = _sweep2(wb, rc, zr, zn, xs, xn, H, Dp)
        ns = _table_window_box(k2, rows, cols, G, grr, grc, win, gv)
        ep = np.float32(eps[t])
        bx = xn[kx]
        rescan = False
        for q in range(ns):
            # Eq. (2) + clip, unit length kept as the row's scale cs[j] (the stored row
            # is the clipped v, so one pass), and the next wake activation of the row
            j = win[q]
            a = ep * gv[q]
            c = cs[j]
            r = rc[j]
            nn = np.float32(0.0)
            s2 = np.float32(0.0)
            for i in range(Dp):
                w = _div_exact(wb[j, i], c, r)
                v = w + a * (zr[i] - w)                              # Eq. (2)
                v = v if v >= tiny else np.float32(0.0)
                wb[j, i] = v
                nn += v * v
                s2 += v * zn[i]
            nrm = np.float32(math.sqrt(nn))
            if nrm < np.float32(1e-12):
                nrm = np.float32(1e-12)
            cs[j] = nrm
            rc[j] = np.float32(1.0) / nrm
            v = s2 * rc[j]
            xn[j] = v
            # next step's winner: the sweep's, unless a changed row beats it or it changed
            if j == kx:
                rescan = True
            elif v > bx or (v == bx and j < kx):
                bx = v
                kx = j
        if rescan:
            kx = _argmax_vec(xn)
        if t == 0:
            nclip = 0
            for j in range(H):
                for i in range(Dp):
                    v = wb[j, i]
                    nv = v if v >= tiny else np.float32(0.0)
                    nclip += nv != v
                    wb[j, i] = nv
            if nclip > 0:
                kx = _sweep2(wb, rc, zn, zn, xs, xn, H, Dp)[1]
        wake_w[t] = k
        sleep_w[t] = k2
        x, xn = xn, x
    for j in range(H):
        c = cs[j]
        for i in range(D):
            v = wb[j, i] / c
            w_bu[j, i] = v if v >= tiny else np.float32(0.0)
    _transpose_into(wt[:, :D], w_td)


# ---------------------------------------------------------------------------
# HM area (Fig. 5b, lower layer)
# ---------------------------------------------------------------------------

def _transfer_vec(x, out, ebuf, ibuf, fbuf, beta, lnn):
    """``out = 1 / (1 + exp(ln n - beta x))`` (the HM transfer), vectorised float32.

    exp is evaluated as 2^k p(f) (Cody-Waite reduction, degree-6 Taylor polynomial,
    relative error < 2e-7) so the loops compile to SIMD; 2^k is built in ``ibuf``,
    an int32 view of ``fbuf``.  The argument is clamped to [-87, 88], where the
    result is 1 or < 1e-38 anyway.
    """
    H = x.shape[0]
    b32 = np.float32(beta)
    l32 = np.float32(lnn)
    for j in range(H):
        a = l32 - b32 * x[j]
        a = min(max(a, np.float32(-87.0)), np.float32(88.0))
        kf = np.float32(math.floor(a * np.float32(1.4426950408889634) + np.float32(0.5)))
        f = a - kf * np.float32(0.693359375)
        f = f + kf * np.float32(2.12194440e-4)
        p = np.float32(1.0 / 720.0)
        p = p * f + np.float32(1.0 / 120.0)
        p = p * f + np.float32(1.0 / 24.0)
        p = p * f + np.float32(1.0 / 6.0)
        p = p * f + np.float32(0.5)
        p = p * f + np.float32(1.0)
        p = p * f + np.float32(1.0)
        ebuf[j] = p
        ibuf[j] = (np.int32(kf) + np.int32(127)) << np.int32(23)
    for j in range(H):
        out[j] = np.float32(1.0) / (np.float32(1.0) + ebuf[j] * fbuf[j])


def _hm_kernel(w_bu, w_td, Z, eta, eps, sleep_centre, rows, cols,
               beta, n, decay, sigma_sleep, mean_rs, delta, gated, printed):
    # delta: Eq. (2) as the wake-sleep delta rule eps ((r_r - r~) z_r - decay w), else
    # the "toward" reading eps (r~ (z_r - w) - decay w), or with printed its printed sign
    # eps (r~ (w - z_r) - decay w)  (kernels.HM_EQ2_FORMS); gated: the decay times the
    # unit's activity (r^s_j in Eq. (1), r~_j in Eq. (2))
    H, D = w_bu.shape
    T = Z.shape[0]
    if T == 0:
        return
    lnn = math.log(n)
    tiny = np.float32(TINY)
    dec = np.float32(decay)
    wT = np.ascontiguousarray(w_bu.T)          # (D, H): long unit-stride rows over j
    x = np.zeros(H, np.float32)
    xs = np.zeros(H, np.float32)
    rs = np.zeros(H, np.float32)
    rt = np.zeros(H, np.float32)
    ebuf = np.zeros(H, np.float32)
    ibuf = np.zeros(H, np.int32)
    fbuf = ibuf.view(np.float32)
    zr = np.zeros(D, np.float32)
    bidx = np.empty(H, np.int64)
    rr = np.zeros(H, np.float32)             # the sleep blob r_r as a vector (delta rule)
    gd = np.full(H, dec, np.float32)         # the decay of unit j (times r_j when gated)
    for i in range(D):
        zi = Z[0, i]
        if zi != 0:
            for j in range(H):
                x[j] += zi * wT[i, j]
    for t in range(T):
        # ---- wake: r^s = transfer(W^bu z), then Eq. (1) + decay, row by row ----
        _transfer_vec(x, rs, ebuf, ibuf, fbuf, beta, lnn)
        tot = 0.0
        for j in range(H):
            tot += rs[j]
        mean_rs[t] = tot / H
        et = np.float32(eta[t])
        nb = _blob_units(sleep_centre[t], rows, cols, sigma_sleep, bidx)
        if gated:
            for j in range(H):
                gd[j] = dec * rs[j]
        for i in range(D):
            s = np.float32(0.0)
            for j in range(H):
                s += w_td[i, j] * rs[j]
            e = Z[t, i] - s                                         # z_i - z~_i
            for j in range(H):
                v = w_td[i, j] + et * (e * rs[j] - gd[j] * w_td[i, j])  # Eq. (1)
                w_td[i, j] = v if v >= tiny else np.float32(0.0)
            s = np.float32(0.0)
            for q in range(nb):                                     # z_r = W^td r^r
                s += w_td[i, bidx[q]]
            zr[i] = s
        # ---- sleep: r~ = transfer(W^bu z_r), Eq. (2) + decay, next wake activation ----
        xs[:] = 0
        for i in range(D):
            zi = zr[i]
            if zi != 0:
                for j in range(H):
                    xs[j] += zi * wT[i, j]
        _transfer_vec(xs, rt, ebuf, ibuf, fbuf, beta, lnn)
        if gated:
            for j in range(H):
                gd[j] = dec * rt[j]
        ep = np.float32(eps[t])
        tn = t + 1 if t + 1 < T else t
        x[:] = 0
        if delta:
            for q in range(nb):
                rr[bidx[q]] = np.float32(1.0)
            for j in range(H):
                rt[j] = rr[j] - rt[j]                               # r_r - r~
            for i in range(D):
                zi = zr[i]
                zn = Z[tn, i]
                for j in range(H):
                    wv = wT[i, j]
                    v = wv + ep * (rt[j] * zi - gd[j] * wv)         # Eq. (2), delta rule
                    v = v if v >= tiny else np.float32(0.0)
                    wT[i, j] = v
                    x[j] += zn * v
            for q in range(nb):
                rr[bidx[q]] = np.float32(0.0)
        elif printed:
            for i in range(D):
                zi = zr[i]
                zn = Z[tn, i]
                for j in range(H):
                    wv = wT[i, j]
                    v = wv + ep * (rt[j] * (wv - zi) - gd[j] * wv)  # Eq. (2), printed sign
                    v = v if v >= tiny else np.float32(0.0)
                    wT[i, j] = v
                    x[j] += zn * v
        else:
            for i in range(D):
                zi = zr[i]
                zn = Z[tn, i]
                for j in range(H):
                    wv = wT[i, j]
                    v = wv + ep * (rt[j] * (zi - wv) - gd[j] * wv)  # Eq. (2)
                    v = v if v >= tiny else np.float32(0.0)
                    wT[i, j] = v
                    x[j] += zn * v
    w_bu[:, :] = wT.T


# ---------------------------------------------------------------------------
# SOM (Fig. 5b, upper layer)
# ---------------------------------------------------------------------------

def _som_kernel(w, inputs, alpha, sigma, rows, cols, trunc, prune, split, out, n_exact):
    K, D = w.shape
    T = inputs.shape[0]
    tiny = np.float32(TINY)
    dist = np.empty(K, np.float32)           # exact squared distance to I[t] where done[k]
    done = np.zeros(K, np.bool_)
    # Lower bounds on the distance of row k to I[t] over the first `split` columns (the
    # language code) and over the rest (<= 0: unknown).  Two parts so that a new word,
    # a big jump confined to the language units, leaves the other bound tight.
    lb1 = np.zeros(K, np.float64)
    lb2 = np.zeros(K, np.float64)
    win = np.empty(K, np.int64)
    gv = np.empty(K, np.float32)
    x = inputs[0].copy()                      # 1-D copies of I[t] and I[t+1] (vectorise)
    xn = inputs[0].copy()
    for t in range(T):
        for i in range(D):
            x[i] = inputs[t, i]
        # winner = argmin ||w_k - i||, first index on ties.  Rows whose distance the
        # previous update already computed are exact; a row whose bound lb1^2 + lb2^2
        # exceeds the best distance so far cannot win and is skipped (triangle
        # inequality: the same winner as a full search).
        bd = np.inf
        bk = K
        for k in range(K):
            if done[k] and (dist[k] < bd or (dist[k] == bd and k < bk)):
                bd = dist[k]
                bk = k
        ne = 0
        for k in range(K):
            if done[k]:
                done[k] = False
                continue
            if prune:
                v1 = lb1[k] if lb1[k] > 0 else 0.0
                v2 = lb2[k] if lb2[k] > 0 else 0.0
                if v1 * v1 + v2 * v2 > bd:
                    continue
            s = np.float32(0.0)
            for i in range(D):                 # one loop from 0: it vectorises best
                d = w[k, i] - x[i]
                s += d * d
            ne += 1
            if prune:
                s1 = np.float32(0.0)
                for i in range(split):
                    d = w[k, i] - x[i]
                    s1 += d * d
                # margins cover float32 rounding of the sums (relative ~1e-6)
                lb1[k] = math.sqrt(s1) * (1.0 - 1e-4)
                lb2[k] = math.sqrt(max(float(s) - float(s1) - 1e-5 * float(s), 0.0))
            if s < bd or (s == bd and k < bk):
                bd = s
                bk = k
        out[t] = bk
        n_exact[t] = ne
        nw = _envelope_window(bk, rows, cols, sigma[t], trunc, win, gv)
        a = np.float32(alpha[t])
        if t + 1 < T:
            for i in range(D):
                xn[i] = inputs[t + 1, i]
            if prune:
                # an unmoved row is at most |I[t+1] - I[t]| (per part) further away
                s1 = 0.0
                s2 = 0.0
                for i in range(D):
                    d = float(xn[i]) - float(x[i])
                    if i < split:
                        s1 += d * d
                    else:
                        s2 += d * d
                st1 = math.sqrt(s1) * (1.0 + 1e-4) + 1e-7
                st2 = math.sqrt(s2) * (1.0 + 1e-4) + 1e-7
                for k in range(K):
                    lb1[k] -= st1
                    lb2[k] -= st2
            for q in range(nw):                        # update + distance to I[t+1]
                k = win[q]
                g = a * gv[q]
                s = np.float32(0.0)
                for i in range(D):
                    v = w[k, i] + g * (x[i] - w[k, i])
                    v = v if abs(v) >= tiny else np.float32(0.0)
                    w[k, i] = v
                    d = v - xn[i]
                    s += d * d
                dist[k] = s
                done[k] = True
                if prune:
                    s1 = np.float32(0.0)
                    for i in range(split):
                        d = w[k, i] - xn[i]
                        s1 += d * d
                    lb1[k] = math.sqrt(s1) * (1.0 - 1e-4)
                    lb2[k] = math.sqrt(max(float(s) - float(s1) - 1e-5 * float(s), 0.0))
        else:
            for q in range(nw):
                k = win[q]
                g = a * gv[q]
                for i in range(D):
                    v = w[k, i] + g * (x[i] - w[k, i])
                    w[k, i] = v if abs(v) >= tiny else np.float32(0.0)


# ---------------------------------------------------------------------------
# Lazy compilation
# ---------------------------------------------------------------------------

_HELPERS = ("_window", "_envelope_window", "_blob_units", "_argmax_first",
            "_envelope_table", "_table_radii", "_table_window_box", "_blob_table",
            "_blob_units_table", "_argmax_vec", "_div_exact", "_sweep2", "_transpose_into",
            "_transfer_vec")
_KERNELS = ("_single_kernel", "_hm_kernel", "_som_kernel", "_readout_kernel")
_JIT = {}


def _readout_kernel(w, R, Y, eta):
    """``w += eta_t (y_t - w r_t) r_t^T`` for t = 0 .. T-1 (the reference's loop, compiled)."""
    K, H = w.shape
    e = np.zeros(K, np.float32)
    for t in range(R.shape[0]):
        for k in range(K):
            s = np.float32(0.0)
            for j in range(H):
                s += w[k, j] * R[t, j]
            e[k] = np.float32(eta[t]) * (Y[t, k] - s)
        for k in range(K):
            for j in range(H):
                w[k, j] += e[k] * R[t, j]


def _prefer_wide_vectors():
    """Let LLVM use 512-bit vectors where the CPU has AVX-512 (set before Numba's import).

    LLVM prefers 256-bit vectors on AVX-512 CPUs by default; the single-layer step runs
    ~14 % faster with 512 (15.5 -> 13.4 us, docs/performance.md).  Numba reads its CPU
    features once, at import, for the whole process, so this is done only when Numba is not
    imported yet and ``NUMBA_CPU_FEATURES`` is not set (set it, or
    ``MIRRORBOT_VECTOR_BITS=256``, to choose yourself).  Returns the features string or None.
    """
    if ("numba" in sys.modules or "NUMBA_CPU_FEATURES" in os.environ
            or os.environ.get("MIRRORBOT_VECTOR_BITS", "512") != "512"):
        return None
    try:
        import llvmlite.binding as llvm
        llvm.initialize_native_target()
        feats = llvm.get_host_cpu_features()
        if not feats.get("avx512f", False):
            return None
        flat = feats.flatten() + ",-prefer-256-bit"
    except Exception:          # an llvmlite without these calls: keep Numba's default
        return None
    os.environ["NUMBA_CPU_FEATURES"] = flat
    return flat


def _compiled(name):
    """The Numba dispatcher of kernel ``name``, created on first use (disk-cached)."""
    if not _JIT:
        _prefer_wide_vectors()
        import numba
        g = globals()
        # Rebind helper names to their dispatchers so the kernels call compiled code.
        for h in _HELPERS:
            if not hasattr(g[h], "py_func"):
                fm = {"contract"} if h == "_div_exact" else _FASTMATH
                g[h] = numba.njit(cache=True, nogil=True, fastmath=fm)(g[h])
        for kname in _KERNELS:
            _JIT[kname] = numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)(g[kname])
    return _JIT[name]


def is_compiled():
    """True once every kernel has a compiled (or cache-loaded) specialisation."""
    return bool(_JIT) and all(len(d.signatures) > 0 for d in _JIT.values())


def warmup():
    """Compile (or load from the disk cache) all kernels with tiny inputs; returns seconds."""
    import time
    t0 = time.perf_counter()
    rng = np.random.default_rng(0)
    H, D = 6, 5
    w_bu = rng.random((H, D), dtype=np.float32)
    w_td = rng.random((D, H), dtype=np.float32)
    Z = rng.random((3, D), dtype=np.float32)
    r = np.full(3, 0.01, np.float32)
    c = np.zeros(3, np.int64)
    train_single(w_bu, w_td, Z, r, r, c, (2, 3), 1.0, 1.0, DEFAULT_TRUNC)
    train_hm(w_bu, w_td, Z, r, r, c, (2, 3), 2.0, 64.0, 0.015, 1.0)
    train_som(w_bu, Z, r, np.ones(3, np.float32), (2, 3), DEFAULT_TRUNC)
    train_readout(np.zeros((2, H), np.float32), rng.random((3, H), dtype=np.float32),
                  rng.random((3, 2), dtype=np.float32), r)
    return time.perf_counter() - t0


# ---------------------------------------------------------------------------
# Public API (validation, then the compiled kernel)
# ---------------------------------------------------------------------------

def _inputs(name, X, D):
    """C-contiguous float32 (T, D) inputs, values below ``TINY`` flushed to 0 (copy if needed)."""
    X = np.asarray(X)
    if X.ndim != 2 or X.shape[1] != D:
        raise ValueError(f"{name} must have shape (T, {D}), got {X.shape}")
    X = np.ascontiguousarray(X, dtype=np.float32)
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    small = (X != 0) & (np.abs(X) < TINY)                       # see TINY
    if small.any():
        X = np.where(small, np.float32(0.0), X)
    return X


def _weights(name, a, shape=None):
    if not isinstance(a, np.ndarray) or a.dtype != np.float32 or a.ndim != 2:
        raise ValueError(f"{name} must be a 2-D float32 ndarray (updated in place), got "
                         f"{type(a).__name__} {getattr(a, 'dtype', '')} {np.shape(a)}")
    if not a.flags.c_contiguous or not a.flags.writeable:
        raise ValueError(f"{name} must be C-contiguous and writeable (it is updated in place)")
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    return a


def _grid(grid_shape, H, what):
    try:
        rows, cols = (int(v) for v in grid_shape)
    except (TypeError, ValueError):
        raise ValueError(f"grid_shape must be (rows, cols), got {grid_shape!r}") from None
    if rows <= 0 or cols <= 0 or rows * cols != H:
        raise ValueError(f"grid_shape {tuple(grid_shape)} does not hold {H} {what}")
    return rows, cols


def _per_step(name, a, T, dtype=np.float32):
    a = np.ascontiguousarray(a, dtype=dtype)
    if a.shape != (T,):
        raise ValueError(f"{name} must have shape ({T},), got {a.shape}")
    return a


def _positive(name, v):
    v = float(v)
    if not v > 0 or not math.isfinite(v):
        raise ValueError(f"{name} must be a positive finite number, got {v!r}")
    return v


def _trunc(trunc):
    trunc = float(trunc)
    if not 0.0 <= trunc < 1.0:
        raise ValueError(f"trunc must be in [0, 1), got {trunc!r}")
    return trunc


def _common(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape):
    _weights("w_bu", w_bu)
    H, D = w_bu.shape
    _weights("w_td", w_td, (D, H))
    Z = _inputs("Z", Z, D)
    T = Z.shape[0]
    eta = _per_step("eta", eta, T)
    eps = _per_step("eps", eps, T)
    sc = _per_step("sleep_centre", sleep_centre, T, np.int64)
    if T and (sc.min() < 0 or sc.max() >= H):
        raise ValueError(f"sleep_centre values must be unit indices in [0, {H}), got "
                         f"[{sc.min()}, {sc.max()}]")
    rows, cols = _grid(grid_shape, H, "hidden units")
    return Z, eta, eps, sc, rows, cols, T


def train_single(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape,
                 sigma_wake, sigma_sleep, trunc):
    """Wake-sleep training of the single-layer model (Fig. 5a), T steps (fast).

    Same contract as :func:`mirrorbot_student.kernels.train_single`.

    Parameters
    ----------
    w_bu : ndarray float32, shape (H, D), C-contiguous
        Bottom-up weights, updated in place (window rows kept at unit length).
    w_td : ndarray float32, shape (D, H), C-contiguous
        Top-down weights, updated in place.
    Z : ndarray float32, shape (T, D)
        Inputs ``z = [vision | motor | language]``.
    eta, eps : ndarray, shape (T,)
        Per-step wake / sleep rates (schedule and motor-change boost applied).
    sleep_centre : ndarray int64, shape (T,)
        Centre unit of each step's sleep blob.
    grid_shape : (rows, cols)
    sigma_wake, sigma_sleep : float
        Widths of the wake envelope and the sleep blob, in grid units.
    trunc : float in [0, 1)
        Envelope values below this are 0 (0 = no truncation, whole grid).

    Returns
    -------
    wake_winner, sleep_winner : ndarray int64, shape (T,)
    """
    Z, eta, eps, sc, rows, cols, T = _common(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape)
    sw = _positive("sigma_wake", sigma_wake)
    ss = _positive("sigma_sleep", sigma_sleep)
    tr = _trunc(trunc)
    wake_w = np.empty(T, np.int64)
    sleep_w = np.empty(T, np.int64)
    H, D = w_bu.shape
    Dp = (D + 15) // 16 * 16
    _compiled("_single_kernel")(w_bu, w_td, Z, eta, eps, sc, rows, cols, sw, ss, tr,
                                wake_w, sleep_w, _aligned_zeros((H, Dp)), _aligned_zeros((H, Dp)),
                                _aligned_zeros((4, Dp)))
    return wake_w, sleep_w


def _aligned_zeros(shape, align=64):
    """float32 zeros whose first element sits on an ``align``-byte boundary.

    malloc gives 16-byte alignment, and whether a large buffer comes from mmap or the heap
    changes from call to call; with rows of whole 64-byte vectors, a misaligned start makes
    every vector load straddle two cache lines (measured: the single-layer step varied
    between ~14 and ~18 us from one call to the next).
    """
    n = int(np.prod(shape))
    buf = np.zeros(n + align // 4, np.float32)
    off = (-buf.ctypes.data % align) // 4
    return buf[off:off + n].reshape(shape)


def train_hm(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape, beta, n, decay, sigma_sleep,
             eq2_rule="toward", gated=False):
    """Wake-sleep training of the HM area (Fig. 5b), T steps (fast).

    Same contract as :func:`mirrorbot_student.kernels.train_hm`: transfer
    ``r_s = e^{beta r_l} / (e^{beta r_l} + n)``, Eqs. (1) and (2) with the weight
    decay ``-decay * w`` inside the rate products (``gated``: times the unit's
    activity too), non-negative weights.

    Parameters
    ----------
    w_bu : ndarray float32, shape (H, D);  w_td : ndarray float32, shape (D, H)
        Updated in place.
    Z : ndarray float32, shape (T, D)
    eta, eps : ndarray, shape (T,)
    sleep_centre : ndarray int64, shape (T,)
    grid_shape : (rows, cols)
    beta, n : float
        Transfer slope and sparseness (2 and 64 in the paper).
    decay : float
        Weight-decay coefficient (0.015 in the paper).
    sigma_sleep : float
    eq2_rule : "toward", "delta" or "printed"
        Reading of Eq. (2) (``kernels.HM_EQ2_FORMS``).
    gated : bool
        Decay gated by the unit's activity (``decay_mode="gated"``).

    Returns
    -------
    ndarray float64, shape (T,)
        Mean wake activation ``r_s`` of each step.
    """
    if eq2_rule not in HM_EQ2_FORMS:
        raise ValueError(f"eq2_rule must be one of {HM_EQ2_FORMS}, got {eq2_rule!r}")
    Z, eta, eps, sc, rows, cols, T = _common(w_bu, w_td, Z, eta, eps, sleep_centre, grid_shape)
    beta = float(beta)
    if not math.isfinite(beta):
        raise ValueError(f"beta must be finite, got {beta!r}")
    n = _positive("n", n)
    decay = float(decay)
    if not (decay >= 0 and math.isfinite(decay)):
        raise ValueError(f"decay must be a non-negative finite number, got {decay!r}")
    ss = _positive("sigma_sleep", sigma_sleep)
    mean_rs = np.empty(T, np.float64)
    _compiled("_hm_kernel")(w_bu, w_td, Z, eta, eps, sc, rows, cols, beta, n, decay, ss,
                            mean_rs, eq2_rule == "delta", bool(gated), eq2_rule == "printed")
    return mean_rs


def train_readout(w, R, Y, eta):
    """Delta-rule read-out, T steps (fast); same contract as the reference's.

    ``w += eta_t (y_t - w r_t) r_t^T`` in order (the ``omitted_readout`` of 'hm-pick').

    Parameters
    ----------
    w : ndarray float32, shape (K, H), C-contiguous
        Read-out weights, updated in place.
    R : ndarray float32, shape (T, H) ; Y : ndarray float32, shape (T, K)
    eta : ndarray, shape (T,)
    """
    _check_readout(w, R, Y, eta)              # the reference's check: one contract
    if not w.flags.c_contiguous:
        raise ValueError("train_readout needs a C-contiguous w (updated in place)")
    _compiled("_readout_kernel")(w, np.ascontiguousarray(R), np.ascontiguousarray(Y),
                                 np.ascontiguousarray(eta, dtype=np.float32))


def train_som(w, inputs, alpha, sigma, grid_shape, trunc, prune=True, split=80,
              return_work=False):
    """Kohonen SOM training, T steps (fast).

    Same contract as :func:`mirrorbot_student.kernels.train_som`:
    ``k' = argmin_k ||w_k - i||`` (first on ties),
    ``T_k = exp(-d2(k, k') / (2 sigma^2))`` (0 where ``< trunc``),
    ``w_k += alpha T_k (i - w_k)``.

    Parameters
    ----------
    w : ndarray float32, shape (K, D), C-contiguous
        SOM weights, updated in place.
    inputs : ndarray float32, shape (T, D)
        The contract's ``I``.
    alpha, sigma : ndarray, shape (T,)
    grid_shape : (rows, cols)
    trunc : float in [0, 1)
    prune : bool
        Skip the distance of rows whose triangle-inequality lower bound already exceeds
        the best distance found (same winners; False = plain full search).
    split : int
        The bounds are kept separately for columns ``[0, split)`` and the rest; 80 = the
        language part of the contract's ``I = [language | HM activation]``.  Any value
        gives the same result, only the amount of skipped work differs.
    return_work : bool
        Also return the number of rows whose distance was computed in the search, (T,).

    Returns
    -------
    ndarray int64, shape (T,)
        The winner of each step (and the work counts if ``return_work``).
    """
    _weights("w", w)
    K, D = w.shape
    inputs = _inputs("I", inputs, D)
    T = inputs.shape[0]
    alpha = _per_step("alpha", alpha, T, np.float64)
    sigma = _per_step("sigma", sigma, T, np.float64)
    if T and not (sigma.min() > 0):
        raise ValueError(f"sigma must be positive at every step, got min {sigma.min()!r}")
    rows, cols = _grid(grid_shape, K, "SOM units")
    tr = _trunc(trunc)
    out = np.empty(T, np.int64)
    work = np.empty(T, np.int64)
    split = min(max(int(split), 0), D)
    _compiled("_som_kernel")(w, inputs, alpha, sigma, rows, cols, tr, bool(prune), split, out,
                             work)
    return (out, work) if return_work else out
