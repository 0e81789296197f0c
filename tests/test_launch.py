"""The launch files of mirrorbot_bringup, without ``launch``/``launch_ros`` (not on PyPI).

* statically: each ``.launch.py`` parses (``ast``, no import); every executable it starts is a
  console script of ``mirrorbot_ros`` (its setup.py), every params file it names is in
  ``config/`` and installed by the bringup setup.py; every launch argument has a description;
  the XML variant parses and starts the same nodes with the same arguments;
* with a stand-in ``launch``/``launch_ros`` (classes that record their arguments),
  ``generate_launch_description()`` is called and its OpaqueFunction run with the arguments'
  defaults and with overrides: the nodes, their names, namespaces, typed parameters, respawn;
* slow: the run's one ``colcon build`` (tests/conftest.py) into a temporary folder installs
  the launch and params files and the executables they name, the launch files resolve the
  installed share folder, and ``colcon test`` runs the packages' ament lint tests (more than
  zero, all passing).
"""
import ast
import importlib.util
import os
import subprocess
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from tests.conftest import PY_PACKAGES, build_leftovers

ROOT = Path(__file__).resolve().parents[1]
BRINGUP = ROOT / "mirrorbot_bringup"
LAUNCH = BRINGUP / "launch"
LAUNCH_PY = sorted(LAUNCH.glob("*.launch.py"))
SYSTEM_NODES = {"sim", "teacher", "language", "student"}
#: Keyword arguments the real classes accept (launch_ros.actions.Node, launch's actions).
NODE_KWARGS = {"package", "executable", "name", "namespace", "parameters", "output", "respawn",
               "respawn_delay", "ros_arguments", "arguments", "remappings", "condition"}
ARG_KWARGS = {"default_value", "description", "choices"}
#: ``colcon test`` of the ament_python packages alone: mirrorbot_interfaces (CMake, rosidl)
#: has no lint tests of its own.
SELECT = ["--packages-ignore", "mirrorbot_interfaces"]


