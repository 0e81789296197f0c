# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""What the MirrorBot launch files share: their arguments and the node actions they start.

The arguments mirror ``scripts/run_system.sh`` (``--mode`` is ``mode:=``, ``--no-teacher`` is
``teacher:=false``, ...). The nodes are built at launch time, in an ``OpaqueFunction``, from
the arguments' text: values are typed here (``lockstep:=true`` is a bool, ``seed:=3`` an int),
and a parameter whose argument is empty (``weights``, ``out``, ``student_start``) is not set at
all, so the node keeps its default, as run_system.sh does.

Params files come from this package's share folder (``config/<node>.yaml``, installed by
``colcon build``); their sections are keyed ``/**/<node>``, so they apply in any namespace (a
classroom's ``/s1/student`` too).  Every node creates its own names relative to its
namespace, so the classroom only pushes a namespace per student and tells the sim its robots.
"""
import os

import yaml

#: The package whose console scripts are the nodes.
NODES_PACKAGE = 'mirrorbot_ros'
#: This package: where the params files are installed.
PACKAGE = 'mirrorbot_bringup'

#: The arguments of system.launch.py (and system.launch.xml): name -> (default, description).
SYSTEM_ARGUMENTS = {
    'mode': ('recognise', 'student mode: train | recognise | perform | auto (run_system.sh '
                          '--mode; switchable at run time)'),
    'model': ('single', 'model of a new student: single | hierarchical (--model)'),
    'config': ('paper', 'hyperparameters of a new student: paper | best (--config)'),
    'weights': ('', "student weights (.npz) to load; '' = a new model (--weights)"),
    'out': ('', "where the student saves its weights; '' = never (--out)"),
    'total_steps': ('0', "training length of a new student (--total-steps; 0 = its config's)"),
    'seed': ('0', "seed of the sim, the teacher's perturbations, the language node and the "
                  'student (--seed)'),
    'lockstep': ('false', 'true: the sim steps as soon as the commanded robots answered '
                          '(--lockstep)'),
    'max_real_time_factor': ('0.0', 'lock-step: at most this many sim seconds per wall second '
                                    "(the sim's max_real_time_factor; 0 = as fast as the "
                                    'robots answer; --max-real-time-factor)'),
    'student_start': ('', "the student robot's start pose '[x, y, phi]' (m, m, deg); "
                          "'' = random (--student-start)"),
    'teacher': ('true', 'start the teacher and language nodes (false = --no-teacher)'),
    'student': ('true', 'start the student node (false = --no-student)'),
    'respawn': ('false', 'restart a node that exits (launch respawn=True)'),
    'respawn_delay': ('2.0', 'seconds before a node is restarted (with respawn:=true)'),
    'log_level': ('info', 'ROS log level of every node: debug | info | warn | error'),
    'recovery': ('0.0', "the teacher's recovery demonstrations: per-step probability of an "
                        "injected random action (its recovery parameter; best trains offline "
                        "with 0.1 single, 0.2 hierarchical; --recovery)"),
    'recovery_run': ('1.0', "mean length of an injected run (the teacher's recovery_run; "
                            "best: 3.0; --recovery-run)"),
}

#: The arguments of classroom.launch.py: the system's, with N students instead of one.
CLASSROOM_ARGUMENTS = dict(SYSTEM_ARGUMENTS)
del CLASSROOM_ARGUMENTS['out'], CLASSROOM_ARGUMENTS['student']
CLASSROOM_ARGUMENTS.update({
    'students': ('2', 'number of students; student i runs in namespace <prefix>i'),
    'prefix': ('s', 'namespace prefix of the students: s1, s2, ...'),
    'seed': ('0', "seed of the sim, the teacher's perturbations and the language node; "
                  'student i gets seed + i'),
    'out_dir': ('', "folder where student i saves <prefix>i.npz; '' = never"),
})

#: Params file of each node (config/<file> in the share folder).
PARAMS_FILES = {
    'sim': 'sim.yaml',
    'teacher': 'teacher.yaml',
    'language': 'language.yaml',
    'student': 'student.yaml',
}


def truth(text):
    """The bool a launch argument's text means (true/false, 1/0, yes/no, on/off)."""
    t = str(text).strip().lower()
    if t in ('true', '1', 'yes', 'on'):
        return True
    if t in ('false', '0', 'no', 'off', ''):
        return False
    raise ValueError(f'not a boolean: {text!r} (expected true or false)')


def integer(name, text):
    """The int a launch argument's text means; ``ValueError`` naming the argument if none."""
    try:
        return int(str(text).strip())
    except ValueError:
        raise ValueError(f'launch argument {name}: not an integer: {text!r}') from None


def number(name, text):
    """The float a launch argument's text means; ``ValueError`` naming the argument if none."""
    try:
        return float(str(text).strip())
    except ValueError:
        raise ValueError(f'launch argument {name}: not a number: {text!r}') from None


def pose(text):
    """``[x, y, phi]`` from the text of ``student_start``."""
    value = yaml.safe_load(text)
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(v, (int, float)) for v in value)):
        raise ValueError(f'student_start: expected [x, y, phi], got {text!r}')
    return [float(v) for v in value]


