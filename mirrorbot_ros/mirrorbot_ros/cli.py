# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The ``mirrorbot`` command: one entry point, one lazily imported module per sub-command.

Each sub-command lives in its own module exposing ``main(argv) -> int``; only
the module of the command being run is imported, so node start-up stays lean
(no NumPy-heavy or ROS import for a command that does not need it).
"""
from __future__ import annotations

import importlib
import os
import sys

#: sub-command -> (module, one-line help)
COMMANDS = {
    # ROS 2 nodes (each its own process)
    "sim": ("mirrorbot_ros.sim_node", "start the arena simulator node"),
    "teacher": ("mirrorbot_ros.teacher_node", "start the teacher node"),
    "language": ("mirrorbot_ros.language_node", "start the language (instructor) node"),
    "student": ("mirrorbot_ros.student_node", "start the student node"),
    "say": ("mirrorbot_ros.say", "publish an instruction word to the student"),
    # bags
    "record": ("mirrorbot_ros.record_node", "record topics to an MCAP rosbag2 directory"),
    "play": ("mirrorbot_ros.play_node", "play an MCAP rosbag2 directory"),
    "bag-info": ("mirrorbot_ros.bag_commands", "show a bag's topics, types, counts and duration"),
    "bag-repair": ("mirrorbot_ros.bag_commands", "rewrite a bag cut short by a crash"),
    "bag-convert": ("mirrorbot_ros.bag_convert",
                    "merge, filter, cut or split bags (as ros2 bag convert)"),
    # core
    "teacher-eval": ("mirrorbot_teacher.teacher_eval", "evaluate the teacher's behaviours"),
    "train-pick": (
        "mirrorbot_teacher.rl", "train the reinforcement-learned 'pick' docking policy"
    ),
    "code": ("mirrorbot_student.code_command", "print the vision or language code"),
    "train": ("mirrorbot_ros.bag_commands", "train a student model (from the loop or a bag)"),
    "evaluate": ("mirrorbot_student.evaluate", "evaluate a trained student"),
    "analyse": ("mirrorbot_student.analysis",
                "the paper's phenomena as numbers, with shuffled baselines"),
    "experiment": ("mirrorbot_student.experiments", "run an experiment grid (synonyms) on Dask"),
    "figures": (
        "mirrorbot_student.figures", "regenerate the paper's figures from trained weights"
    ),
}


def usage():
    lines = ["usage: mirrorbot COMMAND [ARGS ...]", "", "commands:"]
    lines += [f"  {name:<13} {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "'mirrorbot COMMAND --help' shows a command's options."]
    return "\n".join(lines)


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"mirrorbot: unknown command {name!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    try:
        # Modules serving several commands take the command name as well.
        if getattr(module, "MULTI_COMMAND", False):
            return module.main(rest, command=name) or 0
        return module.main(rest) or 0
    except BrokenPipeError:
        # The reader went away (e.g. `mirrorbot code ... | head`): stop quietly, as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:
        # The machine, not the code (a full disk, a file gone, no permission): one line.
        where = f": {exc.filename}" if exc.filename else ""
        print(f"mirrorbot {name}: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