def _console_scripts():
    """``name -> module:function`` of mirrorbot_ros's setup.py, read with ast."""
    tree = ast.parse((ROOT / "mirrorbot_ros" / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for k, v in zip(node.keys, node.values):
                if isinstance(k, ast.Constant) and k.value == "console_scripts":
                    return dict(s.replace(" ", "").split("=") for s in ast.literal_eval(v))
    raise AssertionError("no console_scripts in mirrorbot_ros/setup.py")


def _launching_tree():
    return ast.parse((BRINGUP / "mirrorbot_bringup" / "launching.py").read_text())


def _constant(tree, name):
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", None) == name:
            return ast.literal_eval(node.value)
    raise AssertionError(f"launching.py has no {name}")


# --------------------------------------------------------------------------- static checks
@pytest.mark.parametrize("path", LAUNCH_PY, ids=lambda p: p.name)
def test_launch_file_parses_and_defines_generate_launch_description(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs


def test_every_executable_named_is_a_console_script_of_mirrorbot_ros():
    scripts = _console_scripts()
    files = [*LAUNCH_PY, BRINGUP / "mirrorbot_bringup" / "launching.py"]
    named = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Call):
                continue
            fname = getattr(node.func, "id", getattr(node.func, "attr", ""))
            kw = {k.arg: k.value for k in node.keywords}
            if fname == "Node":    # a Node(...) with literal package/executable
                for key in ("package", "executable"):
                    if isinstance(kw.get(key), ast.Constant):
                        named.add((key, kw[key].value))
            if fname == "node" and node.args and isinstance(node.args[0], ast.Constant):
                named.add(("executable", node.args[0].value))   # launching.node(exe, ...)
    assert _constant(_launching_tree(), "NODES_PACKAGE") == "mirrorbot_ros"
    assert {v for k, v in named if k == "package"} <= {"mirrorbot_ros"}
    exes = {v for k, v in named if k == "executable"}
    assert exes == SYSTEM_NODES
    assert exes <= set(scripts), f"not console scripts of mirrorbot_ros: {exes - set(scripts)}"


def test_params_files_exist_and_are_installed():
    files = _constant(_launching_tree(), "PARAMS_FILES")
    assert set(files) == SYSTEM_NODES
    for name in files.values():
        assert (BRINGUP / "config" / name).is_file(), f"config/{name} missing"
    setup = (BRINGUP / "setup.py").read_text()
    assert "glob('config/*.yaml')" in setup and "glob('launch/*.launch.py')" in setup
    assert "glob('launch/*.launch.xml')" in setup


def test_every_launch_argument_has_a_description():
    tree = _launching_tree()
    for table in ("SYSTEM_ARGUMENTS",):
        for name, (default, description) in _constant(tree, table).items():
            assert isinstance(default, str), name
            assert len(description) > 10, f"{table}[{name!r}] needs a description"
    for path in LAUNCH_PY:   # any DeclareLaunchArgument written out in a launch file
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and \
                    getattr(node.func, "id", "") == "DeclareLaunchArgument":
                assert "description" in {k.arg for k in node.keywords}, path.name


def test_arguments_mirror_run_system_sh():
    """Each run_system.sh option (but --student-arg) has its launch argument."""
    text = (ROOT / "scripts" / "run_system.sh").read_text()
    opts = {o for o in __import__("re").findall(r"^\s+--([a-z-]+)\)", text, flags=8)}
    args = set(_constant(_launching_tree(), "SYSTEM_ARGUMENTS"))
    want = {"lockstep", "mode", "weights", "out", "model", "config", "total_steps", "seed",
            "student_start", "teacher", "student"}
    assert want <= args
    assert opts - {"student-arg"} <= {o.replace("_", "-") for o in args} | {
        "no-teacher", "no-student"}, opts


def test_classroom_arguments_mirror_run_classroom_sh():
    """Each run_classroom.sh option has its classroom launch argument (but the script-only
    --student-arg and --exit-when-trained: a launch file does not stop when a node ends)."""
    import re

    spec = importlib.util.spec_from_file_location(
        "launching_under_test", BRINGUP / "mirrorbot_bringup" / "launching.py")
    launching = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(launching)
    CLASSROOM_ARGUMENTS = launching.CLASSROOM_ARGUMENTS
    text = (ROOT / "scripts" / "run_classroom.sh").read_text()
    opts = set(re.findall(r"^\s+--([a-z-]+)\)", text, flags=re.M))
    assert {"students", "prefix", "out-dir", "lockstep", "mode"} <= opts, opts
    args = {o.replace("_", "-") for o in CLASSROOM_ARGUMENTS} | {"no-teacher"}
    assert opts - {"student-arg", "exit-when-trained"} <= args, opts - args


def test_xml_variant_parses_with_the_same_nodes_and_arguments():
    root = ET.parse(LAUNCH / "system.launch.xml").getroot()
    assert root.tag == "launch"
    nodes = list(root.iter("node"))
    assert {(n.get("pkg"), n.get("exec")) for n in nodes} == \
        {("mirrorbot_ros", e) for e in SYSTEM_NODES}
    assert all(n.get("name") == n.get("exec") for n in nodes)
    assert all(n.get("respawn") == "$(var respawn)" for n in nodes)
    args = {a.get("name"): a for a in root.iter("arg")}
    table = _constant(_launching_tree(), "SYSTEM_ARGUMENTS")
    assert set(args) == set(table) - {"student_start"}   # launch XML cannot leave it unset
    for name, a in args.items():
        assert a.get("description") == table[name][1] and a.get("default") == table[name][0]
    for n in nodes:
        files = [p.get("from") for p in n.iter("param") if p.get("from")]
        assert len(files) == 1, n.get("exec")
        prefix = "$(find-pkg-share mirrorbot_bringup)/config/"
        assert files[0].startswith(prefix) and (BRINGUP / "config" / files[0][len(prefix):]
                                                ).is_file()
        for p in n.iter("param"):   # every $(var X) names a declared argument
            for var in __import__("re").findall(r"\$\(var (\w+)\)", p.get("value") or ""):
                assert var in args


# --------------------------------------------------------------------------- stand-in launch
class _Recorded:
    """A launch entity that remembers how it was made."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _stub_modules(share):
    """Stand-ins for launch, launch.actions, launch_ros.actions and ament_index_python."""
    class Node(_Recorded):
        def __init__(self, **kwargs):
            unknown = set(kwargs) - NODE_KWARGS
            assert not unknown, f"Node() does not take {unknown}"
            super().__init__(**kwargs)

    class DeclareLaunchArgument(_Recorded):
        def __init__(self, name, **kwargs):
            assert set(kwargs) <= ARG_KWARGS, kwargs
            super().__init__(name, **kwargs)

    class OpaqueFunction(_Recorded):
        def __init__(self, *, function):
            super().__init__(function=function)

    class GroupAction(_Recorded):
        def __init__(self, actions, *, scoped=True):
            super().__init__(actions, scoped=scoped)

    class PushRosNamespace(_Recorded):
        def __init__(self, namespace):
            super().__init__(namespace)

    class LaunchDescription(_Recorded):
        def __init__(self, entities):
            super().__init__(list(entities))

    def get_package_share_directory(name):
        assert name == "mirrorbot_bringup"
        return str(share)

    mods = {
        "launch": types.ModuleType("launch"),
        "launch.actions": types.ModuleType("launch.actions"),
        "launch_ros": types.ModuleType("launch_ros"),
        "launch_ros.actions": types.ModuleType("launch_ros.actions"),
    }
    mods["launch"].LaunchDescription = LaunchDescription
    for cls in (DeclareLaunchArgument, OpaqueFunction, GroupAction):
        setattr(mods["launch.actions"], cls.__name__, cls)
    mods["launch_ros.actions"].Node = Node
    mods["launch_ros.actions"].PushRosNamespace = PushRosNamespace
    if share is not None:
        idx = types.ModuleType("ament_index_python.packages")
        idx.get_package_share_directory = get_package_share_directory
        mods["ament_index_python"] = types.ModuleType("ament_index_python")
        mods["ament_index_python.packages"] = idx
    return mods


@pytest.fixture
def launch_stub(monkeypatch):
    """``load(path, share)``: the launch file's module, run against the stand-ins."""
    def load(path, share=BRINGUP, bringup_src=BRINGUP):
        for name, mod in _stub_modules(share).items():
            monkeypatch.setitem(sys.modules, name, mod)
        for name in [m for m in sys.modules if m.startswith("mirrorbot_bringup")]:
            monkeypatch.delitem(sys.modules, name)
        monkeypatch.syspath_prepend(str(bringup_src))
        spec = importlib.util.spec_from_file_location(path.stem.replace(".", "_"), path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    return load


def _run(description, **overrides):
    """Declared defaults + overrides -> the actions the OpaqueFunction returns."""
    entities = description.args[0]
    declared = {e.args[0]: e.kwargs for e in entities if type(e).__name__ ==
                "DeclareLaunchArgument"}
    for name, kw in declared.items():
        assert kw.get("description"), f"argument {name} has no description"
    assert set(overrides) <= set(declared), set(overrides) - set(declared)
    values = {n: kw["default_value"] for n, kw in declared.items()} | overrides
    opaque = [e for e in entities if type(e).__name__ == "OpaqueFunction"]
    assert len(opaque) == 1
    context = types.SimpleNamespace(launch_configurations=values)
    return opaque[0].kwargs["function"](context)


def _params(node):
    """The node's parameters: (params files, merged dict)."""
    files = [p for p in node.kwargs["parameters"] if isinstance(p, str)]
    merged = {}
    for p in node.kwargs["parameters"]:
        if isinstance(p, dict):
            merged.update(p)
    return files, merged


def test_system_launch_defaults(launch_stub):
    mod = launch_stub(LAUNCH / "system.launch.py")
    actions = _run(mod.generate_launch_description())
    nodes = {a.kwargs["executable"]: a for a in actions}
    assert set(nodes) == SYSTEM_NODES
    for exe, n in nodes.items():
        assert n.kwargs["package"] == "mirrorbot_ros" and n.kwargs["name"] == exe
        assert n.kwargs["namespace"] is None and n.kwargs["respawn"] is False
        files, _ = _params(n)
        assert [Path(f).name for f in files] == [f"{exe}.yaml"]
        assert all(Path(f).is_file() for f in files)
        assert n.kwargs["ros_arguments"] == ["--log-level", "info"]
    assert _params(nodes["sim"])[1] == {"lockstep": False, "max_real_time_factor": 0.0,
                                        "seed": 0}
    assert _params(nodes["language"])[1] == {"seed": 0}
    assert _params(nodes["teacher"])[1] == {"recovery": 0.0, "recovery_run": 1.0, "seed": 0}
    student = _params(nodes["student"])[1]
    assert student == {"mode": "recognise", "model": "single", "config": "paper",
                       "total_steps": 0, "seed": 0}   # no weights/out: the node's ''


def test_system_launch_overrides(launch_stub):
    mod = launch_stub(LAUNCH / "system.launch.py")
    actions = _run(mod.generate_launch_description(), mode="train", lockstep="true", seed="7",
                   weights="w.npz", out="o.npz", total_steps="1000", respawn="true",
                   student_start="[0.5, 0.1, 10]", teacher="false", log_level="warn",
                   max_real_time_factor="20")
    nodes = {a.kwargs["executable"]: a for a in actions}
    assert set(nodes) == {"sim", "student"}   # teacher:=false = --no-teacher
    assert _params(nodes["sim"])[1] == {"lockstep": True, "max_real_time_factor": 20.0,
                                        "seed": 7, "student_start": [0.5, 0.1, 10.0]}
    s = _params(nodes["student"])[1]
    assert (s["mode"], s["seed"], s["weights"], s["out"], s["total_steps"]) == \
        ("train", 7, "w.npz", "o.npz", 1000)
    assert all(n.kwargs["respawn"] is True and n.kwargs["respawn_delay"] == 2.0
               for n in nodes.values())
    assert nodes["sim"].kwargs["ros_arguments"] == ["--log-level", "warn"]
    assert {a.kwargs["executable"] for a in _run(mod.generate_launch_description(),
                                                 student="false")} == \
        {"sim", "teacher", "language"}
    with pytest.raises(ValueError, match="lockstep|boolean"):
        _run(mod.generate_launch_description(), lockstep="maybe")
    with pytest.raises(ValueError, match="seed"):
        _run(mod.generate_launch_description(), seed="x")
    live = {a.kwargs["executable"]: a for a in _run(mod.generate_launch_description(),
                                                    recovery="0.1", recovery_run="3", seed="4")}
    assert _params(live["teacher"])[1] == {"recovery": 0.1, "recovery_run": 3.0, "seed": 4}
    with pytest.raises(ValueError, match="recovery"):
        _run(mod.generate_launch_description(), recovery="often")


def test_classroom_launch_namespaces_the_students(launch_stub, tmp_path):
    mod = launch_stub(LAUNCH / "classroom.launch.py")
    actions = _run(mod.generate_launch_description(), students="3", seed="10",
                   out_dir=str(tmp_path), mode="train")
    top = [a for a in actions if type(a).__name__ == "Node"]
    assert {a.kwargs["executable"] for a in top} == {"sim", "teacher", "language"}
    groups = [a for a in actions if type(a).__name__ == "GroupAction"]
    assert len(groups) == 3
    for i, g in enumerate(groups, 1):
        push, student = g.args[0]
        assert type(push).__name__ == "PushRosNamespace" and push.args == (f"s{i}",)
        assert g.kwargs["scoped"] is True
        assert student.kwargs["executable"] == "student" and student.kwargs["name"] == "student"
        files, p = _params(student)
        assert [Path(f).name for f in files] == ["student.yaml"]   # keyed /**/student
        assert p["seed"] == 10 + i and p["out"] == str(tmp_path / f"s{i}.npz")
        assert p["mode"] == "train"
    sim = next(a for a in top if a.kwargs["executable"] == "sim")
    assert _params(sim)[1]["robots"] == ["teacher", "s1", "s2", "s3"]
    no_out = _run(mod.generate_launch_description(), students="1")
    assert _params(no_out[-1].args[0][1])[1].get("out", "") == ""   # student.yaml's: never
    with pytest.raises(ValueError, match="students"):
        _run(mod.generate_launch_description(), students="0")


# --------------------------------------------------------------------------- colcon (slow)
@pytest.mark.slow
def test_colcon_installs_launch_files_params_and_executables(colcon_build, launch_stub):
    _, base, before = colcon_build
    share = base / "install" / "mirrorbot_bringup" / "share" / "mirrorbot_bringup"
    for name in ("system.launch.py", "classroom.launch.py", "system.launch.xml"):
        assert (share / "launch" / name).is_file(), name
    scripts = base / "install" / "mirrorbot_ros" / "lib" / "mirrorbot_ros"
    for exe in SYSTEM_NODES:
        assert os.access(scripts / exe, os.X_OK), exe
    site = next((base / "install" / "mirrorbot_bringup").glob("lib/python3*/site-packages"))
    # the installed launch file, its installed helper module and the installed params files
    mod = launch_stub(share / "launch" / "system.launch.py", share=share, bringup_src=site)
    assert Path(sys.modules["mirrorbot_bringup.launching"].__file__).is_relative_to(site)
    for node in _run(mod.generate_launch_description()):
        files, _ = _params(node)
        assert files and all(Path(f).is_relative_to(share) and Path(f).is_file()
                             for f in files)
    xml = ET.parse(share / "launch" / "system.launch.xml").getroot()
    for p in xml.iter("param"):
        if p.get("from"):
            rel = p.get("from").replace("$(find-pkg-share mirrorbot_bringup)/", "")
            assert (share / rel).is_file(), rel
    assert build_leftovers() == before, "colcon left build files in the repository"


@pytest.mark.slow
def test_colcon_test_runs_the_packages_lint_tests(colcon_build):
    colcon, base, before = colcon_build
    results = base / "test_results"
    res = subprocess.run(
        [colcon, "--log-base", str(base / "log"), "test", "--base-paths", "src",
         "--build-base", str(base / "build"), "--install-base", str(base / "install"),
         "--test-result-base", str(results), *SELECT,
         "--pytest-args", "-p", "no:cacheprovider"],
        cwd=ROOT / "ros2_ws", capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    out = subprocess.run([colcon, "test-result", "--test-result-base", str(results),
                          "--verbose"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout[-3000:]
    summary = out.stdout.strip().splitlines()[-1]   # "Summary: N tests, 0 errors, 0 failures..."
    n = int(summary.split()[1])
    assert n >= 3 * len(PY_PACKAGES), out.stdout[-2000:]
    assert " 0 errors, 0 failures" in summary, out.stdout[-3000:]
    for pkg in PY_PACKAGES:
        assert list((results / pkg).glob("*.xml")), f"no test results of {pkg}"
    assert build_leftovers() == before, "colcon test left files in the repository"
