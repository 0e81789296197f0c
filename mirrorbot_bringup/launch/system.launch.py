# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The whole MirrorBot system: sim, teacher, language and student, each node its own process.

    ros2 launch mirrorbot_bringup system.launch.py mode:=train lockstep:=true out:=/tmp/s.npz

What ``scripts/run_system.sh`` does, as a launch file: the same options as launch arguments
(``ros2 launch mirrorbot_bringup system.launch.py --show-args`` lists them), the params files
of ``share/mirrorbot_bringup/config``, ``respawn:=true`` restarts a node that exits.
"""
from launch import LaunchDescription
from launch.actions import OpaqueFunction

from mirrorbot_bringup.launching import declare, system_nodes, SYSTEM_ARGUMENTS


def generate_launch_description():
    """The arguments of the system, then its nodes built from them at launch time."""
    return LaunchDescription(declare(SYSTEM_ARGUMENTS) + [OpaqueFunction(function=system_nodes)])
