"""Shared fixtures: DDS on loopback and a fresh ROS domain per test."""
import os
from pathlib import Path

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from gesture_hri.ros.graph import NodeProcesses, Probe, fresh_domain_id  # noqa: E402


@pytest.fixture(autouse=True)
def _ros_tests_are_marked(request, monkeypatch):
    """A test that starts nodes or a probe must be marked ``ros``: scripts/test.sh runs the unmarked
    ones at idle priority, where real-time graphs would starve."""
    if request.node.get_closest_marker("ros") is not None:
        return

    def refuse(*_, **__):
        raise RuntimeError(f"{request.node.nodeid} starts ROS nodes: mark it @pytest.mark.ros")

    monkeypatch.setattr(NodeProcesses, "start", refuse)
    monkeypatch.setattr(Probe, "__init__", refuse)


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


def graph_test_models(role, seed, online):
    """The deployed SG model (the whole-graph tests decide static gestures of trained subjects) and small,
    fast DG models of the deployed kinds (their streams hold no dynamic gesture that must be recognised)."""
    from gesture_hri.recognition.full_models import DEPLOYED_FULL_HEAD, FullGestureClassifier
    from gesture_hri.recognition.online_sequence import SequenceNetClassifier
    from gesture_hri.recognition.training import make_deployable

    if role == "sg":
        return make_deployable("sg", seed)
    if role == "dg_online":
        return SequenceNetClassifier("lstm", dense=16, hidden=16, epochs=2, lr=3e-3, seed=seed)
    return FullGestureClassifier("ci", seed=seed, **DEPLOYED_FULL_HEAD)  # the deployed head, unaugmented


@pytest.fixture(scope="session")
def deployed_models_dir(tmp_path_factory):
    """A models directory for the whole-graph tests, made at most once per test session:
    $GESTURE_HRI_TEST_MODELS, else the repository's models if trained, else models written here by
    `train_deployable` (the code of `gesture-hri train`) on clean samples with `graph_test_models`."""
    from gesture_hri.data.sources import default_models_dir
    from gesture_hri.recognition.training import train_deployable

    repo = Path(__file__).resolve().parents[1]
    explicit = os.environ.get("GESTURE_HRI_TEST_MODELS")
    path = Path(explicit) if explicit else repo / default_models_dir()
    if not (path / "deployed.json").is_file():
        path = tmp_path_factory.mktemp("deployed") / "models"
        train_deployable(None, path, seed=0, progress=False, log=lambda *_: None, make_model=graph_test_models,
                         segmented=False)
    return path
