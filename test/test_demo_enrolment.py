"""The enrolment step of scripts/demo.sh (scripts/enroll_operator.sh): a scenario's performers enrol from a
composed guided session; the enrolled models are reused while up to date, not once the base is newer."""
import json
import os
import subprocess
from pathlib import Path

import pytest
import yaml
from enroll_fixtures import EXCLUDED_STATIC, make_data_dir, small_models
from threadpoolctl import threadpool_limits

from gesture_hri.online.enrollment_session import prompt_schedule
from gesture_hri.online.offline import scenario_variant
from gesture_hri.recognition.deployed import load_deployed
from gesture_hri.recognition.enrollment import ENROLLMENT_FILE
from gesture_hri.recognition.training import train_deployable
from gesture_hri.stream.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts" / "enroll_operator.sh"


def test_the_prompts_as_performed_by_the_breakfast_subjects_keep_the_prompt_schedule():
    breakfast = yaml.safe_load((REPO / "params/scenarios/breakfast.yaml").read_text())
    variant = scenario_variant("enrollment", subjects=breakfast["subjects"])
    assert load_scenario(variant).subjects == tuple(breakfast["subjects"])
    assert prompt_schedule(load_scenario(variant)) == prompt_schedule(load_scenario("enrollment"))


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """Small base models without subject EXCLUDED_STATIC, their data, a scenario it performs, short prompts."""
    root = tmp_path_factory.mktemp("demo_enrol")
    data = make_data_dir(root / "data")
    base = root / "base"
    with threadpool_limits(1, user_api="blas"):  # small models on clean samples only: this tests the script
        train_deployable(data, base, seed=0, progress=False, log=lambda *_: None, make_model=small_models,
                         exclude_subjects=[EXCLUDED_STATIC], segmented=False)
    scenario = root / "operator.yaml"
    scenario.write_text(yaml.safe_dump({**scenario_variant("short"), "subjects": [EXCLUDED_STATIC]}))
    # every class once (a shorter session), after an opening pose: the segmentation takes no static
    # sample before the hand first moves, so the first prompt is never matched
    prompts = scenario_variant("enrollment")
    once = [{**e, "repeat": 1} if "repeat" in e else e for e in prompts["sequence"]]
    prompts["sequence"] = [once[0], {"static": "SG24"}, *once[1:]]
    (root / "prompts.yaml").write_text(yaml.safe_dump(prompts))
    return root, data, base, scenario


def run_script(root, data, base, scenario):
    cmd = [str(SCRIPT), "--models", str(base), "--scenario", str(scenario), "--out", str(root / "enrolled"),
           "--prompts", str(root / "prompts.yaml"), "--data", str(data)]
    env = dict(os.environ, OMP_WAIT_POLICY="PASSIVE", OMP_NUM_THREADS="1")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)


def test_operator_enrols_from_a_composed_session_then_reuses_it_until_the_base_changes(setup):
    root, data, base, scenario = setup
    first = run_script(root, data, base, scenario)
    assert first.returncode == 0, first.stdout + first.stderr
    out = root / "enrolled"
    record = json.loads((out / ENROLLMENT_FILE).read_text())
    assert record["base"] == str(base.resolve())
    assert set(record["user_samples"]["static"]) == {f"SG{k}" for k in range(1, 25)}
    assert set(record["user_samples"]["dynamic"]) == {f"DG{k}" for k in range(1, 11)}
    assert sorted(record["adapted"]) == ["dg_full", "dg_online", "sg"]
    session = yaml.safe_load((root / "enrolled-session.yaml").read_text())
    assert session["subjects"] == [EXCLUDED_STATIC]  # performed by the scenario's subject
    assert load_deployed(out).sg is not None  # a complete models directory

    again = run_script(root, data, base, scenario)
    assert again.returncode == 0 and "reusing" in again.stdout, again.stdout + again.stderr
    assert json.loads((out / ENROLLMENT_FILE).read_text()) == record

    later = (out / ENROLLMENT_FILE).stat().st_mtime + 10  # the base retrained after the enrolment
    os.utime(base / "deployed.json", (later, later))
    # not reused any more: it composes a new session (here it fails at once, without the data) and the
    # enrolled models it did not replace are left as they were
    redo = run_script(root, root / "no_data", base, scenario)
    assert redo.returncode == 1 and "reusing" not in redo.stdout and "compose failed" in redo.stderr, \
        redo.stdout + redo.stderr
    assert json.loads((out / ENROLLMENT_FILE).read_text()) == record


def test_missing_base_or_arguments_are_refused(tmp_path):
    result = subprocess.run([str(SCRIPT), "--models", str(tmp_path), "--scenario", "breakfast", "--out",
                             str(tmp_path / "x")], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "no trained models" in result.stderr
    result = subprocess.run([str(SCRIPT), "--models", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "required" in result.stderr
    (tmp_path / "deployed.json").write_text("{}")  # (the script's own check; the scenario is read first)
    scenario = tmp_path / "scenario.yaml"
    scenario.write_bytes(bytes(range(128, 256)))
    result = subprocess.run([str(SCRIPT), "--models", str(tmp_path), "--scenario", str(scenario), "--out",
                             str(tmp_path / "x")], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and f"enroll_operator: {scenario}: not a text file" in result.stderr
    assert "Traceback" not in result.stderr and not (tmp_path / "x").exists()
