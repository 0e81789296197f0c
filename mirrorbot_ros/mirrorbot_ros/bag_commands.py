# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot bag-info DIR``, ``bag-repair DIR`` and ``train`` (which may read ``--bag DIR``).

No rclpy: bags are read with rosbags/mcap.  ``train`` is the core trainer
(:mod:`mirrorbot_student.train_command`) given this side's bag reader.
"""
from __future__ import annotations

import argparse
import sys

MULTI_COMMAND = True


def _info(argv):
    from mirrorbot_ros import bagio

    ap = argparse.ArgumentParser(prog="mirrorbot bag-info",
                                 description="Show a bag's topics, types, counts, duration, "
                                             "size, storage and compression (as ros2 bag info).")
    ap.add_argument("bag", help="rosbag2 directory (metadata.yaml + .mcap)")
    args = ap.parse_args(argv)
    try:
        info = bagio.bag_info(args.bag)
    except bagio.BagError as exc:
        print(f"mirrorbot bag-info: {exc}", file=sys.stderr)
        return 1
    print(bagio.format_info(info))
    return 0


def _repair(argv):
    from mirrorbot_ros import bagio

    ap = argparse.ArgumentParser(
        prog="mirrorbot bag-repair",
        description="Rewrite a bag cut short by a crash (e.g. OUT.partial left by a killed "
                    "'mirrorbot record --out OUT') as a complete bag: every complete MCAP "
                    "chunk is kept, index and metadata.yaml are regenerated.")
    ap.add_argument("bag", help="damaged bag directory (OUT.partial, or OUT to find OUT.partial)")
    ap.add_argument("--out", default=None,
                    help="where to write (default: DIR without .partial, else DIR in place)")
    ap.add_argument("--force", action="store_true", help="replace an existing --out")
    args = ap.parse_args(argv)
    try:
        out, n, truncated = bagio.repair(args.bag, out=args.out, force=args.force)
    except bagio.BagError as exc:
        print(f"mirrorbot bag-repair: {exc}", file=sys.stderr)
        return 1
    state = "was cut short" if truncated else "was complete"
    print(f"repaired {args.bag} ({state}): saved {n} messages to {out}")
    return 0


def _train(argv):
    from mirrorbot_ros import bagio
    from mirrorbot_student import train_command

    return train_command.main(argv, load_bag=bagio.load_demonstrations)


def main(argv, command="bag-info"):
    if command == "train":
        return _train(argv)
    if command == "bag-info":
        return _info(argv)
    if command == "bag-repair":
        return _repair(argv)
    raise ValueError(f"bag_commands serves 'train', 'bag-info' and 'bag-repair', not {command!r}")


if __name__ == "__main__":
    sys.exit(main(sys.argv[2:], command=sys.argv[1]))