def declare(arguments):
    """``DeclareLaunchArgument`` actions of an argument table (each with its description)."""
    from launch.actions import DeclareLaunchArgument

    return [DeclareLaunchArgument(name, default_value=default, description=description)
            for name, (default, description) in arguments.items()]


def share_dir():
    """The installed share folder of this package."""
    from ament_index_python.packages import get_package_share_directory

    return get_package_share_directory(PACKAGE)


def params_file(node):
    """Path of ``node``'s params file in the share folder; ``FileNotFoundError`` if missing."""
    path = os.path.join(share_dir(), 'config', PARAMS_FILES[node])
    if not os.path.isfile(path):
        raise FileNotFoundError(f'params file of the {node} node not installed: {path}')
    return path


def node(executable, values, params, namespace=None):
    """A ``launch_ros`` Node running ``mirrorbot_ros``'s ``executable``, named after it.

    ``params`` is the list given as ``parameters=`` (params files and dicts); respawn and the
    log level come from the launch arguments in ``values``.
    """
    from launch_ros.actions import Node

    respawn = truth(values['respawn'])
    return Node(package=NODES_PACKAGE, executable=executable, name=executable,
                namespace=namespace, parameters=params, output='screen',
                respawn=respawn, respawn_delay=float(values['respawn_delay']),
                ros_arguments=['--log-level', values['log_level']])


def sim_node(values, students=None):
    """The sim node: sim.yaml, then the arguments' lock-step, cap, seed and start pose.

    (``lockstep``, ``max_real_time_factor``, ``seed``, ``student_start``.) ``students``: the
    students' namespaces (a classroom); their robots join the teacher's (``robots``), each
    starting at ``student_start`` if given.
    """
    over = {'lockstep': truth(values['lockstep']),
            'max_real_time_factor': number('max_real_time_factor',
                                           values['max_real_time_factor']),
            'seed': integer('seed', values['seed'])}
    names = ['student'] if students is None else list(students)
    if students is not None:
        over['robots'] = ['teacher'] + names
    if values['student_start'].strip():
        for name in names:
            over[f'{name}_start'] = pose(values['student_start'])
    return node('sim', values, [params_file('sim'), over])


def teacher_nodes(values):
    """The teacher (its recovery perturbations and their seed) and the language node."""
    teacher = {'recovery': number('recovery', values['recovery']),
               'recovery_run': number('recovery_run', values['recovery_run']),
               'seed': integer('seed', values['seed'])}
    return [node('teacher', values, [params_file('teacher'), teacher]),
            node('language', values,
                 [params_file('language'), {'seed': integer('seed', values['seed'])}])]


def student_parameters(values, seed, out):
    """The student's parameters from the arguments; empty ``weights``/``out`` are not set."""
    over = {'mode': values['mode'], 'model': values['model'], 'config': values['config'],
            'total_steps': integer('total_steps', values['total_steps']), 'seed': seed}
    if values['weights'].strip():
        over['weights'] = values['weights'].strip()
    if out:
        over['out'] = out
    return over


def system_nodes(context):
    """The nodes of system.launch.py from the launch arguments (an OpaqueFunction's body)."""
    values = context.launch_configurations
    actions = [sim_node(values)]
    if truth(values['teacher']):
        actions += teacher_nodes(values)
    if truth(values['student']):
        seed = integer('seed', values['seed'])
        actions.append(node('student', values, [
            params_file('student'), student_parameters(values, seed, values['out'].strip())]))
    return actions


def classroom_nodes(context):
    """The nodes of classroom.launch.py: sim, teacher, language and N namespaced students.

    Student i (1..N) runs in namespace ``<prefix>i`` (a ``GroupAction`` that pushes it), with
    seed ``seed + i`` and, given ``out_dir``, saves to ``out_dir/<prefix>i.npz``.
    """
    from launch.actions import GroupAction
    from launch_ros.actions import PushRosNamespace

    values = context.launch_configurations
    n = integer('students', values['students'])
    if n < 1:
        raise ValueError(f'launch argument students: at least 1, got {n}')
    seed = integer('seed', values['seed'])
    out_dir = values['out_dir'].strip()
    names = [f"{values['prefix']}{i}" for i in range(1, n + 1)]
    actions = [sim_node(values, names)] + teacher_nodes(values)
    for i, ns in enumerate(names, 1):
        out = os.path.join(out_dir, f'{ns}.npz') if out_dir else ''
        params = [params_file('student'), student_parameters(values, seed + i, out)]
        actions.append(GroupAction([PushRosNamespace(ns), node('student', values, params)],
                                   scoped=True))
    return actions
