"""Package hygiene: one flake8 rule set everywhere, the ament template tests in every
ament_python package, and package.xml files that list what the code imports.

The style check itself runs in scripts/test.sh (``flake8`` over the repository, before pytest)
and in each package's ``test/test_flake8.py`` (``colcon test``).
"""
import ast
import configparser
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["mirrorbot_sim", "mirrorbot_teacher", "mirrorbot_student", "mirrorbot_ros",
            "mirrorbot_bringup"]
RULES = ("select", "extend-ignore", "max-line-length")
#: Python module -> the package.xml key that provides it (rosdep keys; ROS packages by name).
KEYS = {
    "numpy": "python3-numpy", "numba": "python3-numba", "llvmlite": "python3-numba",
    "matplotlib": "python3-matplotlib", "yaml": "python3-yaml", "tqdm": "python3-tqdm",
    "dask": "python3-dask", "pytest": "python3-pytest",
    "rosbags": "python3-rosbags-pip", "backports": "python3-rosbags-pip",  # backports.zstd
    "mcap": "python3-mcap-pip",
}


def _flake8(path):
    cfg = configparser.ConfigParser()
    cfg.read(path)
    assert cfg.has_section("flake8"), f"{path.relative_to(ROOT)} has no [flake8] section"
    return cfg["flake8"]


def _per_file_ignores(section):
    out = {}
    for line in section.get("per-file-ignores", "").splitlines():
        if line.strip():
            name, codes = line.split(":")
            out[name.strip()] = {c.strip() for c in codes.split(",")}
    return out


def test_every_package_runs_the_same_flake8_rules():
    root = _flake8(ROOT / ".flake8")
    assert root["max-line-length"] == "99"
    root_pfi = _per_file_ignores(root)
    for pkg in PACKAGES:
        sec = _flake8(ROOT / pkg / "setup.cfg")
        for key in RULES:
            assert sec[key] == root[key], f"{pkg}/setup.cfg: {key} differs from .flake8"
        # a package's exclusions are the root's, relative to the package
        mine = {f"{pkg}/{name}": codes for name, codes in _per_file_ignores(sec).items()}
        theirs = {n: c for n, c in root_pfi.items() if n.startswith(pkg + "/")}
        assert mine == theirs, f"{pkg}/setup.cfg per-file-ignores differ from .flake8's"


def test_per_file_ignores_name_existing_files_and_are_still_needed():
    """Each exclusion names a file that exists; one its file no longer needs is reported."""
    pfi = _per_file_ignores(_flake8(ROOT / ".flake8"))
    missing = [name for name in pfi if not (ROOT / name).is_file()]
    assert not missing, f"per-file-ignores name files that do not exist: {missing}"
    if not pfi:     # nothing excluded (flake8 without paths would lint the whole tree, .venv too)
        return
    res = subprocess.run([sys.executable, "-m", "flake8", "--isolated", "--select", "E,W,F,B",
                          "--extend-ignore", _flake8(ROOT / ".flake8")["extend-ignore"],
                          "--max-line-length", "99", "--format", "%(path)s:%(code)s", *pfi],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    found = {}
    for line in res.stdout.splitlines():
        name, code = line.rsplit(":", 1)
        found.setdefault(name.removeprefix("./"), set()).add(code)
    stale = {n: sorted(c - found.get(n, set())) for n, c in pfi.items() if c - found.get(n, set())}
    if stale:   # not a failure: the files' owners may be mid-change; tidy .flake8 + setup.cfg
        warnings.warn(f"per-file-ignores no longer needed (remove them): {stale}", stacklevel=1)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_package_has_the_ament_template_tests(pkg):
    for name in ("test_flake8.py", "test_pep257.py", "test_copyright.py"):
        assert (ROOT / pkg / "test" / name).is_file(), f"{pkg}/test/{name} missing"
    src = (ROOT / pkg / "test" / "test_flake8.py").read_text()
    assert "main_with_errors" in src and "setup.cfg" in src
    deps = _depends(pkg)
    assert {"ament_flake8", "ament_pep257", "python3-pytest"} <= deps["test"]
    # the excluded files of the pep257/copyright tests exist (a stale name is a typo's twin)
    for name in ("test_pep257.py", "test_copyright.py"):
        tree = ast.parse((ROOT / pkg / "test" / name).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "EXCLUDE":
                for path in ast.literal_eval(node.value) if isinstance(node.value, ast.Set) \
                        else ():
                    assert (ROOT / pkg / path).is_file(), f"{pkg}/test/{name}: no {path}"


def _depends(pkg):
    root = ET.parse(ROOT / pkg / "package.xml").getroot()
    out = {"exec": set(), "test": set()}
    for el in root:
        if el.tag in ("depend", "exec_depend", "build_export_depend"):
            out["exec"].add(el.text.strip())
        if el.tag in ("depend", "test_depend"):
            out["test"].add(el.text.strip())
    return out


def _imports(path):
    """Top-level names of the modules ``path`` imports (absolute imports only)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_lists_every_imported_dependency(pkg):
    """Every module a package imports (in its code: exec; in test/: test) is in package.xml."""
    deps = _depends(pkg)
    missing = []
    for path in sorted((ROOT / pkg).rglob("*.py")):
        rel = path.relative_to(ROOT / pkg)
        if rel.name == "setup.py" or "__pycache__" in rel.parts:
            continue   # setup.py is colcon's (setuptools): no package.xml key
        kind = "test" if rel.parts[0] == "test" else "exec"
        for mod in _imports(path) - {pkg}:
            key = KEYS.get(mod, mod)
            if key not in deps[kind] | (deps["exec"] if kind == "test" else set()):
                missing.append(f"{rel}: {mod} ({kind}_depend {key})")
    assert not missing, f"{pkg}/package.xml lacks: " + "; ".join(missing)
