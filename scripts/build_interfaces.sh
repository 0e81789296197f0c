#!/usr/bin/env bash
# Build the mirrorbot_interfaces package (Perform.action, Recognise.srv) with colcon from the
# ROS 2 Jazzy PyPI wheels in the venv, outside the source tree:
#   $VENV/mirrorbot_interfaces/{build,install,log}   (install is a merged install prefix)
# and make it importable by the venv's Python (a .pth file). Idempotent: skips the build when
# the install is up to date with the package sources. scripts/_env.sh runs it on every set-up;
# `--force` rebuilds. See docs/interfaces.md.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
PKG="$ROOT/mirrorbot_interfaces"
OUT="$VENV/mirrorbot_interfaces"
PREFIX="$OUT/install"
force=0
[ "${1:-}" = "--force" ] && force=1

if [ ! -x "$VENV/bin/python" ]; then
    echo "build_interfaces: no venv at $VENV (source scripts/_env.sh to create it)" >&2
    exit 1
fi
PYV="$("$VENV/bin/python" -c 'import sys; print("python%d.%d" % sys.version_info[:2])')"
SITE="$VENV/lib/$PYV/site-packages"

# 1. The wheels' exported CMake targets (share/<pkg>/cmake/*Export.cmake of every message
#    package's rosidl_generator_py target) name the Python and NumPy include folders of the
#    manylinux interpreter they were built with (/opt/python/cp311-cp311/...). CMake refuses an
#    imported target whose include folder does not exist, so map those paths to this venv's own
#    interpreter. Cheap and idempotent: runs every time, so a reinstalled wheel is mapped again.
"$VENV/bin/python" - "$VENV" <<'EOF'
import glob, os, re, sys, sysconfig
venv = sys.argv[1]
include = sysconfig.get_paths()["include"]          # the interpreter's C headers
site = sysconfig.get_paths()["purelib"]             # the venv's site-packages (numpy inside)
pattern = re.compile(r"/opt/python/cp3\d+-cp3\d+/(include/python3\.\d+|lib/python3\.\d+/site-packages)")
changed = 0
for path in glob.glob(os.path.join(venv, "share", "*", "cmake", "*.cmake")):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    if "/opt/python/" not in text:
        continue
    new = pattern.sub(lambda m: include if m.group(1).startswith("include") else site, text)
    if new != text:
        with open(path + ".tmp", "w", encoding="utf-8") as f:
            f.write(new)
        os.replace(path + ".tmp", path)
        changed += 1
if changed:
    print(f"build_interfaces: mapped the wheels' build-host Python/NumPy include paths to "
          f"{include} and {site} in {changed} CMake files", file=sys.stderr)
EOF

# 2. A .pth file puts the generated Python package on sys.path of every venv Python. Its second
#    line puts the generated libraries on LD_LIBRARY_PATH (scripts/_env.sh does too): rclpy's
#    typesupport dispatch dlopens libmirrorbot_interfaces__rosidl_typesupport_*.so by bare name.
#    The line runs before ros_wheels_bootstrapper.pth (.pth files are read in name order), which
#    re-executes Python with LD_LIBRARY_PATH from os.environ, so the loader sees the folder even
#    in a venv Python started without _env.sh.
pth="$SITE/mirrorbot_interfaces.pth"
want_pth="$PREFIX/lib/$PYV/site-packages"
pth_text="$want_pth
import os; _l = os.environ.get('LD_LIBRARY_PATH', ''); '$PREFIX/lib' in _l.split(os.pathsep) or os.environ.__setitem__('LD_LIBRARY_PATH', os.pathsep.join(p for p in ('$PREFIX/lib', _l) if p)); del _l"
[ "$(cat "$pth" 2>/dev/null)" = "$pth_text" ] || printf '%s\n' "$pth_text" > "$pth"

# 3. Up to date? The stamp hashes the package sources, this script, the venv's install stamp
#    (the pinned wheels) and the interpreter.
stamp="$OUT/.sources-sha256"
want="$( (cd "$PKG" && find . -type f \( -name '*.msg' -o -name '*.srv' -o -name '*.action' \
            -o -name 'package.xml' -o -name 'CMakeLists.txt' \) -print0 | LC_ALL=C sort -z \
            | xargs -0 sha256sum
          sha256sum "$ROOT/scripts/build_interfaces.sh" | cut -d' ' -f1
          cat "$VENV/.mirrorbot-installed" 2>/dev/null
          "$VENV/bin/python" -c 'import sys; print(sys.version, sys.prefix)') | sha256sum | cut -d' ' -f1)"
if [ "$force" = 0 ] && [ "$(cat "$stamp" 2>/dev/null)" = "$want" ] \
        && [ -d "$want_pth/mirrorbot_interfaces" ]; then
    exit 0
fi

# 4. The tools the wheels do not bring: CMake, a C/C++ compiler, the Python headers.
pyinc="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
missing=()
command -v cmake >/dev/null || missing+=(cmake)
command -v g++ >/dev/null || missing+=(g++)
command -v make >/dev/null || missing+=(make)
if [ "${#missing[@]}" -gt 0 ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "build_interfaces: installing ${missing[*]} with apt-get (needed to build the interfaces)" >&2
    apt-get update -qq >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >&2
    missing=()
    for tool in cmake g++ make; do command -v "$tool" >/dev/null || missing+=("$tool"); done
fi
if [ "${#missing[@]}" -gt 0 ]; then
    echo "build_interfaces: building mirrorbot_interfaces needs ${missing[*]} on PATH;" \
         "install them (Debian/Ubuntu: sudo apt-get install cmake g++ make) and re-run" >&2
    exit 1
fi
if [ ! -f "$pyinc/Python.h" ]; then
    echo "build_interfaces: the Python headers ($pyinc/Python.h) are missing; install them" \
         "(Debian/Ubuntu system Python: sudo apt-get install ${PYV}-dev) and re-run" >&2
    exit 1
fi
if [ ! -x "$VENV/bin/colcon" ]; then
    echo "build_interfaces: colcon is missing in $VENV (pip install -e '.[interfaces]')" >&2
    exit 1
fi

# 5. Build from scratch (no stale generated files survive a removed interface); the build tree
#    is dropped afterwards, only the install prefix stays.
echo "== building mirrorbot_interfaces into $PREFIX (colcon, ~15-30 s)" >&2
rm -rf "$OUT/build" "$PREFIX" "$OUT/log" "$stamp"
mkdir -p "$OUT"
start=$SECONDS
# The wheels are an ament prefix (share/ament_index) and a CMake prefix at the venv's root.
if ! (cd "$OUT" && PATH="$VENV/bin:$PATH" AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV" \
        "$VENV/bin/colcon" --log-base "$OUT/log" build --base-paths "$PKG" \
        --build-base "$OUT/build" --install-base "$PREFIX" --merge-install \
        --cmake-args -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release > "$OUT/build.log" 2>&1); then
    grep -v "doesn't contain any 'local_setup" "$OUT/build.log" | tail -40 >&2
    echo "build_interfaces: colcon build of mirrorbot_interfaces failed (full log: $OUT/build.log)" >&2
    exit 1
fi
rm -rf "$OUT/build"
echo "$want" > "$stamp"
echo "== mirrorbot_interfaces built in $((SECONDS - start)) s" >&2
