"""Shared fixtures: DDS on loopback and a fresh ROS domain per test."""
import os

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from gesture_hri.ros.graph import NodeProcesses, Probe, fresh_domain_id  # noqa: E402


@pytest.fixture
def domain_id():
    return fresh_domain_id()


@pytest.fixture
def nodes(domain_id, tmp_path):
    procs = NodeProcesses(domain_id, tmp_path / "logs")
    yield procs
    procs.stop_all()


@pytest.fixture
def probe(domain_id):
    p = Probe(domain_id)
    yield p
    p.close()
