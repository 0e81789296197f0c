"""Domain leases: concurrent runs on one machine never share a ROS_DOMAIN_ID."""
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_a_leased_domain_is_skipped_until_released(tmp_path, monkeypatch):
    from mirrorbot_ros import domains

    monkeypatch.setenv("MIRRORBOT_DOMAIN_LOCKS", str(tmp_path))
    a = domains.lease(start=7)
    b = domains.lease(start=7)
    assert (a.domain, b.domain) == (7, 8)
    a.release()
    c = domains.lease(start=7)
    assert c.domain == 7
    held = [domains.lease(low=1, high=3) for _ in range(3)]
    assert sorted(h.domain for h in held) == [1, 2, 3]
    with pytest.raises(RuntimeError, match="every ROS domain 1..3 is leased"):
        domains.lease(low=1, high=3)


def test_scripts_lease_through_the_same_locks(tmp_path, monkeypatch):
    """scripts/_env.sh takes the one domain a test (or anyone) has not leased."""
    from mirrorbot_ros import domains

    monkeypatch.setenv("MIRRORBOT_DOMAIN_LOCKS", str(tmp_path))
    held = [domains.lease(start=d) for d in range(1, 101) if d != 42]
    env = {"MIRRORBOT_DOMAIN_LOCKS": str(tmp_path), "PATH": "/usr/bin:/bin", "HOME": "/tmp"}
    script = f"source {ROOT / 'scripts' / '_env.sh'} > /dev/null 2>&1; echo $ROS_DOMAIN_ID"
    out = subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True,
                         timeout=60)
    assert out.stdout.split()[-1] == "42", out
    for h in held:
        h.release()
