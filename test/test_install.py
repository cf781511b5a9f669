"""A standard (non-editable) install works: from a built wheel, and in the ament prefix layout of `ros2 run`.

The package is built from a copy of the source tree, so nothing the editable install
of .venv provides can stand in for a module the wheel lacks. The fresh venv gets its
dependencies from .venv's site-packages (a path line and .venv's own .pth hooks, but
never the .pth of gesture_hri's editable install), and the test checks that
``gesture_hri`` is imported from the fresh install.
"""
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from gesture_hri.nodes import NODES
from gesture_hri.ros.graph import REPO

SOURCE_ITEMS = ("setup.py", "setup.cfg", "package.xml", "resource", "params", "gesture_hri")
PY = f"python{sys.version_info.major}.{sys.version_info.minor}"


def modules_under(root: Path) -> list[str]:
    """Every module of the gesture_hri package in ``root`` (a source tree or a site-packages), dotted."""
    names = []
    for path in sorted((root / "gesture_hri").rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def source_modules() -> list[str]:
    return modules_under(REPO)


def assert_installs_every_module(site: Path):
    missing = sorted(set(source_modules()) - set(modules_under(site)))
    assert not missing, f"modules missing from the install in {site}: {missing}"


def source_params() -> list[str]:
    return sorted(p.relative_to(REPO / "params").as_posix() for p in (REPO / "params").rglob("*.yaml"))


def clean_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env["PYTHONNOUSERSITE"] = "1"
    env.update(extra)
    return env


def run(cmd, cwd, env=None, timeout=300):
    done = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env or clean_env(), capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == 0, f"{' '.join(map(str, cmd))} failed (rc={done.returncode}):\n{done.stdout[-3000:]}" \
                                 f"\n{done.stderr[-3000:]}"
    return done


@pytest.fixture(scope="module")
def source_copy(tmp_path_factory) -> Path:
    """The package's source files, copied: builds leave nothing in the worktree, and see only what is tracked."""
    src = tmp_path_factory.mktemp("source")
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for item in SOURCE_ITEMS:
        path = REPO / item
        if path.is_dir():
            shutil.copytree(path, src / item, ignore=ignore)
        else:
            shutil.copy2(path, src / item)
    return src


def import_check_script(modules) -> str:
    """Python code: import every module and print the file gesture_hri came from."""
    return ("import importlib, gesture_hri\n"
            f"for name in {list(modules)!r}:\n"
            "    importlib.import_module(name)\n"
            "print(gesture_hri.__file__)\n")


@pytest.fixture(scope="module")
def wheel_venv(source_copy, tmp_path_factory) -> Path:
    """A fresh venv with the built wheel installed (no deps); dependencies come from .venv's site-packages."""
    work = tmp_path_factory.mktemp("wheel")
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
         "--disable-pip-version-check", "-w", work / "dist", source_copy], cwd=work)
    wheels = list((work / "dist").glob("gesture_hri-*.whl"))
    assert len(wheels) == 1, wheels
    venv = work / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=work)
    fresh_site = venv / "lib" / PY / "site-packages"
    deps_site = Path(sysconfig.get_paths()["purelib"])
    # a path line first (sorted before the hooks), then .venv's hooks (ROS wheels, cmeel), not the editable one
    (fresh_site / "00_project_dependencies.pth").write_text(f"{deps_site}\n")
    for pth in sorted(deps_site.glob("*.pth")):
        text = pth.read_text()
        if "gesture_hri" in pth.name or "__editable__" in pth.name or str(REPO) in text:
            continue
        (fresh_site / pth.name).write_text(text)
    run([sys.executable, "-m", "pip", "--python", venv / "bin" / "python", "install", "--no-deps", "--no-index",
         "--disable-pip-version-check", wheels[0]], cwd=work)
    return venv


def test_every_module_imports_from_the_wheel(wheel_venv, tmp_path):
    modules = source_modules()
    assert "gesture_hri.online.decision" in modules and "gesture_hri.nodes.fusion" in modules
    assert {f"gesture_hri.nodes.{name}" for name in NODES} <= set(modules)
    assert_installs_every_module(wheel_venv / "lib" / PY / "site-packages")
    done = run([wheel_venv / "bin" / "python", "-c", import_check_script(modules)], cwd=tmp_path)
    origin = Path(done.stdout.strip().splitlines()[-1]).resolve()
    assert origin.is_relative_to(wheel_venv.resolve()), f"gesture_hri came from {origin}, not the fresh install"


def test_console_script_of_the_wheel_runs(wheel_venv, tmp_path):
    script = wheel_venv / "bin" / "gesture-hri"
    assert script.is_file() and script.read_text().startswith(f"#!{wheel_venv}")
    done = run([script, "--help"], cwd=tmp_path)
    assert "usage" in done.stdout.lower() and "run" in done.stdout
    for name in NODES:  # pip puts every node's console script next to it
        assert (wheel_venv / "bin" / name).is_file(), name


def test_ament_prefix_layout_for_ros2_run(source_copy, wheel_venv, tmp_path):
    """What a non-symlink `colcon build` runs (setup.py install with setup.cfg's script dir), then the layout."""
    prefix, build = tmp_path / "install" / "gesture_hri", tmp_path / "build"
    build.mkdir()
    run([sys.executable, "setup.py", "egg_info", "--egg-base", build, "build", "--build-base", build,
         "install", "--prefix", prefix, "--record", build / "install.log", "--single-version-externally-managed"],
        cwd=source_copy)
    for name in list(NODES) + ["gesture-hri"]:
        script = prefix / "lib" / "gesture_hri" / name
        assert script.is_file() and os.access(script, os.X_OK), f"lib/gesture_hri/{name} missing"
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / "gesture_hri"
    assert marker.is_file(), "ament resource index marker missing"
    share = prefix / "share" / "gesture_hri"
    assert (share / "package.xml").read_text() == (REPO / "package.xml").read_text()
    installed = sorted(p.relative_to(share / "params").as_posix() for p in (share / "params").rglob("*.yaml"))
    assert installed == source_params() and any(p.startswith("scenarios/") for p in installed)

    site = prefix / "lib" / PY / "site-packages"
    assert_installs_every_module(site)
    python = wheel_venv / "bin" / "python"  # no editable install behind it; PYTHONPATH puts the prefix first
    env = clean_env(PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix))
    check = import_check_script(source_modules()) + (
        "from ament_index_python.packages import get_package_prefix, get_package_share_directory\n"
        "print(get_package_prefix('gesture_hri'), get_package_share_directory('gesture_hri'))\n")
    lines = run([python, "-c", check], cwd=tmp_path, env=env).stdout.strip().splitlines()
    assert Path(lines[0]).resolve().is_relative_to(site.resolve()), f"gesture_hri came from {lines[0]}"
    assert lines[1].split() == [str(prefix), str(share)]
    done = run([python, prefix / "lib" / "gesture_hri" / "gesture-hri", "--help"], cwd=tmp_path, env=env)
    assert "usage" in done.stdout.lower()
