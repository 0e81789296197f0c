"""The student performs across a link that loses packets, as it does offline (needs root).

``scripts/lossy_link.py`` builds a 2-host lab (tests/netns.py): the sim, the teacher and the
language node on host 0, the student on host 1, whose link gets a token bucket on both ends
(``Lab.shape``: tail drop whenever the traffic outruns 2 Mbit/s). For three start poses per
word of the teacher's loop the student is moved there and sent a ``Perform`` goal (network
only); each live episode must be its offline twin (outcome, steps, collisions) although the
link dropped packets both ways. With the code before the thirty-third session's first-step
rule (``EpisodeTracker.unexplained``) the script's runs of 30 trials had an episode that
differs in 4 of 8 ('lift' 0 steps against 13-14 offline, or one step more); before the loop's
own readers were best effort (``contract.CONTROL_READERS``) the loop stood still for minutes
in 1 of 9 runs of the session's probe (docs/multihost.md). Before the driver waited for the
sim and the student to match each other's endpoints of the loop, the first trial ran
unanswered in 4 of 80 runs with both cores busy (one of them a failure of this test in a full
suite).
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import netns

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "lossy_link.py"

_why = netns.skip_reason() or (None if shutil.which("tc") else "no 'tc' binary (iproute2)")
pytestmark = [
    pytest.mark.ros, pytest.mark.slow,
    pytest.mark.skipif(_why is not None, reason=f"network namespaces unavailable: {_why}"),
]


def test_lab_shape_drops_what_outruns_the_bucket():
    """A token bucket on a host's link is there on both ends and its counters are read."""
    with netns.Lab(2, "simple") as lab:
        ends = lab.shape(1, "1mbit", 1600, 1600)
        assert [ns for ns, _ in ends] == [lab.host(1).ns, lab.bridge_ns]
        before = lab.link_drops(1)      # a fresh link: at most a few IPv6 neighbour packets
        assert set(before) == {"sent", "dropped"} and before["dropped"] == {"in": 0, "out": 0}
        # 200 datagrams of 1400 B at once from host 1: 280 kB into a 1.6 kB queue
        r = lab.run(1, [sys.executable, "-c", (
            "import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)\n"
            f"[s.sendto(b'x' * 1400, ('{lab.host(0).ip}', 9)) for _ in range(200)]")])
        assert r.returncode == 0, r.stderr
        after = lab.link_drops(1)
        assert after["dropped"]["out"] > 100, after
        assert 0 < after["sent"]["out"] - before["sent"]["out"] < 100, (before, after)


def _run(tmp_path, weights, *options):
    """``scripts/lossy_link.py`` with 3 trials per word and ``options``: (its summary, stdout)."""
    out, res_file = tmp_path / "lossy", tmp_path / "lossy.json"
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "--out", str(out), "--weights", str(weights),
         "--trials", "3", "--timeout", "300", "--json", str(res_file), *options],
        cwd=ROOT, capture_output=True, text=True, timeout=420)
    assert res_file.exists(), (r.returncode, r.stdout[-2000:], r.stderr[-3000:])
    res = json.loads(res_file.read_text())
    print("\n" + r.stdout[-1500:])
    assert res["driver_exit"] == 0 and all(res["alive"].values()), (
        res["alive"], (out / "driver.log").read_text()[-2000:])
    assert len(res["trials"]) == 9
    differ = [t for t in res["trials"] if t["live"] is None or any(
        t["live"][k] != t["offline"][k] for k in ("success", "steps", "collisions"))]
    assert not differ, differ
    assert r.returncode == 0, r.stdout[-2000:]
    return res


def test_perform_across_a_lossy_link_as_offline(tmp_path, weights):
    res = _run(tmp_path, weights, "--seed", "1")
    # the link really lost packets on the way to the student and from it
    assert res["link"]["dropped"]["in"] > 0 and res["link"]["dropped"]["out"] > 0, res["link"]


def test_from_a_cold_start_with_the_discovery_server_and_small_datagrams(tmp_path, weights):
    """The slow-link recipe from a cold start (docs/multihost.md, "Datagrams within the
    MTU"): the link shaped before any node starts, every node a client of the discovery
    server, Fast DDS's datagrams capped at 1400 B, the loop capped at 20x real time. With
    Fast DDS's default 64 kB datagrams the driver matched nothing in 120 s in every run."""
    res = _run(tmp_path, weights, "--seed", "2", "--shape-from-start", "--discovery", "server",
               "--max-msg-size", "1400", "--max-real-time-factor", "20",
               "--discover-timeout", "120")
    assert res["ready_after"] is not None
    assert res["link"]["dropped"]["in"] > 0, res["link"]       # the link did lose packets
    assert not any(res["ip_fragments"].values()), res["ip_fragments"]


@pytest.mark.parametrize("option, value, expected", [
    *[("--max-real-time-factor", v, "must be a number >= 0 (0 = no cap)")
      for v in ("-1", "nan", "inf")],
    *[("--discover-timeout", v, "must be a number of seconds > 0")
      for v in ("0", "-5", "nan", "inf")],
    *[("--max-msg-size", v, "must be 0 (Fast DDS's default) or 576..65500 bytes")
      for v in ("100", "70000", "-1")],
])
def test_a_bad_setting_is_one_line_naming_it(option, value, expected):
    r = subprocess.run([sys.executable, str(SCRIPT), option, value],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "Traceback" not in r.stderr, r.stderr
    got = float(value) if option != "--max-msg-size" else int(value)
    assert r.stderr.strip().splitlines() == [f"lossy_link: {option} {expected}, got {got}"], \
        r.stderr
