# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot figures``: the paper's figures (4, 6-13) regenerated from our own weights and runs.

    mirrorbot figures --weights FILE [--weights FILE ...] [--model NAME ...] [--words W ...]
                      [--seed S] [--start X Y THETA] [--episodes N] [--curve-steps N]
                      [--curve-points K] [--curve-seconds T] [--no-curves] --out DIR

Every figure is drawn from the model it belongs to: give a single-layer and a hierarchical
weight file (``--weights`` twice) to get all of them.  Figures that need a model that was not
given are skipped with a note (printed, and listed in ``index.html``).  Output: one PNG per
figure with a descriptive name (``fig04_arena_trace.png``, ...) and ``index.html`` with each
PNG's caption and how it compares with the paper's figure.  docs/figures.md describes them.

All read-outs go through the models' public methods (``act``, ``perform``, ``recognise``,
``hidden_activation``, ``hm_activation``) and the teacher's ``run_episode``; no model
arithmetic is re-implemented here.  The module imports no ROS.
"""
from __future__ import annotations

import argparse
import html
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from mirrorbot_sim.constraints import check_output, seed_arg

#: Resolution of every PNG (pixel size = figsize * DPI exactly: no tight bounding box).
DPI = 100
#: One consistent style for all figures.
STYLE = {
    "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "xtick.labelsize": 7,
    "ytick.labelsize": 7, "legend.fontsize": 7, "figure.titlesize": 11,
    "axes.spines.top": False, "axes.spines.right": False, "figure.facecolor": "white",
    "savefig.facecolor": "white", "image.interpolation": "nearest", "image.cmap": "Greys",
}
#: Colours of the four motor units (forward, backward, turn right, turn left).
MOTOR_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
WORD_COLOURS = {"go": "tab:blue", "pick": "tab:green", "lift": "tab:purple"}
#: Default start pose of Fig. 7 (world X, Y, theta): upper middle of the arena facing the
#: front wall ("placed in the top middle of the arena facing upward").
FIG7_START = (0.0, 0.3, math.pi / 2)
#: Longest training-curve run by default (the curve copies the model's own total_steps up to this).
CURVE_MAX_STEPS = 50_000
#: Steps shown in Figs. 4, 11 and 12 ("ten movement steps").
N_SEQ = 10


# --------------------------------------------------------------------------- registry
@dataclass
class Figure:
    """One figure: file stem, the models it can be drawn from, its size and its texts."""

    stem: str
    needs: tuple            # model names it is drawn from; () = no model needed
    size: tuple             # inches (w, h); PNG is size * DPI pixels
    title: str
    compare: str            # how it compares with the paper's figure
    per_model: bool = True
    draw: object = None     # draw(ctx, model_entry, fig) -> caption (str)


@dataclass
class Rendered:
    """What happened to one figure: a written PNG or a skip with its reason."""

    name: str
    title: str
    path: str | None = None
    caption: str = ""
    compare: str = ""
    skipped: str | None = None
    size_px: tuple = ()
    seconds: float = 0.0


@dataclass
class ModelEntry:
    """A loaded model and where it came from."""

    model: object
    path: str
    label: str              # 'single', 'hierarchical', 'hm-pick' (+ '-2' for duplicates)

    @property
    def kind(self):
        return self.model.MODEL


@dataclass
class Context:
    """Shared inputs of all figures (the test stream, the 'go' sequence, options)."""

    seed: int = 1
    words: tuple = ()
    start: tuple = FIG7_START
    episodes: int = 20
    curve_steps: int | None = None     # None: the model's total_steps, at most CURVE_MAX_STEPS
    curve_points: int = 5
    curve_seconds: float = 180.0
    curves: bool = True
    _cache: dict = field(default_factory=dict)

    def test_stream(self):
        """Teacher loop steps of ``episodes`` episodes per word (evaluation seed).

        Returns dict, Z, y, ep.
        """
        if "stream" not in self._cache:
            from .evaluate import _episode_ids, eval_stream
            from .models import WORDS, encode_demos
            d = eval_stream(self.episodes, self.seed)
            Z, _ = encode_demos(d)
            y = np.array([WORDS.index(str(w)) for w in d["word"]])
            self._cache["stream"] = (d, Z, y, _episode_ids(d))
        return self._cache["stream"]

    def go_sequence(self):
        """A teacher 'go' window of N_SEQ steps around its first motor change (Figs. 4, 11, 12).

        Returns
        -------
        poses : ndarray (N_SEQ, 3) ; actions : ndarray (N_SEQ,) int
        """
        if "go" not in self._cache:
            d, _, _, ep = self.test_stream()
            words = np.asarray(d["word"]).astype(str)
            act = np.asarray(d["action"]).astype(int)
            best = None
            for e in np.unique(ep[words == "go"]):
                idx = np.nonzero(ep == e)[0]
                if len(idx) < N_SEQ:
                    continue
                ch = np.nonzero(act[idx][1:] != act[idx][:-1])[0]
                if not len(ch):
                    continue
                # the paper: forward for the first 6 steps, then turning for the last 4
                s = int(np.clip(ch[0] + 1 - 6, 0, len(idx) - N_SEQ))
                score = abs((ch[0] + 1 - s) - 6)
                if best is None or score < best[0]:
                    best = (score, idx[s:s + N_SEQ])
                if score == 0:
                    break
            if best is None:
                idx = np.nonzero(words == "go")[0][:N_SEQ]
            else:
                idx = best[1]
            self._cache["go"] = (np.asarray(d["pose"])[idx], act[idx])
        return self._cache["go"]


# --------------------------------------------------------------------------- helpers
def _grid(model):
    from .models import grid_shape_of
    return grid_shape_of(model)


def _som_grid(model):
    from .models import grid_shape_of
    return grid_shape_of(model, "som")


def _imshow(
    ax, a, shape, title=None, cmap="Greys", vmin=None, vmax=None, colourbar=False, fig=None
):
    """Draw ``a`` reshaped to ``shape``, stretched from ``vmin`` (white) to ``vmax`` (dark).

    The stretch is done here rather than by matplotlib, which draws a map whose range is
    tiny next to its offset (an HM area near the transfer function's floor) as uniform.
    A map without any spread is drawn mid-grey and labelled 'uniform'.
    """
    a = np.asarray(a, np.float64).reshape(shape)
    lo = float(a.min()) if vmin is None else float(vmin)
    hi = float(a.max()) if vmax is None else float(vmax)
    flat = hi - lo <= 1e-9 * max(abs(hi), abs(lo), 1e-30)
    img = np.full(shape, 0.5) if flat else np.clip((a - lo) / (hi - lo), 0.0, 1.0)
    im = ax.imshow(img, cmap=cmap, vmin=0.0, vmax=1.0, aspect="equal", origin="upper")
    if flat:
        ax.text(
            shape[1] / 2 - 0.5, shape[0] / 2 - 0.5, f"uniform\n{hi:.3g}", ha="center", va="center",
            fontsize=7, color="tab:red"
        )
    if title:
        ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])
    for sp in ax.spines.values():
        sp.set_visible(True)
        sp.set_linewidth(0.5)
    if colourbar and fig is not None:
        cb = fig.colorbar(im, ax=ax, fraction=0.03, pad=0.02, ticks=[0.0, 0.5, 1.0])
        cb.ax.set_yticklabels([f"{lo:.4g}", f"{(lo + hi) / 2:.4g}", f"{hi:.4g}"])
    return im


def _row_range(arrays):
    """Common (min, max) of a row of maps, so the steps of a sequence are comparable."""
    a = np.asarray(arrays, np.float64)
    return float(a.min()), float(a.max())


def _area_axes(ax, shape, label):
    """Label an area map: column and row of the unit grid."""
    ax.set_xlabel(f"{label} column (0-{shape[1] - 1})", fontsize=7)
    ax.set_ylabel(f"row (0-{shape[0] - 1})", fontsize=7)


def _student_policy(model):
    """A closed-loop policy for one episode (its own action memory, as in evaluate).

    Seeded, so a figure of a model with the sampled read-out draws the same every time.
    """
    from .evaluate import student_policy
    return student_policy(model, seed=0)


def _draw_arena(ax, title=None):
    from matplotlib.patches import Rectangle
    from mirrorbot_sim.frame import HALF, LIMIT, TABLE_HALF_WIDTH, TARGET_XY
    ax.add_patch(Rectangle((-HALF, -HALF), 2 * HALF, 2 * HALF, fill=False, lw=3, ec="0.25"))
    ax.add_patch(
        Rectangle((-LIMIT, -LIMIT), 2 * LIMIT, 2 * LIMIT, fill=False, lw=0.5, ec="0.7", ls=":")
    )
    ax.add_patch(
        Rectangle(
            (TARGET_XY[0] - TABLE_HALF_WIDTH, TARGET_XY[1] - 0.06), 2 * TABLE_HALF_WIDTH, 0.06,
            fc="tab:brown", ec="k", lw=0.8, zorder=3
        )
    )
    ax.text(TARGET_XY[0], TARGET_XY[1] - 0.09, "target (table)", ha="center", va="top", fontsize=7,
            color="tab:brown")
    ax.set_xlim(-HALF - 0.05, HALF + 0.05)
    ax.set_ylim(-HALF - 0.05, HALF + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m), front wall at top")
    if title:
        ax.set_title(title)


def _draw_robot(ax, pose, colour="k", alpha=1.0, z=4):
    from matplotlib.patches import Circle
    from mirrorbot_sim.frame import ROBOT_RADIUS
    X, Y, th = (float(v) for v in pose)
    ax.add_patch(
        Circle((X, Y), ROBOT_RADIUS, fc="white", ec=colour, lw=1.2, alpha=alpha, zorder=z)
    )
    ax.plot(
        [X, X + ROBOT_RADIUS * math.cos(th)], [Y, Y + ROBOT_RADIUS * math.sin(th)], color=colour,
        lw=1.5, alpha=alpha, zorder=z + 1
    )


def _draw_trace(ax, poses, colour, label=None, ls="-", alpha=1.0, arrows=True):
    p = np.asarray(poses, float)
    ax.plot(p[:, 0], p[:, 1], ls, color=colour, lw=1.2, alpha=alpha, label=label, zorder=2)
    if arrows and len(p):
        # heading ticks show the turns in place that a position trace hides
        ax.quiver(
            p[:, 0], p[:, 1], np.cos(p[:, 2]), np.sin(p[:, 2]), color=colour, alpha=0.6 * alpha,
            scale=28, width=0.004, headwidth=3, zorder=2
        )


def _motor_maps(model):
    """HM activation from each motor unit alone, minus the all-zero baseline, shape (4, H)."""
    from .models import MOTOR_SIZE, VISION_SIZE
    zero_v = np.zeros((MOTOR_SIZE, VISION_SIZE), np.float32)
    maps = model.hm_activation(zero_v, np.eye(MOTOR_SIZE, dtype=np.float32))
    base = model.hm_activation(zero_v[:1], np.zeros((1, MOTOR_SIZE), np.float32))
    return np.asarray(maps - base, float)


def _hm_note(ctx, model):
    """A warning for the captions when the HM area responds the same in every unit."""
    from .models import M, V
    _, Z, _, _ = ctx.test_stream()
    r = np.asarray(model.hm_activation(Z[:50, V], Z[:50, M]), np.float64)
    spread = float(np.mean(np.ptp(r, axis=1) / np.maximum(np.abs(r).max(axis=1), 1e-30)))
    if spread < 1e-3:
        return (
            " NOTE: this HM area is (nearly) uniform - all units respond alike (relative spread "
            f"{spread:.1e}), so its maps carry no pattern; the model, not the drawing, is at "
            "fault."
        )
    return ""


def _rf_centres(model):
    """Grid position (row, col) of the strongest unit of each motor unit's HM receptive field."""
    maps = _motor_maps(model)
    cols = _grid(model)[1]
    k = np.argmax(maps, axis=1)
    # a field needs spread over the area: a uniform response marks no place
    return [
        (
            (int(i // cols), int(i % cols))
            if np.ptp(maps[a]) > 1e-6 * max(np.abs(maps[a]).max(), 1e-30)
            else None
        )
        for a, i in enumerate(k)
    ]


def _circle(ax, rc, colour, radius=2.5):
    from matplotlib.patches import Circle
    if rc is None:           # this motor unit has no receptive field on the area
        return
    ax.add_patch(Circle((rc[1], rc[0]), radius, fill=False, ec=colour, lw=1.2))


def _lang_image(a):
    from .phonemes import N_FEATURES, N_SLOTS
    return np.asarray(a, float).reshape(N_SLOTS, N_FEATURES)


# --------------------------------------------------------------------------- figures
def draw_fig04(ctx, entry, fig):
    from mirrorbot_teacher.behaviours import run_episode
    poses_t, _ = ctx.go_sequence()
    start = tuple(poses_t[0])
    ax = fig.add_subplot(1, 1, 1)
    _draw_arena(ax, "Arena, robot, walls and target; the last ten steps of 'go'")
    if entry is not None:
        res = run_episode("go", start, _student_policy(entry.model), cap=N_SEQ)
        who = f"student ({entry.label})"
    else:
        from mirrorbot_teacher.behaviours import teacher_action
        res = run_episode("go", start, teacher_action, cap=N_SEQ)
        who = "teacher (no performing model given)"
    _draw_trace(ax, res.poses, "tab:blue", label=f"{who} performing 'go'")
    if entry is not None:
        # wide and light underneath, so it stays visible where the student follows it exactly
        ax.plot(poses_t[:, 0], poses_t[:, 1], "-", color="0.6", lw=5, alpha=0.45, zorder=1,
                label="teacher's 'go' from the same start")
    _draw_robot(ax, res.poses[-1], "tab:blue")
    ax.plot(*res.poses[0][:2], "o", ms=4, color="k", label="start")
    # the perceptual frame the student sees: x from the front wall, y from the table, phi
    X, Y, th = res.poses[-1]
    from mirrorbot_sim.frame import HALF, world_to_perceived
    x, y, phi = world_to_perceived(X, Y, th)
    ax.annotate(
        "", xy=(X, HALF), xytext=(X, Y), arrowprops=dict(arrowstyle="<->", color="0.4", lw=0.8)
    )
    ax.text(
        0.97,
        0.03,
        f"final pose, perceptual frame:\nx = {float(x):.2f} m from the front wall\n"
        f"y = {float(y):+.2f} m from the table\nphi = {float(phi):+.0f} deg (0 = facing the wall)",
        transform=ax.transAxes,
        va="bottom",
        ha="right",
        fontsize=7,
        color="0.25",
        bbox=dict(fc="white", ec="0.8", lw=0.5),
    )
    ax.legend(loc="lower left", frameon=False)
    acts = " ".join("FBRL"[a] for a in res.actions)
    return (
        f"The {who} performing 'go' for {res.steps} steps from a start pose of the teacher's loop "
        f"(actions {acts}; F forward, B backward, R/L turn right/left); heading ticks on the "
        "trace. Wide grey: the teacher's ten steps from the same start."
    )


def draw_fig06(ctx, entry, fig):
    from .codes import language_code, phonemes
    from .phonemes import UncodableWordError, feature_table
    from .models import WORDS
    _, feats, _, _ = feature_table()
    words, notes = [], []
    for w in tuple(WORDS) + tuple(ctx.words):
        if w in words:
            continue
        try:
            language_code(w)
            words.append(w)
        except UncodableWordError as exc:
            notes.append(str(exc))
    n = len(words)
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    for ax, w in zip(axes, words):
        ph = phonemes(w)
        _imshow(ax, language_code(w), (4, 20), vmin=0, vmax=1)
        ax.set_yticks(range(4))
        ax.set_yticklabels([f"/{ph[i]}/" if i < len(ph) else "-" for i in range(4)], fontsize=8)
        ax.set_ylabel(f"'{w}'", rotation=0, ha="right", va="center", fontsize=10, labelpad=12)
    axes[-1].set_xticks(range(20))
    axes[-1].set_xticklabels(feats, rotation=90, fontsize=6)
    axes[-1].set_xlabel("phonetic feature (20 per phoneme slot)")
    axes[0].set_title("Language-area codes: 4 phoneme slots x 20 binary features (dark = 1)")
    cap = (f"Language codes of {', '.join(repr(w) for w in words)}: one row per phoneme slot, "
           "one column per feature.")
    if notes:
        cap += " Not coded: " + "; ".join(notes)
    return cap


def _outcome(res):
    return f"{'success' if res.success else 'failed'} in {res.steps} steps"


def draw_fig07(ctx, entry, fig):
    from mirrorbot_teacher.behaviours import WORDS, run_episode, teacher_action
    from .evaluate import memory_options_on, network_only
    words = ("pick",) if entry.kind == "hm-pick" else WORDS
    axes = fig.subplots(1, 3, squeeze=False)[0]
    parts = []
    for ax, w in zip(axes, WORDS):
        if w not in words:
            _draw_arena(ax, f"'{w}': not learned by {entry.label}")
            continue
        with network_only(entry.model):
            res = run_episode(w, ctx.start, _student_policy(entry.model))
        mem = (run_episode(w, ctx.start, _student_policy(entry.model))
               if memory_options_on(entry.model) else None)
        t = run_episode(w, ctx.start, teacher_action)
        outcome = (
            f"success in {res.steps} steps"
            if res.success
            else f"failed ({res.end_reason}, {res.steps} steps)"
        )
        n_act = np.bincount(res.actions, minlength=4)
        _draw_arena(
            ax,
            f"'{w}': {outcome}\nforward {n_act[0]}, backward {n_act[1]}, turns "
            f"{n_act[2] + n_act[3]}"
        )
        ax.plot(t.poses[:, 0], t.poses[:, 1], "-", color="0.6", lw=5, alpha=0.45, zorder=1,
                label=f"teacher ({t.steps} steps)")
        if mem is not None:
            ax.plot(mem.poses[:, 0], mem.poses[:, 1], ":", color="k", lw=1, alpha=0.7, zorder=2,
                    label=f"with controller memory ({_outcome(mem)})")
        _draw_trace(ax, res.poses, WORD_COLOURS[w], label=f"student ({entry.label}), network only")
        _draw_robot(ax, res.poses[-1], WORD_COLOURS[w])
        ax.plot(*ctx.start[:2], "o", ms=4, color="k")
        ax.legend(loc="lower left", frameon=False)
        if ax is not axes[0]:
            ax.set_ylabel("")
        parts.append(f"'{w}' {'succeeded' if res.success else 'failed'} in {res.steps} steps "
                     f"(teacher {t.steps}" + (f"; with the controller memories {_outcome(mem)}"
                                              if mem is not None else "") + ")")
    s = ctx.start
    return (
        f"The trained {entry.label} student instructed with each word from the same start "
        f"(X={s[0]:.2f}, Y={s[1]:.2f} m, theta={math.degrees(s[2]):.0f} deg), the network "
        "alone (strongest motor unit at every step): "
        + "; ".join(parts)
        + "."
    )


def _select_language_units(w_lang):
    """Three units active for only one word each and one active for every word (Fig. 8).

    Parameters
    ----------
    w_lang : ndarray (80, K) -- the weights from the hidden (or SOM) area to each language unit.

    Returns
    -------
    list of (unit, description)
    """
    from .codes import language_codes, word_only_units
    from .models import WORDS
    codes = language_codes(list(WORDS)) > 0                                  # (3, 80)
    spread = w_lang.std(axis=1)        # spatially selective units are the informative ones
    out = []
    for w, only in zip(WORDS, word_only_units(WORDS)):
        if len(only):
            u = int(only[np.argmax(spread[only])])
            out.append((u, f"active for '{w}' only"))
    n_active = codes.sum(axis=0)
    top = np.nonzero(n_active == n_active.max())[0]
    u = int(top[np.argmax(spread[top])])
    out.append((u, "active for all three words" if n_active.max() == 3
                else f"active for {n_active.max()} words"))
    return out


def draw_fig08(ctx, entry, fig):
    from .models import language_weights
    from .phonemes import feature_table
    _, feats, _, _ = feature_table()
    # hierarchical: no W^td from language; the SOM weights to the language units (the
    # transpose read-out of section 7) play that role, drawn on the SOM area
    w_lang, shape, area = language_weights(entry.model)
    sel = _select_language_units(w_lang)
    axes = fig.subplots(1, len(sel), squeeze=False)[0]
    for ax, (u, desc) in zip(axes, sel):
        _imshow(
            ax, w_lang[u], shape,
            f"language unit {u} (slot {u // 20 + 1}, {feats[u % 20]})\n{desc}"
        )
        _area_axes(ax, shape, area)
    what = "W^td" if entry.kind == "single" else "SOM weights"
    return (
        f"{what} from the {area} ({shape[0]} x {shape[1]}) to four language units of the "
        f"{entry.label} model (dark = strong): three units each active for one word only, one "
        "shared unit."
    )


def draw_fig09(ctx, entry, fig):
    from mirrorbot_sim.frame import ACTION_NAMES
    from .models import M
    m = entry.model
    shape = _grid(m)
    area = "hidden area" if entry.kind == "single" else "HM area"
    axes = fig.subplots(1, 4, squeeze=False)[0]
    w = m.w_td_[M]
    for ax, a in zip(axes, range(4)):
        _imshow(ax, w[a], shape, f"motor unit '{ACTION_NAMES[a]}'")
        _area_axes(ax, shape, area)
    # how scattered each motor unit's field is: the share of units above half its maximum
    frac = [(w[a] > 0.5 * w[a].max()).mean() if w[a].max() > 0 else 0.0 for a in range(4)]
    return (
        f"W^td from the {area} ({shape[0]} x {shape[1]}) to the four motor units of the "
        f"{entry.label} model (dark = strong). Share of units above half of each unit's maximum: "
        + ", ".join(f"{ACTION_NAMES[a]} {100 * f:.1f}%" for a, f in enumerate(frac))
        + "."
    )


def draw_fig10a(ctx, entry, fig):
    from mirrorbot_sim.frame import ACTION_NAMES
    from .models import MOTOR_SIZE, VISION_SIZE
    m = entry.model
    shape = _grid(m)
    motor_all = m.hm_activation(
        np.zeros((1, VISION_SIZE), np.float32), np.ones((1, MOTOR_SIZE), np.float32)
    )[0]
    vision_all = m.hm_activation(np.ones((1, VISION_SIZE), np.float32))[0]
    maps = _motor_maps(m)
    ax1, ax2 = fig.subplots(1, 2)
    _imshow(ax1, motor_all, shape, "all four motor units active (1)", fig=fig, colourbar=True)
    for a in range(4):
        mp = maps[a].reshape(shape)
        if mp.max() > 0:
            ax1.contour(mp, levels=[0.5 * mp.max()], colors=[MOTOR_COLOURS[a]], linewidths=0.9)
        ax1.plot([], [], color=MOTOR_COLOURS[a], label=ACTION_NAMES[a])
    ax1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4, frameon=False)
    _imshow(ax2, vision_all, shape, "all 96 vision units active (1)", fig=fig, colourbar=True)
    ax1.set_xlabel("HM area (contours: half-maximum field of each motor unit)", fontsize=7)
    ax2.set_xlabel("HM area", fontsize=7)
    # overlap of the two innervations: correlation over the HM units
    c = (
        float(np.corrcoef(motor_all, vision_all)[0, 1])
        if motor_all.std() > 0 and vision_all.std() > 0
        else 0.0
    )
    return (
        f"Innervation of the {entry.label} HM area ({shape[0]} x {shape[1]}, sparse activation "
        "r^s): left from all four motor units, right from all vision units. Correlation of the "
        f"two maps over the units: {c:+.2f} (negative = motor patches avoid the vision-dense "
        "regions, as in the paper)."
        + _hm_note(ctx, m)
    )


def _som_go_counts(ctx, m):
    """How often each SOM unit wins while the teacher's 'go' is observed, shape (K,)."""
    from .models import M, V
    d, Z, _, _ = ctx.test_stream()
    go = np.asarray(d["word"]).astype(str) == "go"
    som = m.hidden_activation(Z[go][:, V], Z[go][:, M], area="som")
    return np.asarray(som, float).sum(axis=0)


def draw_fig10b(ctx, entry, fig):
    from mirrorbot_sim.frame import ACTION_NAMES, FORWARD, TURN_LEFT
    m = entry.model
    shape, sshape = _grid(m), _som_grid(m)
    counts = _som_go_counts(ctx, m).reshape(sshape)
    # the 1 x 4 row of neighbouring SOM units that win most often during 'go'
    width = min(4, sshape[1])
    best, pos = -1.0, (0, 0)
    for r in range(sshape[0]):
        for c in range(sshape[1] - width + 1):
            s = counts[r, c:c + width].sum()
            if s > best:
                best, pos = s, (r, c)
    units = [pos[0] * sshape[1] + pos[1] + i for i in range(width)]
    axes = fig.subplots(1, width + 1, squeeze=False)[0]
    _imshow(axes[0], counts, sshape, "SOM wins during 'go'", cmap="Blues")
    from matplotlib.patches import Rectangle

    axes[0].add_patch(
        Rectangle((pos[1] - 0.5, pos[0] - 0.5), width, 1, fill=False, ec="tab:red", lw=1.2)
    )
    _area_axes(axes[0], sshape, "SOM")
    maps = _motor_maps(m)
    for ax, k in zip(axes[1:], units):
        rf = m.w_som_[k, 80:]
        _imshow(
            ax, rf, shape,
            f"SOM unit {k} (row {k // sshape[1]}, col {k % sshape[1]})\nwins "
            f"{int(counts.flat[k])}x in 'go'"
        )
        for a in (FORWARD, TURN_LEFT):
            mp = maps[a].reshape(shape)
            if mp.max() > 0:
                ax.contour(mp, levels=[0.5 * mp.max()], colors=[MOTOR_COLOURS[a]], linewidths=0.9)
        _area_axes(ax, shape, "HM")
    axes[1].plot(
        [], [], color=MOTOR_COLOURS[FORWARD], label=f"'{ACTION_NAMES[FORWARD]}' motor field"
    )
    axes[1].plot(
        [], [], color=MOTOR_COLOURS[TURN_LEFT], label=f"'{ACTION_NAMES[TURN_LEFT]}' motor field"
    )
    axes[1].legend(loc="upper left", bbox_to_anchor=(0.0, -0.12), ncol=2, frameon=False)
    # which motor field each RF binds: overlap of the RF with each motor unit's field
    binds = []
    has_field = [c is not None for c in _rf_centres(m)]
    for k in units:
        rf = np.asarray(m.w_som_[k, 80:], float)
        ov = [
            (rf * np.clip(maps[a], 0, None)).sum() if has_field[a] else -np.inf for a in range(4)
        ]
        binds.append(
            ACTION_NAMES[int(np.argmax(ov))] if any(has_field) else "none (no motor field)"
        )
    return ("Receptive fields on the HM area of four neighbouring SOM units (the row most often "
            "winning during observed 'go'), i.e. their weights from the HM area; contours: the "
            "'forward' and 'turn left' motor fields. Strongest motor overlap per unit: "
            + ", ".join(binds) + "." + _hm_note(ctx, m))


def _sequence_axes(fig, n_rows, labels):
    axes = fig.subplots(n_rows, N_SEQ, squeeze=False)
    for r, lab in enumerate(labels):
        axes[r, 0].set_ylabel(lab, fontsize=8)
    return axes


def _som_image(onehot, sshape, trail=None):
    img = np.zeros(sshape)
    if trail is not None:
        img += 0.25 * np.minimum(trail.reshape(sshape), 1)
    img += onehot.reshape(sshape)
    return np.minimum(img, 1)


def draw_fig11(ctx, entry, fig):
    from mirrorbot_sim.frame import ACTION_NAMES
    from .codes import decode_word, motor_code, vision_code_world
    m = entry.model
    shape, sshape = _grid(m), _som_grid(m)
    poses, acts = ctx.go_sequence()
    vis = np.asarray(vision_code_world(poses), np.float32).reshape(-1, 96)
    mot = np.stack([motor_code(a) for a in acts]).astype(np.float32)
    hm = m.hidden_activation(vis, mot)
    som = m.hidden_activation(vis, mot, area="som")
    lang = m.recognise(vis, mot)
    words, _ = decode_word(np.asarray(lang, float))
    centres = _rf_centres(m)
    axes = _sequence_axes(fig, 3, ("HM area", "SOM area", "language area"))
    trail = np.zeros(som.shape[1])
    lo, hi = _row_range(hm)
    llo, lhi = _row_range(lang)
    for t in range(len(acts)):
        a = int(acts[t])
        _imshow(axes[0, t], hm[t], shape, f"t={t + 1}\n{ACTION_NAMES[a]}", vmin=lo, vmax=hi)
        _circle(axes[0, t], centres[a], MOTOR_COLOURS[a], radius=max(1.5, shape[0] / 12))
        _imshow(axes[1, t], _som_image(som[t], sshape, trail), sshape)
        trail += som[t]
        _imshow(axes[2, t], _lang_image(lang[t]), (4, 20), vmin=min(llo, 0.0), vmax=lhi)
        ok = words[t] == "go"
        axes[2, t].set_xlabel(f"'{words[t]}'", color="k" if ok else "tab:red", fontsize=8)
    n_ok = int(np.sum(np.asarray(words) == "go"))
    return (
        f"Observing the teacher's 'go' for ten steps (no language input), {entry.label} model. "
        "Top: HM area from vision + motor, circle = receptive field of the teacher's active motor "
        "unit (colour per unit); middle: SOM winner (earlier winners faint); bottom: language "
        "area read through the winner's weights, word decoded below (red = wrong). Recognised "
        f"'go' at {n_ok}/10 steps. "
        f"Each row on one grey scale." + _hm_note(ctx, m)
    )


def draw_fig12(ctx, entry, fig):
    from mirrorbot_sim.frame import ACTION_NAMES
    from mirrorbot_teacher.behaviours import run_episode
    from .codes import language_code, vision_code_world
    m = entry.model
    shape, sshape = _grid(m), _som_grid(m)
    poses_t, acts_t = ctx.go_sequence()
    res = run_episode("go", tuple(poses_t[0]), _student_policy(m), cap=N_SEQ)
    n = res.steps
    vis = np.asarray(vision_code_world(res.poses[:n]), np.float32).reshape(-1, 96)
    lang = np.repeat(np.asarray(language_code("go"), np.float32)[None], n, axis=0)
    hm_v = m.hm_activation(vis)
    som = m.hidden_activation(vis, language=lang, area="som")
    hm_s = m.hidden_activation(vis, language=lang, area="hm")
    centres = _rf_centres(m)
    axes = _sequence_axes(fig, 3, ("HM from vision", "SOM area", "HM from SOM"))
    trail = np.zeros(som.shape[1])
    # both HM rows on one scale: the paper compares them
    lo, hi = _row_range(np.concatenate([hm_v, hm_s]))
    for t in range(N_SEQ):
        if t >= n:
            for r in range(3):
                axes[r, t].axis("off")
            continue
        a = int(res.actions[t])
        _imshow(
            axes[0, t], hm_v[t], shape,
            f"t={t + 1}\n{ACTION_NAMES[a]}\n(teacher: {ACTION_NAMES[int(acts_t[t])]})", vmin=lo,
            vmax=hi
        )
        _imshow(axes[1, t], _som_image(som[t], sshape, trail), sshape)
        trail += som[t]
        _imshow(axes[2, t], hm_s[t], shape, vmin=lo, vmax=hi)
        _circle(axes[2, t], centres[a], MOTOR_COLOURS[a], radius=max(1.5, shape[0] / 12))
    same = int(np.sum(res.actions[:n] == acts_t[:n]))
    return (
        f"Performing 'go' from the start of Fig. 11 (no motor input), {entry.label} model. Top: "
        "HM area from vision alone; middle: SOM winner for language 'go' + that HM pattern; "
        "bottom: the winner's HM pattern that drives the motor units, circle = field of the "
        f"performed action. The student's action equals the teacher's at {same}/{n} steps. Both "
        "HM rows on one grey scale."
        + _hm_note(ctx, m)
    )


def draw_fig13(ctx, entry, fig):
    from mirrorbot_teacher.behaviours import WORDS, run_episode
    from .codes import decode_word, language_code, vision_code_world
    from .models import M, V
    m = entry.model
    shape = _grid(m)
    d, Z, y, ep = ctx.test_stream()
    words = np.asarray(d["word"]).astype(str)
    axes = fig.subplots(2, 3, squeeze=False)
    notes = []
    for i, w in enumerate(WORDS):
        # a short phase: the first three episodes of the word in the test stream
        eps_w = [e for e in np.unique(ep[words == w])][:3]
        idx = np.nonzero(np.isin(ep, eps_w))[0]
        rec = m.recognise(Z[idx][:, V], Z[idx][:, M])
        pw, _ = decode_word(np.asarray(rec, float))
        good = idx[np.asarray(pw) == w]
        obs = (
            np.asarray(m.hidden_activation(vision=Z[good][:, V], motor=Z[good][:, M]), float).sum(
                0
            )
            if len(good)
            else np.zeros(shape[0] * shape[1])
        )
        perf = np.zeros_like(obs)
        steps = 0
        for e in eps_w:
            start = tuple(np.asarray(d["pose"])[np.nonzero(ep == e)[0][0]])
            res = run_episode(w, start, _student_policy(m))
            v = np.asarray(vision_code_world(res.poses[: max(res.steps, 1)]), np.float32).reshape(
                -1, 96
            )
            lang = np.repeat(np.asarray(language_code(w), np.float32)[None], len(v), axis=0)
            perf += np.asarray(m.hidden_activation(vision=v, language=lang), float).sum(0)
            steps += len(v)
        cos = float(obs @ perf / max(np.linalg.norm(obs) * np.linalg.norm(perf), 1e-12))
        _imshow(
            axes[0, i], obs, shape, f"'{w}' predicted correctly ({len(good)}/{len(idx)} steps)"
        )
        _imshow(
            axes[1, i], perf, shape, f"'{w}' performed ({steps} steps); cosine to above {cos:.2f}"
        )
        notes.append(f"'{w}' {cos:.2f}")
    axes[0, 0].set_ylabel("a) recognising\n(vision + motor)")
    axes[1, 0].set_ylabel("b) performing\n(vision + word)")
    return (
        f"Hidden activations of the {entry.label} model ({shape[0]} x {shape[1]}) summed over the "
        "steps of three episodes per word: a) while observing the teacher and recognising the "
        "word correctly, b) while performing the word from the same start states. Cosine "
        "similarity a-b: "
        + ", ".join(notes)
        + "."
    )


def _read_curve(path):
    """A training curve the trainer saved next to the weights (``<stem>.curve.json``), or None."""
    cpath = os.path.splitext(path)[0] + ".curve.json"
    if not os.path.exists(cpath):
        return None
    with open(cpath) as f:
        c = json.load(f)
    if "steps" not in c:
        raise ValueError(f"{cpath}: a curve file needs a 'steps' list, got keys {sorted(c)}")
    return c


def training_curve(entry, ctx):
    """Recognition and performance against training steps for a fresh copy of ``entry``'s model.

    The model is rebuilt with the same hyperparameters and seed and ``total_steps =
    ctx.curve_steps`` (default: the model's own ``total_steps``, at most :data:`CURVE_MAX_STEPS`;
    its rate schedule anneals as a full run would) and trained on the training command's own
    stream (data seed ``DATA_SEED_OFFSET + seed``) in
    ``ctx.curve_points`` stages, evaluated after each stage; stops early after
    ``ctx.curve_seconds``.

    Returns
    -------
    dict: ``steps`` (K,), ``recognition`` (K,) per-step accuracy (absent for 'hm-pick'),
    ``success`` {word: (K,)} network only (the strongest motor unit at every step),
    ``success_with_memory`` {word: (K,)} (only for a model with controller memories on),
    ``phase_boundary`` (hierarchical: steps where the SOM starts), ``source``,
    ``stopped_early``.
    """
    from .evaluate import memory_options_on
    from .models import WORDS

    m0 = entry.model
    model, demos, stream, n = _curve_model_and_stream(m0, ctx)
    total = n * len(stream)
    # checkpoints: for the hierarchical model only while the SOM learns (before, it is random)
    lo = n if m0.MODEL == "hierarchical" else 0
    marks = np.unique(np.linspace(lo, total, ctx.curve_points + 1)[1:].round().astype(int))
    words = ("pick",) if m0.MODEL == "hm-pick" else WORDS
    out = {
        "steps": [], "success": {w: [] for w in words}, "source": "trained here",
        "stopped_early": False, "n_stream": n, "performance_episodes": max(3, ctx.episodes // 4)
    }
    if m0.MODEL != "hm-pick":
        out["recognition"] = []
    if memory_options_on(model):
        out["success_with_memory"] = {w: [] for w in words}
    if m0.MODEL == "hierarchical":
        out["phase_boundary"] = n
    t0, done = time.time(), 0
    for mark in marks:
        done = _curve_train_to(model, demos, stream, done, mark)
        out["steps"].append(int(done))
        _curve_point(out, model, ctx, words)
        if time.time() - t0 > ctx.curve_seconds and mark != marks[-1]:
            out["stopped_early"] = True
            break
    return out


def _curve_model_and_stream(m0, ctx):
    """A fresh copy of ``m0`` for the curve, its demonstrations, its encoded stream, length."""
    from mirrorbot_teacher.sequencer import demonstrations
    from .models import encode_demos, make_model
    from .training import DATA_SEED_OFFSET

    n = int(ctx.curve_steps) if ctx.curve_steps else min(int(m0.total_steps), CURVE_MAX_STEPS)
    model = make_model(m0.MODEL, config=m0.config, seed=m0.seed, total_steps=n,
                       backend=m0.backend, **dict(m0.params))
    demos = demonstrations(n * (3 if m0.MODEL == "hm-pick" else 1),
                           seed=DATA_SEED_OFFSET + int(m0.seed))
    if m0.MODEL == "hm-pick":
        keep = np.asarray(demos["word"]).astype(str) == "pick"
        demos = {k: np.asarray(v)[keep][:n] for k, v in demos.items()}
    Z, changed = encode_demos(demos)
    # the hierarchical model learns its HM area on the stream, then its SOM on the same stream
    stream = [(Z, changed)] * (2 if m0.MODEL == "hierarchical" else 1)
    return model, demos, stream, len(Z)


def _curve_train_to(model, demos, stream, done, mark):
    """Train ``model`` on ``stream`` (passes of n steps) from step ``done`` to ``mark``."""
    from .online import StreamLearner

    n = len(stream[0][0])
    while done < mark:
        part = done // n
        a = done - part * n
        b = min(n, a + (mark - done))
        Zc, cc = stream[part]
        if model.MODEL == "hm-pick":
            # its own fit: motor changes counted within the 'pick' episodes, as in training
            model.fit({k: v[a:b] for k, v in demos.items()})
        else:
            # the online learner's path (HM first, then SOM for the hierarchical model);
            # HierarchicalStudent.fit itself always trains the SOM on the chunk it gets
            StreamLearner(model).add_encoded(Zc[a:b], cc[a:b]).flush()
        done += b - a
    return done


def _curve_point(out, model, ctx, words):
    """Append the model's recognition and success now to the curve ``out``."""
    from .evaluate import (evaluate_performance, evaluate_performance_network_only,
                           evaluate_recognition)

    d, Zs, y, ep = ctx.test_stream()
    eps = out["performance_episodes"]
    if "recognition" in out:
        out["recognition"].append(evaluate_recognition(model, Zs, y, ep)["step_accuracy"])
    net = evaluate_performance_network_only(model, d, Zs, eps, ctx.seed, words=words)
    for w in words:
        out["success"][w].append(net[w]["success_rate"])
    if "success_with_memory" in out:
        perf = evaluate_performance(model, d, Zs, eps, ctx.seed, words=words)
        for w in words:
            out["success_with_memory"][w].append(perf[w]["success_rate"])


def draw_fig14(ctx, entry, fig):
    c = _read_curve(entry.path)
    if c is None:
        c = training_curve(entry, ctx)
    ax = fig.add_subplot(1, 1, 1)
    steps = np.asarray(c["steps"])
    if "recognition" in c and len(c["recognition"]):
        ax.plot(steps, c["recognition"], "o-", color="k", label="recognition (per step)")
    for w, v in c.get("success", {}).items():
        ax.plot(
            steps[: len(v)], v, "s-", color=WORD_COLOURS.get(w, "0.5"),
            label=f"'{w}' success, network only"
        )
    for w, v in c.get("success_with_memory", {}).items():
        ax.plot(
            steps[: len(v)], v, "^:", color=WORD_COLOURS.get(w, "0.5"), alpha=0.6,
            label=f"'{w}' success, with controller memory"
        )
    if "phase_boundary" in c:
        ax.axvspan(0, c["phase_boundary"], color="0.92", zorder=0)
        ax.text(
            c["phase_boundary"] / 2, 1.02, "HM area learns\n(SOM untrained)", ha="center",
            fontsize=7
        )
    ax.set_ylim(-0.02, 1.1)
    ax.set_xlim(0, max(steps.max() if len(steps) else 1, 1))
    ax.set_xlabel("training steps")
    ax.set_ylabel("accuracy / success rate")
    ax.set_title(f"Training curve, {entry.label} model ({c.get('source', 'curve file')})")
    ax.legend(loc="best", frameon=True, framealpha=0.8)
    ax.grid(alpha=0.3)
    note = " (stopped early at the time budget)" if c.get("stopped_early") else ""
    last = ", ".join(f"{w} {v[-1]:.2f}" for w, v in c.get("success", {}).items() if v)
    mem = ", ".join(f"{w} {v[-1]:.2f}" for w, v in c.get("success_with_memory", {}).items() if v)
    last = f"{last} network only; {mem} with the controller memories" if mem else last
    rec = f"recognition {c['recognition'][-1]:.2f}; " if c.get("recognition") else ""
    if c.get("source") == "trained here":
        phases = " (HM area, then SOM on the same stream)" if "phase_boundary" in c else ""
        how = (
            "a fresh copy with the same hyperparameters trained for "
            f"{int(steps.max()) if len(steps) else 0} steps{phases}{note} (not the full run: the "
            "trainer saves no curve yet; a <weights>.curve.json beside the weights is used when "
            "present)"
        )
    else:
        how = f"read from {os.path.basename(os.path.splitext(entry.path)[0])}.curve.json"
    return (
        f"Recognition and performance of the {entry.label} model against training steps, {how}; "
        f"at the end: {rec}success {last} ({c.get('performance_episodes', '?')} episodes per "
        "word)."
    )


def draw_fig15(ctx, entry, fig):
    from .evaluate import evaluate_recognition
    from .models import WORDS
    d, Z, y, ep = ctx.test_stream()
    r = evaluate_recognition(entry.model, Z, y, ep)
    axes = fig.subplots(1, 2, squeeze=False)[0]
    for ax, key, what in (
        (axes[0], "confusion", "per step"), (axes[1], "episode_confusion", "per episode")
    ):
        c = np.asarray(r[key], float)
        rows = c / np.maximum(c.sum(axis=1, keepdims=True), 1)
        ax.imshow(rows, cmap="Blues", vmin=0, vmax=1)
        for i in range(3):
            for j in range(3):
                ax.text(
                    j, i, f"{int(c[i, j])}\n{100 * rows[i, j]:.0f}%", ha="center", va="center",
                    fontsize=7, color="white" if rows[i, j] > 0.6 else "k"
                )
        ax.set_xticks(range(3))
        ax.set_xticklabels(WORDS)
        ax.set_yticks(range(3))
        ax.set_yticklabels(WORDS)
        ax.set_xlabel("recognised word")
        ax.set_ylabel("word the teacher performed")
        acc = r["step_accuracy"] if key == "confusion" else r["episode_accuracy"]
        ax.set_title(f"{what}: accuracy {acc:.3f}")
    return (
        f"Recognition confusion of the {entry.label} model on a fresh test stream (seed "
        f"{ctx.seed}, {r['n_steps']} steps, {r['n_episodes']} episodes); rows = true word, "
        f"row-normalised. Step accuracy {r['step_accuracy']:.3f}, episode accuracy (mean language "
        f"activation over the episode) {r['episode_accuracy']:.3f}."
    )


PERFORMERS = ("single", "hierarchical")
HM = ("hierarchical", "hm-pick")
FIGURES = [
    Figure(
        "fig04_arena_trace",
        PERFORMERS,
        (5.5, 5.5),
        "Fig. 4: the arena and a trace of the learnt 'go'",
        "Paper: the robot after ten steps of the learnt 'go', turning away from the wall. Ours: "
        "the same "
        "picture from our student; the dashed teacher trace shows where the two differ.",
        per_model=False,
        draw=draw_fig04,
    ),
    Figure(
        "fig06_phoneme_codes",
        (),
        (8.0, 4.5),
        "Fig. 6: phoneme codes of the words",
        "Paper: CELEX features of 46 phonemes. Ours: 20 binary features derived from panphon "
        "(docs/codes.md), "
        "so the patterns differ in detail but have the same 4 x 20 layout, trailing slots empty.",
        per_model=False,
        draw=draw_fig06,
    ),
    Figure(
        "fig07_traces",
        PERFORMERS + ("hm-pick",),
        (13.5, 4.8),
        "Fig. 7: one start, three instructions",
        "Paper: from the top middle facing up, 'go' wanders round the arena, 'pick' reaches the "
        "table then alternates turns, 'lift' backs off and keeps turning. Ours: the same start "
        "and instructions; our "
        "episodes stop at the teacher's success criteria.",
        draw=draw_fig07,
    ),
    Figure(
        "fig08_wtd_language",
        PERFORMERS,
        (14.0, 2.8),
        "Fig. 8: weights of selected language units",
        "Paper: each word-specific unit draws on its own region of the hidden area, the shared "
        "unit on all "
        "three. Compare how compact and separate our three regions are.",
        draw=draw_fig08,
    ),
    Figure(
        "fig09_wtd_motor",
        PERFORMERS + ("hm-pick",),
        (14.0, 2.8),
        "Fig. 9: weights of the four motor units",
        "Paper: the motor units draw on scattered patches (language dominates the clustering). "
        "Ours: compare "
        "the patchiness with Fig. 8.",
        draw=draw_fig09,
    ),
    Figure(
        "fig10a_hm_innervation",
        HM,
        (10.0, 4.8),
        "Fig. 10a: motor and vision innervation of the HM area",
        "Paper: motor patches avoid the regions of dense vision innervation. The correlation in "
        "the caption "
        "measures that for our weights.",
        draw=draw_fig10a,
    ),
    Figure(
        "fig10b_som_receptive_fields",
        ("hierarchical",),
        (15.0, 3.8),
        "Fig. 10b: HM receptive fields of neighbouring SOM units active during 'go'",
        "Paper: the left units bind the 'turn left' motor field with vision, the right one "
        "'forward'. Ours: "
        "the contours show which motor field each unit's RF covers.",
        draw=draw_fig10b,
    ),
    Figure(
        "fig11_observe_go",
        ("hierarchical",),
        (15.0, 5.2),
        "Fig. 11: activations while observing 'go'",
        "Paper: HM/SOM patterns over ten steps of observed 'go', language correct except the last "
        "step. "
        "Ours: the same rows; the caption counts the correct steps.",
        draw=draw_fig11,
    ),
    Figure(
        "fig12_perform_go",
        ("hierarchical",),
        (15.0, 5.6),
        "Fig. 12: activations while performing 'go'",
        "Paper: HM from vision alone differs from the SOM-completed HM pattern at the motor RF; "
        "learner and "
        "teacher agree for 4 steps. Ours: same rows, the caption gives our agreement.",
        draw=draw_fig12,
    ),
    Figure(
        "fig13_mirror_summed",
        ("single",),
        (14.0, 4.6),
        "Fig. 13: hidden activations summed while recognising and while performing",
        "Paper: similar regional patterns when observing and performing (mirror-neuron property). "
        "Ours: the "
        "cosine per word quantifies the similarity.",
        draw=draw_fig13,
    ),
    Figure(
        "fig14_training_curve", PERFORMERS + ("hm-pick",), (7.0, 4.5),
        "Beyond the paper: recognition and performance against training steps",
        "Not in the paper (it reports no learning curves).", draw=draw_fig14
    ),
    Figure(
        "fig15_confusion",
        PERFORMERS,
        (9.0, 4.0),
        "Beyond the paper: recognition confusion matrix",
        "Not in the paper (it reports recognition qualitatively); Fig. 11's remark on 'go' vs "
        "'pick' "
        "ambiguity shows up here as off-diagonal mass.",
        draw=draw_fig15,
    ),
]


# --------------------------------------------------------------------------- rendering
def plan(entries, ctx=None):
    """The (figure, model entry or None, file name) tasks and the skips for the given models."""
    tasks, skips = [], []
    kinds = [e.kind for e in entries]
    for f in FIGURES:
        if f.stem == "fig14_training_curve" and ctx is not None and not ctx.curves:
            skips.append(
                Rendered(name=f.stem, title=f.title, compare=f.compare, skipped="--no-curves")
            )
            continue
        if not f.needs:
            tasks.append((f, None, f.stem))
            continue
        users = [e for e in entries if e.kind in f.needs]
        if not users:
            if f.stem == "fig04_arena_trace":
                tasks.append((f, None, f.stem))      # drawn with the teacher instead
                continue
            skips.append(Rendered(name=f.stem, title=f.title, compare=f.compare,
                                  skipped=f"needs a {' or '.join(f.needs)} model; given: "
                                          f"{', '.join(kinds) or 'none'}"))
            continue
        if not f.per_model:
            users = users[:1]
        for e in users:
            tasks.append((f, e, f.stem if not f.per_model else f"{f.stem}_{e.label}"))
    return tasks, skips


def render_figures(entries, out_dir, ctx=None, progress=True):
    """Render every figure the given models allow into ``out_dir``; write ``index.html``.

    Parameters
    ----------
    entries : list of ModelEntry
    out_dir : str
    ctx : Context, optional
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    list of Rendered (written and skipped figures)
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ctx = ctx or Context()
    os.makedirs(out_dir, exist_ok=True)
    tasks, skips = plan(entries, ctx)
    done = []
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(
                total=len(tasks), unit="fig", file=sys.stderr, desc="figures", dynamic_ncols=True
            )
        except ImportError:
            bar = None
    for f, e, name in tasks:
        if bar:
            bar.set_postfix_str(name)
        t0 = time.time()
        with plt.rc_context(STYLE):
            fig = plt.figure(figsize=f.size, dpi=DPI)
            try:
                caption = f.draw(ctx, e, fig)
                if f.stem not in ("fig14_training_curve", "fig04_arena_trace"):
                    fig.suptitle(f.title + (f" - {e.label} model" if e is not None else ""))
                (
                    fig.subplots_adjust(
                        left=0.08, right=0.97, bottom=0.14, top=0.84, wspace=0.35, hspace=0.45
                    )
                    if f.stem not in ("fig04_arena_trace", "fig14_training_curve")
                    else fig.subplots_adjust(left=0.13, right=0.96, bottom=0.11, top=0.92)
                )
                path = os.path.join(out_dir, name + ".png")
                fig.savefig(path, dpi=DPI)
                done.append(
                    Rendered(
                        name=name, title=f.title, path=path, caption=caption, compare=f.compare,
                        size_px=(int(round(f.size[0] * DPI)), int(round(f.size[1] * DPI))),
                        seconds=round(time.time() - t0, 2)
                    )
                )
            except (ValueError, RuntimeError) as exc:
                skips.append(Rendered(name=name, title=f.title, compare=f.compare,
                                      skipped=f"failed: {type(exc).__name__}: {exc}"))
            finally:
                plt.close(fig)
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    write_index(out_dir, done, skips, entries, ctx)
    return done + skips


def write_index(out_dir, done, skips, entries, ctx):
    """index.html: every PNG with its caption and the comparison with the paper."""
    esc = html.escape
    rows = [
        f"<section><h2>{esc(r.title)}</h2><p><code>{esc(os.path.basename(r.path))}</code></p><img "
        f"src=\"{esc(os.path.basename(r.path))}\" alt=\"{esc(r.name)}\" "
        f"style=\"max-width:100%\"><p>{esc(r.caption)}</p><p><b>Compared with the paper:</b> "
        f"{esc(r.compare)}</p></section>"
        for r in done
    ]
    skipped = "".join(f"<li><code>{esc(r.name)}</code>: {esc(r.skipped)}</li>" for r in skips)
    models = "".join(
        f"<li>{esc(e.label)}: <code>{esc(e.path)}</code> ({esc(e.model.config)} config, "
        f"{int(e.model.n_steps_seen_)} steps trained)</li>"
        for e in entries
    )
    text = ("<!doctype html><html><head><meta charset=\"utf-8\"><title>MirrorBot figures</title>"
            "<style>body{font-family:sans-serif;max-width:1400px;margin:auto;padding:1em}"
            "section{border-top:1px solid #ccc;margin-top:1.5em}</style></head><body>"
            "<h1>MirrorBot: the paper's figures from our runs</h1>"
            f"<p>Models:</p><ul>{models or '<li>none</li>'}</ul><p>Test stream seed {ctx.seed}, "
            f"{ctx.episodes} episodes per word.</p>"
            + "".join(rows)
            + (f"<h2>Skipped</h2><ul>{skipped}</ul>" if skipped else "")
            + "</body></html>\n")
    tmp = os.path.join(out_dir, ".index.html.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, os.path.join(out_dir, "index.html"))


def annotate_png(path, lines, out):
    """A copy of the PNG ``path`` with ``lines`` of text in a band below it, written to ``out``.

    Used by ``mirrorbot analyse --annotate`` to show each measured number beside its figure;
    the original PNG is left as it is. Returns ``out``.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    img = plt.imread(path)
    h, w = img.shape[:2]
    band = 16 * len(lines) + 10
    with plt.rc_context(STYLE):
        fig = plt.figure(figsize=(w / DPI, (h + band) / DPI), dpi=DPI)
        ax = fig.add_axes((0, band / (h + band), 1, h / (h + band)))
        ax.imshow(img)
        ax.axis("off")
        fig.text(0.01, (band - 5) / (h + band), "\n".join(lines), fontsize=8, va="top", ha="left",
                 family="monospace", linespacing=1.4)
        fig.savefig(out, dpi=DPI)
        plt.close(fig)
    return out


def load_entries(paths, models=None):
    """Load the weight files; check each against ``--model`` when given.

    Raises
    ------
    ValueError
        For a --model list of the wrong length or a file of another model than named.
    """
    from .models import MODELS, load_model
    models = list(models or [])
    if models and len(models) not in (1, len(paths)):
        raise ValueError(f"give one --model for all weight files or one per --weights "
                         f"({len(paths)} files), got {len(models)}")
    for m in models:
        if m not in MODELS:
            raise ValueError(f"unknown --model {m!r}: expected one of {sorted(MODELS)}")
    entries, seen = [], {}
    for i, p in enumerate(paths):
        model = load_model(p)
        want = models[0] if len(models) == 1 else (models[i] if models else None)
        if want is not None and model.MODEL != want:
            raise ValueError(f"{p} holds a {model.MODEL!r} model, but --model says {want!r}")
        seen[model.MODEL] = seen.get(model.MODEL, 0) + 1
        label = model.MODEL if seen[model.MODEL] == 1 else f"{model.MODEL}-{seen[model.MODEL]}"
        entries.append(ModelEntry(model=model, path=os.fspath(p), label=label))
    return entries


def main(argv=None):
    ap = argparse.ArgumentParser(prog="mirrorbot figures", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--weights", action="append", required=True,
        help="a .npz from 'mirrorbot train' (repeat for a single-layer and a hierarchical model)"
    )
    ap.add_argument("--model", action="append", choices=("single", "hierarchical", "hm-pick"),
                    help="expected model of each --weights file (checked against the file)")
    ap.add_argument("--words", nargs="+", default=[], help="more words for Fig. 6")
    ap.add_argument(
        "--seed", type=seed_arg, default=1,
        help="seed of the test stream and start states (default 1)"
    )
    ap.add_argument(
        "--start",
        nargs=3,
        type=float,
        metavar=("X", "Y", "THETA"),
        help=f"world start pose of Fig. 7 (m, m, rad; default {FIG7_START[0]} {FIG7_START[1]} "
        f"{FIG7_START[2]:.3f})",
    )
    ap.add_argument("--episodes", type=int, default=20, help="test episodes per word (default 20)")
    ap.add_argument("--curve-steps", type=int, default=None,
                    help=f"training steps of the training-curve run (default: the model's own, "
                         f"at most {CURVE_MAX_STEPS})")
    ap.add_argument(
        "--curve-points", type=int, default=5, help="checkpoints on the training curve (default 5)"
    )
    ap.add_argument(
        "--curve-seconds", type=float, default=180.0,
        help="time budget of each training curve; stops adding checkpoints after it (default 180)"
    )
    ap.add_argument("--no-curves", action="store_true", help="skip the training curves")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--out", required=True, help="output folder (created)")
    args = ap.parse_args(argv)
    for name in ("episodes", "curve_steps", "curve_points"):
        if getattr(args, name) is not None and getattr(args, name) <= 0:
            ap.error(f"--{name.replace('_', '-')} must be positive, got {getattr(args, name)}")
    try:                                # before rendering, which it would lose
        check_output(args.out, directory=True)
    except ValueError as exc:
        ap.error(str(exc))
    start = FIG7_START
    if args.start is not None:
        from mirrorbot_sim.arena import validate_pose
        try:
            start = validate_pose(args.start, "--start")
        except ValueError as exc:
            ap.error(str(exc))
    t0 = time.time()
    try:
        entries = load_entries(args.weights, args.model)
    except (ValueError, FileNotFoundError) as exc:
        print(f"mirrorbot figures: {exc}", file=sys.stderr)
        return 2
    ctx = Context(seed=args.seed, words=tuple(args.words), start=start, episodes=args.episodes,
                  curve_steps=args.curve_steps, curve_points=args.curve_points,
                  curve_seconds=args.curve_seconds, curves=not args.no_curves)
    results = render_figures(entries, args.out, ctx, progress=not args.no_progress)
    written = [r for r in results if r.path]
    skipped = [r for r in results if r.skipped]
    for r in skipped:
        print(f"mirrorbot figures: skipped {r.name}: {r.skipped}", file=sys.stderr)
    print(f"figures: wrote {len(written)} PNGs ({len(skipped)} skipped) from "
          f"{', '.join(e.label for e in entries)} to {args.out} in {time.time() - t0:.1f} s; "
          f"open {os.path.join(args.out, 'index.html')}")
    return 0 if written else 1
