"""Outputs replaced whole or not at all: gesture_hri.atomic_io, and `train` into an existing models directory."""
import errno
import os

import pytest

from gesture_hri import atomic_io
from gesture_hri.atomic_io import OutputInTheWay, atomic_output_dir, replace_dir, write_text_atomic
from gesture_hri.cli.main import main
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.recognition import training
from gesture_hri.recognition.deployed import load_deployed
from test_train_evaluate import _tiny  # the small models of the training tests


def ours(path):
    return (path / "mine").is_file()


def tree(path):
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def test_output_dir_appears_whole_and_an_error_leaves_the_old_one(tmp_path):
    out = tmp_path / "out"
    with atomic_output_dir(out, is_ours=ours) as staged:
        staged.mkdir()
        (staged / "mine").write_text("1")
        assert not out.exists()
    assert tree(out) == {"mine": b"1"}
    with pytest.raises(KeyboardInterrupt):
        with atomic_output_dir(out, is_ours=ours, overwrite=True) as staged:
            staged.mkdir()
            (staged / "mine").write_text("2")
            raise KeyboardInterrupt
    assert tree(out) == {"mine": b"1"}
    with atomic_output_dir(out, is_ours=ours, overwrite=True) as staged:
        staged.mkdir()
        (staged / "mine").write_text("3")
    assert tree(out) == {"mine": b"3"}
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_output_dir_refuses_what_it_did_not_write(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "thesis.tex").write_text("keep")
    with pytest.raises(OutputInTheWay, match=r"out: exists and is not a directory written by gesture_hri "
                                             r"\(holds thesis.tex\)"):
        with atomic_output_dir(out, is_ours=ours, overwrite=True):
            pytest.fail("must refuse before writing")
    with pytest.raises(OutputInTheWay, match="exists already"):
        with atomic_output_dir(tmp_path, is_ours=ours):
            pass
    assert tree(out) == {"thesis.tex": b"keep"}


def test_replace_retries_when_another_writer_renames_in_between(tmp_path, monkeypatch):
    out, mine, theirs = tmp_path / "out", tmp_path / "mine", tmp_path / "theirs"
    for d, text in ((mine, "mine"), (theirs, "theirs")):
        d.mkdir()
        (d / "mine").write_text(text)
    real_rename = os.rename
    calls = []

    def racing_rename(src, dst):
        calls.append((src, dst))
        if len(calls) == 1:  # the other writer gets its output in place just before ours
            real_rename(theirs, out)
            raise OSError(errno.ENOTEMPTY, "Directory not empty")
        return real_rename(src, dst)

    monkeypatch.setattr(atomic_io.os, "rename", racing_rename)
    replace_dir(mine, out, is_ours=ours, overwrite=True, what="directory")
    assert tree(out) == {"mine": b"mine"}  # the last rename wins, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_killed_writers_temporary_sibling_is_removed_by_the_next_write(tmp_path):
    import subprocess
    import sys

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    dead_pid = int(dead.stdout)  # a process that has exited (a writer killed with -9 leaves the same)
    out = tmp_path / "bag"
    stale = tmp_path / f".bag.tmp-{dead_pid}-0123abcd"
    live = tmp_path / f".bag.tmp-{os.getppid()}-89abcdef"  # a writer still running: not ours to remove
    backup = tmp_path / f".bag.old-{dead_pid}-0123abcd"  # the old output moved aside: never removed
    other = tmp_path / f".bags.tmp-{dead_pid}-0123abcd"  # another output's
    for d in (stale, live, backup, other):
        (d / "bag").mkdir(parents=True)
    with atomic_output_dir(out, is_ours=lambda p: True) as staged:
        staged.mkdir()
    assert out.is_dir() and not stale.exists()
    assert live.exists() and backup.exists() and other.exists()


def test_write_text_atomic_replaces_the_file_whole(tmp_path):
    path = tmp_path / "summary.txt"
    path.write_text("old")
    write_text_atomic(path, "new")
    assert path.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["summary.txt"]


@pytest.fixture
def small_training(monkeypatch):
    monkeypatch.setattr(training, "make_deployable", _tiny)
    monkeypatch.setattr(training, "synthetic_dynamic_training_set",
                        lambda seed, static_set: generate_dynamic(n_subjects=2, reps_per_class=4, seed=seed,
                                                                  static_set=static_set))


def _train(out, seed):
    return training.train_deployable(None, out, seed=seed, online="rocket", progress=False, log=lambda *a: None,
                                     segmented=False)


def test_train_interrupted_keeps_the_old_models_whole(tmp_path, monkeypatch, small_training):
    out = tmp_path / "models"
    _train(out, seed=0)
    before = tree(out)

    def interrupted_at_dg(role, seed=0, online="rocket"):
        if role == "dg_online":
            raise KeyboardInterrupt  # Ctrl-C after the new SG model is trained
        return _tiny(role, seed, online)

    monkeypatch.setattr(training, "make_deployable", interrupted_at_dg)
    with pytest.raises(KeyboardInterrupt):
        _train(out, seed=1)
    assert tree(out) == before

    def interrupted_while_saving(out_dir):
        raise KeyboardInterrupt

    monkeypatch.setattr(training, "make_deployable", _tiny)
    monkeypatch.setattr(training, "write_index", interrupted_while_saving)
    with pytest.raises(KeyboardInterrupt):
        _train(out, seed=1)
    assert tree(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["models"]
    assert load_deployed(out).sg is not None


def test_train_replaces_its_own_models_and_refuses_any_other_directory(tmp_path, small_training, capsys):
    out = tmp_path / "models"
    _train(out, seed=0)
    _train(out, seed=1)
    assert training.is_models_dir(out)
    assert '"seed": 1' in (out / "sg" / "model.json").read_text()
    other = tmp_path / "results"
    other.mkdir()
    (other / "table.csv").write_text("keep")
    assert main(["train", "--out", str(other), "--no-progress"]) == 2
    assert "is not a models directory written by gesture_hri (holds table.csv)" in capsys.readouterr().err
    assert tree(other) == {"table.csv": b"keep"}
