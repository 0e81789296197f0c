# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""A classroom: sim, teacher and language, and N students, each in a namespace of its own.

    ros2 launch mirrorbot_bringup classroom.launch.py students:=3 mode:=train out_dir:=/tmp/c

Student i (1..N) runs as ``/s<i>/student`` (``PushRosNamespace``) with seed ``seed + i`` and,
given ``out_dir``, saves ``out_dir/s<i>.npz``; its robot is ``/s<i>`` (the sim's ``robots``:
``[teacher, s1, ..., sN]``), and all of them watch the one teacher on ``/teacher/...``.
Command one: ``mirrorbot say pick --ns /s2``.
"""
from launch import LaunchDescription
from launch.actions import OpaqueFunction

from mirrorbot_bringup.launching import CLASSROOM_ARGUMENTS, classroom_nodes, declare


def generate_launch_description():
    """The arguments of the classroom, then its nodes built from them at launch time."""
    return LaunchDescription(declare(CLASSROOM_ARGUMENTS)
                             + [OpaqueFunction(function=classroom_nodes)])
