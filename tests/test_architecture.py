"""The package layout's promises (docs/DESIGN.md, "Layout"), checked on the source.

* One ROS boundary: the cores (mirrorbot_sim, mirrorbot_teacher, mirrorbot_student) import
  no rclpy, rosbags, mcap or mirrorbot_ros, at import time or inside functions.
* No import cycles between project modules (function-level imports count).
* No function outside the Numba kernels is longer than ~120 lines.
* Every topic and service a node creates is a row of the topic contract.
"""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORES = ("mirrorbot_sim", "mirrorbot_teacher", "mirrorbot_student")
PACKAGES = CORES + ("mirrorbot_ros",)
ROS_LIBS = ("rclpy", "rosbags", "mcap", "mcap_ros2", "mirrorbot_ros", "mirrorbot_interfaces")
MAX_LINES = 120


def _modules():
    """module name -> source path of every project module."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg / pkg).glob("*.py")):
            name = pkg if path.stem == "__init__" else f"{pkg}.{path.stem}"
            out[name] = path
    return out


def _imports(name, path):
    """Every module ``name`` imports (absolute names; relative imports resolved), anywhere."""
    pkg = name.split(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = pkg + ("." + base if base else "")
            found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names}
    return found


def test_the_cores_import_no_ros_anywhere():
    bad = []
    for name, path in _modules().items():
        if name.split(".")[0] not in CORES:
            continue
        for imp in _imports(name, path):
            if imp.split(".")[0] in ROS_LIBS:
                bad.append(f"{name} imports {imp}")
    assert not bad, bad


def test_importing_every_core_module_loads_no_ros_library():
    names = [n for n in _modules() if n.split(".")[0] in CORES]
    code = ("import sys\n" + "".join(f"import {n}\n" for n in names)
            + f"print(sorted(m for m in sys.modules if m.split('.')[0] in {ROS_LIBS!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out


def _graph():
    mods = _modules()
    graph = {}
    for name, path in mods.items():
        deps = set()
        for imp in _imports(name, path):
            # "pkg.module.attr" -> the module it names
            while imp and imp not in mods:
                imp = imp.rpartition(".")[0]
            if imp and imp != name and imp.count(".") == 1:
                deps.add(imp)
        graph[name] = deps
    return graph


def _cycles(graph):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles_between_project_modules():
    assert _cycles(_graph()) == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a.x": {"a.y"}, "a.y": {"a.z"}, "a.z": {"a.x"}, "a.w": {"a.x"}}) == [
        ["a.x", "a.y", "a.z"]]


def _is_numba_kernel(fn):
    for d in fn.decorator_list:
        target = d.func if isinstance(d, ast.Call) else d
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name in ("njit", "jit", "_njit", "vectorize", "guvectorize"):
            return True
    return False


def _compiled_by_name():
    """kernels_fast compiles its kernels and helpers by name (``_KERNELS``, ``_HELPERS``)."""
    import mirrorbot_student.kernels_fast as kf

    return set(kf._KERNELS) | set(kf._HELPERS)


def test_functions_are_short_enough_to_read_at_once():
    long = []
    compiled = _compiled_by_name()
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                kernel = _is_numba_kernel(node) or (
                    name.endswith("kernels_fast") and node.name in compiled)
                if n > MAX_LINES and not kernel:
                    long.append(f"{name}.{node.name}: {n} lines")
    assert not long, long


def _created_names(path, method):
    """The names passed to ``self.<method>(Type, "name", ...)`` in a file.

    A literal as it is; an f-string (``f"{ns}/pose"``) as ``"{}/pose"``: a prefix from a
    parameter, then its literal tail.
    """
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call):
            f = node.func
            attr = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if attr != method or len(node.args) < 2:
                continue
            arg = node.args[1]
            if isinstance(arg, ast.Constant):
                names.add(arg.value)
            elif isinstance(arg, ast.JoinedStr):
                names.add("".join(v.value if isinstance(v, ast.Constant) else "{}"
                                  for v in arg.values))
    return names


def _check_names(names, rows):
    """Names that break the rule: an absolute name must be global; the rest relative names
    of ``rows`` (an f-string's literal tail too)."""
    from mirrorbot_ros import contract

    relative = {contract._relative(r) for r in rows}
    bad = set()
    for name in names:
        tail = name.rsplit("{}/", 1)[-1]
        if name.startswith("/"):
            ok = name in contract.GLOBAL
        else:
            ok = tail in relative
        if not ok:
            bad.add(name)
    return bad


@pytest.mark.parametrize("node", ["sim_node", "teacher_node", "language_node", "student_node"])
def test_a_node_creates_relative_names_of_the_contract_and_only_global_ones_absolute(node):
    from mirrorbot_ros import contract

    path = ROOT / "mirrorbot_ros" / "mirrorbot_ros" / f"{node}.py"
    topics = _created_names(path, "create_publisher") | _created_names(path, "create_subscription")
    # helper aliases (pub = self.create_publisher) are resolved by the call sites' names
    topics |= _created_names(path, "pub") | _created_names(path, "sub")
    assert topics, f"no topic found in {node}: the scan is broken"
    assert not _check_names(topics, contract.TOPIC), _check_names(topics, contract.TOPIC)
    services = _created_names(path, "create_service") | _created_names(path, "create_client")
    assert not _check_names(services, contract.SERVICE), _check_names(services, contract.SERVICE)
    actions = _created_names(path, "PerformAction") | _created_names(path, "ActionServer")
    assert not _check_names(actions, contract.ACTIONS), actions


def test_the_name_check_catches_an_absolute_or_unknown_name():
    from mirrorbot_ros import contract

    assert _check_names({"pose", "{}/cmd_vel", "/clock"}, contract.TOPIC) == set()
    assert _check_names({"/student/pose", "dance", "{}/dance"}, contract.TOPIC) == \
        {"/student/pose", "dance", "{}/dance"}


def test_robot_kinds_that_share_a_relative_name_share_its_type_and_qos():
    from mirrorbot_ros import contract

    by_rel = {}
    for t in contract.TOPICS:
        if t.robot:
            by_rel.setdefault(t.relative, set()).add((t.type, t.qos))
    assert all(len(v) == 1 for v in by_rel.values()), by_rel
    assert contract.row_of("/lab/s7/pose").relative == "pose"
    assert contract.row_of("/s2/activations/hidden").name == "/student/activations/hidden"
    with pytest.raises(KeyError, match="not a name of the contract"):
        contract.row_of("/s2/dance")


def test_design_md_holds_the_contract_table_of_the_code():
    from mirrorbot_ros import contract

    assert contract.markdown() in (ROOT / "docs" / "DESIGN.md").read_text()


def test_a_robots_loop_is_matched_both_ways_on_its_own_names():
    from mirrorbot_ros import contract

    assert contract.loop_matched("/lab/s7") == {
        "/sim": {"subscribers/lab/s7/pose": 1, "publishers/lab/s7/cmd_vel": 1},
        "/lab/s7/student": {"publishers/lab/s7/pose": 1, "subscribers/lab/s7/cmd_vel": 1}}
    teacher = contract.loop_matched("/teacher", "teacher")
    assert teacher["/teacher/teacher"] == {"publishers/teacher/pose": 1,
                                           "subscribers/teacher/cmd_vel": 1}
    # every key names a contract topic, counted at the end that the contract says writes it
    for want in (teacher, contract.loop_matched()):
        for node, keys in want.items():
            for key in keys:
                end, name = key.split("/", 1)
                row = contract.row_of("/" + name)
                writes = (row.publisher == "sim") == (node == "/sim")
                assert (end == "subscribers") == writes, (node, key)


def test_watching_counts_every_reader_of_each_teacher_step():
    from mirrorbot_ros import contract

    want = contract.watching_matched(["/s1", "/s2", "/s3"], listeners=1)
    # the pose: the teacher's loop reader, 3 students, a recorder; the behaviour: no loop reader
    assert want["/sim"] == {"subscribers/teacher/pose": 5}
    assert want["/teacher/teacher"] == {"subscribers/teacher/cmd_vel": 5,
                                        "subscribers/teacher/behaviour": 4}
    assert want["/s2/student"] == {f"publishers/teacher/{t}": 1 for t in (
        "pose", "cmd_vel", "behaviour", "behaviour_done")}
    assert set(want) == {"/sim", "/teacher/teacher", "/s1/student", "/s2/student", "/s3/student"}


def test_watching_before_the_sim_runs_counts_the_teachers_topics_without_the_loop():
    from mirrorbot_ros import contract

    want = contract.watching_matched(["/s1", "/s2"], sim=False)
    # no sim: no pose, and the teacher's cmd_vel has no loop reader yet
    assert want["/teacher/teacher"] == {"subscribers/teacher/cmd_vel": 2,
                                        "subscribers/teacher/behaviour": 2}
    assert want["/s1/student"] == {f"publishers/teacher/{t}": 1 for t in (
        "cmd_vel", "behaviour", "behaviour_done")}
    assert set(want) == {"/teacher/teacher", "/s1/student", "/s2/student"}


def test_merged_wants_keep_the_larger_count_under_one_name_per_node():
    from mirrorbot_ros import contract

    both = contract.merged(contract.loop_matched(), contract.watching_matched(["/student"]),
                           {"student": {"subscribers/student/cmd_vel": 2}})
    assert both["/sim"] == {"subscribers/student/pose": 1, "publishers/student/cmd_vel": 1,
                            "subscribers/teacher/pose": 2}
    assert both["/student/student"]["subscribers/student/cmd_vel"] == 2
    assert both["/student/student"]["publishers/teacher/pose"] == 1
    assert "student" not in both and "sim" not in both
