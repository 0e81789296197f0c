"""DDS across emulated hosts: a talker and two listeners in separate network namespaces.

The lab (tests/netns.py) is a private bridge with one veth per 'host'; UDPv4 only (no shared
memory), so every message below crossed a veth and the bridge. Skipped, with the reason, where
network namespaces can't be made (not root, no iproute2, no netns support).
"""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import netns
import netns_sniff

HERE = Path(__file__).resolve().parent
NODES = str(HERE / "netns_nodes.py")

_why = netns.skip_reason()
pytestmark = pytest.mark.skipif(_why is not None, reason=f"network namespaces unavailable: {_why}")


def _talk_and_listen(lab, listener_env=(None, None)):
    """Talker on host 0 (also on /mb_side), listeners on hosts 1 and 2; their parsed output."""
    talker = lab.popen(0, [sys.executable, NODES, "talker", "--side", "/mb_side"],
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    listeners = [
        lab.popen(
            h,
            [
                sys.executable, NODES, "listener", "--count", "5", "--timeout", "20", "--look-for",
                "/mb_side"
            ],
            env=e,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for h, e in zip((1, 2), listener_env)
    ]
    results = []
    for p in listeners:
        # the listener bounds itself (start-up + --timeout 20 + 3 s graph wait) and says why it
        # gave up; this outer limit only catches a hang (28 s killed a slow start in CI)
        out, err = p.communicate(timeout=60)
        got = [line[4:] for line in out.splitlines() if line.startswith("GOT ")]
        topics = next(
            (json.loads(line[7:]) for line in out.splitlines() if line.startswith("TOPICS ")), None
        )
        results.append(
            {"rc": p.returncode, "got": got, "topics": topics, "out": out, "err": err[-2000:]}
        )
    assert talker.poll() is None, f"talker died: {talker.stderr.read()[-2000:]}"
    return results


@pytest.mark.ros
def test_simple_discovery_across_hosts(tmp_path):
    """Multicast SPDP in the lab subnet (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET): B and C hear A."""
    with netns.Lab(3, "simple", log_dir=tmp_path / "ros_log") as lab:
        before = [lab.link_stats(h)["rx_bytes"] for h in (1, 2)]
        res = _talk_and_listen(lab)
        for r in res:
            assert r["rc"] == 0, r
            assert len(r["got"]) >= 5 and all(g.startswith("hello ") for g in r["got"]), r
            assert "/mb_side" in r["topics"]      # simple discovery: everyone learns every topic
        after = [lab.link_stats(h)["rx_bytes"] for h in (1, 2)]
        assert all(a > b for a, b in zip(after, before))   # it came in through the veth


@pytest.mark.ros
def test_discovery_server_across_hosts(tmp_path):
    """fast-discovery-server in its own namespace; B is a plain client, C a super client.

    Both receive A's messages. Only the super client (ROS_SUPER_CLIENT=TRUE) learns about
    /mb_side, which no one in B subscribes to: that is what `ros2 topic list` needs it for.
    """
    with netns.Lab(3, "server", log_dir=tmp_path / "ros_log") as lab:
        assert lab.server_address == f"{lab.server.ip}:{netns.DS_PORT}"
        assert lab.env()["ROS_DISCOVERY_SERVER"] == lab.server_address
        plain, sup = _talk_and_listen(
            lab, ({"ROS_SUPER_CLIENT": "FALSE"}, {"ROS_SUPER_CLIENT": "TRUE"})
        )
        for r in (plain, sup):
            assert r["rc"] == 0, r
            assert len(r["got"]) >= 5, r
        assert "/mb_side" in sup["topics"], sup
        assert "/mb_side" not in plain["topics"], plain
        assert lab.server_proc.poll() is None
        assert lab.link_stats("ds")["rx_bytes"] > 0


def test_lab_is_sealed():
    """Hosts have only lo and their veth, no default route; the bridge namespace no address;
    nothing of the lab appears in the machine's own namespace."""
    with netns.Lab(2) as lab:
        for h in lab.hosts:
            links = json.loads(subprocess.run(["ip", "-n", h.ns, "-j", "link", "show"],
                                              capture_output=True, text=True, check=True).stdout)
            assert sorted(link["ifname"] for link in links) == sorted(["lo", h.ifname])
            routes = subprocess.run(["ip", "-n", h.ns, "-4", "route", "show"],
                                    capture_output=True, text=True, check=True).stdout
            assert "default" not in routes
            assert f"{lab.subnet}" in routes and "224.0.0.0/4" in routes
        addrs = json.loads(subprocess.run(["ip", "-n", lab.bridge_ns, "-4", "-j", "addr", "show"],
                                          capture_output=True, text=True, check=True).stdout)
        assert all(a["ifname"] == "lo" for a in addrs if a.get("addr_info"))
        assert netns.list_root_interfaces() == []
        assert not any(lab.subnet.overlaps(n) for n in netns._subnets_in_use()
                       if str(n) != str(lab.subnet))


def _gone(lab_id):
    return (netns.list_namespaces(lab_id) == [] and netns.list_root_interfaces(lab_id) == []
            and not (netns.RECORDS / f"{lab_id}.json").exists())


def test_teardown_leaves_nothing():
    """After the with block (also when it raises) no namespace, interface, record or process of
    the lab remains."""
    with netns.Lab(2, "server") as lab:
        lab_id, server = lab.id, lab.server_proc
        sleeper = lab.popen(1, ["sleep", "60"])
        assert len(netns.list_namespaces(lab_id)) == 4      # br, h0, h1, ds
    assert _gone(lab_id)
    assert server.poll() is not None and sleeper.poll() is not None

    with pytest.raises(ZeroDivisionError):
        with netns.Lab(1) as lab:
            lab_id = lab.id
            lab.popen(0, ["sleep", "60"])
            1 / 0
    assert _gone(lab_id)


def _start_up(tmp_path):
    """`python tests/netns.py up 1` in the background; (process, lab id) once the lab is up."""
    p = subprocess.Popen(
        [sys.executable, str(HERE / "netns.py"), "up", "1"], stdout=subprocess.PIPE, text=True,
        start_new_session=True
    )
    line = p.stdout.readline()
    assert line.startswith("lab "), line
    lab_id = line.split()[1].rstrip(":")
    while "Ctrl-C" not in line:
        line = p.stdout.readline()
        assert line, "netns.py up ended early"
    return p, lab_id


def test_sigterm_and_stale_cleanup(tmp_path):
    """SIGTERM to an owner tears its lab down; cleanup_stale() removes a SIGKILLed owner's lab."""
    p, lab_id = _start_up(tmp_path)
    assert netns.list_namespaces(lab_id)
    os.kill(p.pid, signal.SIGTERM)
    p.wait(timeout=15)
    assert _gone(lab_id)

    p, lab_id = _start_up(tmp_path)
    assert not any(ns.startswith(lab_id) for ns in netns.cleanup_stale())   # owner alive: kept
    assert netns.list_namespaces(lab_id)
    os.kill(p.pid, signal.SIGKILL)
    p.wait(timeout=5)
    assert netns.list_namespaces(lab_id)                    # nobody tidied up ...
    removed = netns.cleanup_stale()
    assert f"{lab_id}-h0" in removed and _gone(lab_id)      # ... until the stale cleanup


@pytest.mark.ros
def test_discovery_server_does_not_separate_domains(tmp_path):
    """Observed with Fast DDS 2.14: clients of one discovery server match across ROS_DOMAIN_IDs
    (simple discovery keeps domains apart by port). One server per group, or a distinct port."""
    with netns.Lab(2, "server", log_dir=tmp_path / "ros_log") as lab:
        other = str(lab.domain_id % 100 + 1)
        lab.popen(0, [sys.executable, NODES, "talker"], stdout=subprocess.DEVNULL)
        r = lab.run(1, [sys.executable, NODES, "listener", "--count", "3", "--timeout", "20"],
                    env={"ROS_DOMAIN_ID": other}, timeout=60)
        assert r.returncode == 0 and "GOT hello" in r.stdout, (r.stdout, r.stderr[-2000:])


@pytest.mark.ros
def test_localhost_range_stays_home_unless_static_peers(tmp_path):
    """ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (what the rest of the suite uses) does not reach
    another host; with ROS_STATIC_PEERS=<the other host's ip> on both sides it does."""
    with netns.Lab(2, "simple", log_dir=tmp_path / "ros_log") as lab:
        a, b = lab.hosts
        listen = [sys.executable, NODES, "listener", "--count", "3"]
        for peers, expect in ((False, 1), (True, 0)):
            ea, eb = ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"} for _ in range(2))
            if peers:
                ea["ROS_STATIC_PEERS"], eb["ROS_STATIC_PEERS"] = b.ip, a.ip
            talker = lab.popen(
                a, [sys.executable, NODES, "talker"], env=ea, stdout=subprocess.DEVNULL
            )
            r = lab.run(b, listen + ["--timeout", "15" if peers else "5"], env=eb, timeout=50)
            netns._stop(talker)
            assert r.returncode == expect, (peers, r.stdout[-1000:], r.stderr[-2000:])


@pytest.mark.ros
@pytest.mark.parametrize("max_msg_size", [0, 1400], ids=["fast-dds-default", "1400"])
def test_max_msg_size_keeps_datagrams_within_the_mtu(tmp_path, max_msg_size):
    """Fast DDS sends datagrams of up to 64 kB; IP splits one of 6 kB into five frames, and a
    lost frame loses the datagram. ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4?max_msg_size=1400``
    makes DDS split it itself (DATA_FRAG): no IP fragment, and the messages still arrive.
    Across a link shaped from the start the discovery server matched nothing in 120 s without
    it (6 of 6 runs), and in about 5 s with it (docs/multihost.md, "Datagrams within the MTU")."""
    env = {"FASTDDS_BUILTIN_TRANSPORTS": f"UDPv4?max_msg_size={max_msg_size}"} \
        if max_msg_size else None
    with netns.Lab(2, "simple", log_dir=tmp_path / "ros_log", env=env) as lab:
        before = lab.ip_counters(0)["FragCreates"]
        lab.sniff(0, tmp_path / "sniff.jsonl")
        talker = lab.popen(0, [sys.executable, NODES, "talker", "--pad", "6000"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        heard = lab.run(1, [sys.executable, NODES, "listener", "--count", "5"], timeout=60)
        made = lab.ip_counters(0)["FragCreates"] - before
        assert talker.poll() is None, talker.stderr.read()[-2000:]
    # what crossed the talker's link, seen on its bridge port
    sent = netns_sniff.summarise(netns_sniff.read(tmp_path / "sniff.jsonl"))["from host"]
    assert heard.returncode == 0, heard.stdout[-500:] + heard.stderr[-2000:]
    got = [line[4:] for line in heard.stdout.splitlines() if line.startswith("GOT ")]
    assert len(got) >= 5 and all(len(g) == 6000 and g.startswith("hello ") for g in got)
    if max_msg_size:
        assert made == 0, made
        assert sent["split by IP"] == 0 and sent["largest"] <= max_msg_size + 8, sent
    else:
        assert made > 0, made           # here 25: five frames for each of the 5 messages
        assert sent["largest"] > 6000 and sent["split, by writer"].get("user", 0) >= 5, sent
