"""Round-trip latency of a std_msgs/String over DDS: across lab hosts vs within one (needs root).

    sudo .venv/bin/python scripts/netns_latency.py [--n 300]

Builds a 2-host lab (tests/netns.py) and times ping -> pong -> ping (tests/netns_nodes.py) with
ping on host 0 and pong on host 1 (veth + bridge), then both on host 0 (same namespace), each
with UDPv4 only; and both on host 0 with Fast DDS's default transports (shared memory allowed).
Prints median / p90 / max in microseconds. A report, not a test: the numbers depend on the load.
"""
import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
import netns  # noqa: E402

NODES = str(HERE.parent / "tests" / "netns_nodes.py")


def measure(lab, ping_host, pong_host, n, env=None):
    pong = lab.popen(pong_host, [sys.executable, NODES, "pong"], env=env,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        r = lab.run(ping_host, [sys.executable, NODES, "ping", "--n", str(n)], env=env, timeout=60)
    finally:
        netns._stop(pong)
    line = next((x for x in r.stdout.splitlines() if x.startswith("RTT_US ")), None)
    if line is None:
        raise RuntimeError(f"ping failed: {r.stdout[-500:]} {r.stderr[-1500:]}")
    return json.loads(line[7:])


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--n", type=int, default=300)
    a = ap.parse_args()
    if (why := netns.skip_reason()) is not None:
        sys.exit(why)
    with netns.Lab(2, "simple") as lab:
        cases = [("across namespaces (h0 -> h1), UDPv4", 0, 1, None),
                 ("same namespace (h0 -> h0), UDPv4", 0, 0, None),
                 ("same namespace (h0 -> h0), default transports (SHM)", 0, 0,
                  {"FASTDDS_BUILTIN_TRANSPORTS": "DEFAULT"})]
        for name, a_host, b_host, env in cases:
            rtt = sorted(measure(lab, a_host, b_host, a.n, env))
            p90 = rtt[int(0.9 * (len(rtt) - 1))]
            print(f"{name:<52} n={len(rtt):>4}  median {statistics.median(rtt):7.0f} us  "
                  f"p90 {p90:7.0f} us  max {rtt[-1]:7.0f} us", flush=True)


if __name__ == "__main__":
    main()
