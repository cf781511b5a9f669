"""ament_python package gesture_hri: console scripts land in lib/gesture_hri for `ros2 run`."""
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "gesture_hri"


def node_entry_points():
    """`ros2 run gesture_hri <node>` entry points, read from gesture_hri/nodes/__init__.py."""
    namespace = {}
    exec(Path("gesture_hri/nodes/__init__.py").read_text(), namespace)
    return namespace["NODES"]


def params_data_files():
    """(share/gesture_hri/<dir>, [yaml files]) for params/ and every folder below it (scenarios/, ...)."""
    folders = sorted({path.parent.as_posix() for path in Path("params").rglob("*.yaml")})
    return [(f"share/{PACKAGE}/{folder}", sorted(glob(f"{folder}/*.yaml"))) for folder in folders]


NODES = node_entry_points()

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ] + params_data_files(),
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="gesture_hri developers",
    maintainer_email="dev@gesture-hri.invalid",
    description="Online hand-gesture teleoperation of a collaborative robot (ROS 2).",
    license="MIT",
    entry_points={
        "console_scripts": [f"{name} = {target}" for name, target in NODES.items()]
        + ["gesture-hri = gesture_hri.cli.main:main"],
    },
)
