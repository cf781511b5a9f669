"""Shared fixtures: DDS on loopback and a fresh ROS domain per test."""
import os
import subprocess
from pathlib import Path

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


@pytest.fixture(scope="session")
def uc2017_dir():
    """The UC2017 data directory; tests that need the real files skip cleanly without it."""
    from gesture_hri.data.locate import DataNotFoundError, find_data_dir

    try:
        return find_data_dir()
    except DataNotFoundError as exc:
        pytest.skip(f"UC2017 data not available: {exc}")


@pytest.fixture(scope="session")
def uc2017_static(uc2017_dir):
    """The real UC2017 static set (the `_euler` file); skips without the data."""
    from gesture_hri.data.locate import static_file
    from gesture_hri.data.uc2017 import load_static

    return load_static(static_file(uc2017_dir))


@pytest.fixture(scope="session")
def static_set():
    """The UC2017 static set when found, else the seeded SYNTHETIC one (the fallback compose and train use).

    For tests of the models, which run without the real data; tests of the real files
    themselves use ``uc2017_static``.
    """
    from gesture_hri.data.locate import DataNotFoundError, find_data_dir, static_file
    from gesture_hri.data.synthetic_static import generate_static
    from gesture_hri.data.uc2017 import load_static

    try:
        return load_static(static_file(find_data_dir()))
    except DataNotFoundError:
        return generate_static(seed=0)


@pytest.fixture(scope="session")
def deployed_models_dir(tmp_path_factory):
    """Deployable models for the whole-graph tests, trained at most once per test session:
    $GESTURE_HRI_TEST_MODELS, else the repository's models if trained, else models trained here on
    clean samples (the graph is under test there; training on segmented streams has its own tests)."""
    from gesture_hri.data.sources import default_models_dir

    repo = Path(__file__).resolve().parents[1]
    explicit = os.environ.get("GESTURE_HRI_TEST_MODELS")
    path = Path(explicit) if explicit else repo / default_models_dir()
    if not (path / "deployed.json").is_file():
        path = tmp_path_factory.mktemp("deployed") / "models"
        subprocess.run([str(repo / ".venv" / "bin" / "gesture-hri"), "train", "--out", str(path), "--no-progress",
                        "--no-segmented"], check=True, cwd=repo, timeout=600)
    return path
