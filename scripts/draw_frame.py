#!/usr/bin/env python3
"""Draw docs/frame.png: the arena, the world frame and the student's perceptual frame.

Left: the 2 m x 2 m arena seen from above with the world frame ``arena`` (origin
at the centre, X right, Y up, theta CCW from +X), the front wall with the table,
and one robot with its perceptual coordinates x (distance from the front wall),
y (lateral offset from the table, + right) and phi (heading relative to facing
the front wall, + = turned left).  Right: that pose's 96-unit vision code
(x 36 | y 36 | phi 24 Gaussian units).  Uses only the definitions in
``mirrorbot_sim.frame`` and ``mirrorbot_student.codes``.

Usage: ``python scripts/draw_frame.py [--out docs/frame.png]``
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Arc, Circle, FancyArrowPatch, Rectangle  # noqa: E402

from mirrorbot_sim import frame  # noqa: E402
from mirrorbot_student import codes  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
#: the example robot, perceptual frame
EXAMPLE = (1.5, 0.5, 40.0)


def arrow(ax, p, q, color, text=None, text_at=None, style="<|-|>", lw=1.6, **kw):
    ax.add_patch(
        FancyArrowPatch(p, q, arrowstyle=style, mutation_scale=12, color=color, lw=lw, **kw)
    )
    if text:
        ax.text(
            *(text_at or ((p[0] + q[0]) / 2, (p[1] + q[1]) / 2)), text, color=color, fontsize=11,
            ha="center", va="center", bbox=dict(fc="white", ec="none", alpha=0.85, pad=1)
        )


def draw(out):
    x, y, phi = EXAMPLE
    X, Y, theta = (float(v) for v in frame.perceived_to_world(x, y, phi))
    H = frame.HALF
    fig = plt.figure(figsize=(13, 6.2))
    ax = fig.add_axes([0.02, 0.06, 0.50, 0.88])
    ax.set_aspect("equal")
    ax.set_xlim(-H - 0.35, H + 0.35)
    ax.set_ylim(-H - 0.3, H + 0.35)
    ax.axis("off")

    # walls, the robot-centre limit, the table
    ax.add_patch(Rectangle((-H, -H), 2 * H, 2 * H, fill=False, lw=3, ec="0.2"))
    ax.add_patch(
        Rectangle(
            (-frame.LIMIT, -frame.LIMIT), 2 * frame.LIMIT, 2 * frame.LIMIT, fill=False, lw=0.8,
            ls=":", ec="0.5"
        )
    )
    ax.text(-frame.LIMIT + 0.02, -frame.LIMIT + 0.03, "robot centre stays 0.1 m from the walls",
            fontsize=8, color="0.4")
    ax.add_patch(Rectangle((-frame.TABLE_HALF_WIDTH, H - 0.06), 2 * frame.TABLE_HALF_WIDTH, 0.06,
                           fc="saddlebrown", ec="black"))
    ax.text(
        0, H + 0.07, "table (target)", ha="center", va="bottom", fontsize=10, color="saddlebrown"
    )
    ax.text(0, H + 0.22, "FRONT WALL", ha="center", va="bottom", fontsize=11, weight="bold")
    ax.plot([0, 0], [-H, H], color="0.6", ls="--", lw=0.8)
    ax.text(0.02, -H + 0.04, "y = 0", fontsize=8, color="0.4")

    # world frame at the centre
    arrow(ax, (0, 0), (0.35, 0), "black", style="-|>")
    arrow(ax, (0, 0), (0, 0.35), "black", style="-|>")
    ax.text(0.38, -0.02, "X", fontsize=11, va="center")
    ax.text(0.0, 0.40, "Y", fontsize=11, ha="center")
    ax.plot(0, 0, "ko", ms=4)
    ax.text(
        -0.05, -0.08, "world frame 'arena'\norigin at the centre\ntheta CCW from +X", fontsize=8,
        ha="right", va="top"
    )

    # the robot and its heading
    ax.add_patch(Circle((X, Y), frame.ROBOT_RADIUS, fc="#9ecae1", ec="#08519c", lw=1.5))
    hx, hy = math.cos(theta), math.sin(theta)
    arrow(ax, (X, Y), (X + 0.42 * hx, Y + 0.42 * hy), "#08519c", style="-|>", lw=2)
    # x: distance to the front wall
    arrow(ax, (X + 0.16, Y), (X + 0.16, H), "tab:red", text="x", text_at=(X + 0.24, (Y + H) / 2))
    # y: lateral offset from the table's centre line
    arrow(ax, (0, Y - 0.17), (X, Y - 0.17), "tab:green", text="y > 0", text_at=(X / 2, Y - 0.25))
    # phi: from 'facing the wall' (up) to the heading, CCW positive
    ax.plot([X, X], [Y, Y + 0.45], color="tab:purple", ls="--", lw=1)
    ax.add_patch(Arc((X, Y), 0.6, 0.6, theta1=90, theta2=90 + phi, color="tab:purple", lw=1.6))
    a = math.radians(90 + phi / 2)
    ax.text(X + 0.38 * math.cos(a), Y + 0.38 * math.sin(a), "phi", color="tab:purple", fontsize=11,
            ha="center", va="center")
    ax.text(
        -frame.LIMIT + 0.05,
        frame.LIMIT - 0.12,
        f"example: x = {x} m, y = {y} m, phi = {phi:g} deg\n(world X = {X:.2f}, Y = {Y:.2f}, "
        f"theta = {math.degrees(theta):.0f} deg)",
        fontsize=9,
        ha="left",
        va="top",
        color="#08519c",
    )
    ax.text(-H, -H - 0.1,
            "perceptual frame (what the student sees, paper 5.2):\n"
            "x = distance from the front wall [m];  y = offset from the table [m], + right;\n"
            "phi = heading relative to facing the front wall [deg, -180..180), + = turned left",
            fontsize=9, va="top")
    ax.set_title("Arena (2 m x 2 m, top view) and the perceptual frame", fontsize=12)

    # the vision code of the example
    v = codes.vision_code(x, y, phi)
    parts = [
        ("x: 36 units, 0.1 m (wall) .. 1.9 m", codes.VISION_X, frame.X_CENTRES, "tab:red", "m"),
        (
            "y: 36 units, -0.9 .. 0.9 m (centre between units 17/18)", codes.VISION_Y,
            frame.Y_CENTRES, "tab:green", "m"
        ),
        (
            "phi: 24 units, -180 .. 165 deg (unit 12 = 0 deg), circular", codes.VISION_PHI,
            frame.PHI_CENTRES, "tab:purple", "deg"
        ),
    ]
    for k, (title, sl, centres, color, unit) in enumerate(parts):  # noqa: B007
        bx = fig.add_axes([0.58, 0.70 - k * 0.31, 0.40, 0.2])
        vals = v[sl]
        bx.bar(range(len(vals)), vals, color=color)
        bx.set_ylim(0, 1.05)
        bx.set_xlim(-0.7, len(vals) - 0.3)
        bx.set_title(title, fontsize=10, loc="left")
        bx.set_ylabel("activation")
        ticks = list(range(0, len(vals), 6)) + [len(vals) - 1]
        bx.set_xticks(ticks)
        bx.set_xticklabels([f"{i}\n{centres[i]:.3g}" for i in ticks], fontsize=7)
    fig.text(
        0.58,
        0.955,
        f"vision code of the example (96 units, Gaussian width {codes.VISION_SIGMA:g} unit "
        "spacing)",
        fontsize=11,
    )
    fig.text(0.58, 0.015, "unit index / centre", fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(
        description="Draw the arena and the perceptual frame (docs/frame.png)."
    )
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "frame.png")
    args = ap.parse_args(argv)
    print(f"wrote {draw(args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
