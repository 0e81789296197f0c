"""Shared test fixtures: a ROS environment of our own for every test run."""
import os
import random

import pytest

# Loopback only, and a domain of this run's own so parallel runs don't hear each other.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
os.environ.setdefault("MPLBACKEND", "Agg")

_BASE_DOMAIN = random.Random(os.getpid()).randrange(1, 100)
_counter = {"n": 0}


@pytest.fixture
def ros_env(tmp_path):
    """Environment for child processes: loopback discovery and a fresh ROS_DOMAIN_ID per test.

    Domains 1..100 are cycled from a per-run random base, so two tests of one run never share
    a domain and two concurrent runs are unlikely to collide.
    """
    _counter["n"] += 1
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(1 + (_BASE_DOMAIN + _counter["n"]) % 100)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
    env["PYTHONUNBUFFERED"] = "1"
    return env
