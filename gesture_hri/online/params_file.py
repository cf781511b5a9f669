"""ROS 2 parameter files (``node: {ros__parameters: {...}}``) read and written without ROS, and the shipped ones."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import yaml

from gesture_hri.atomic_io import write_text_atomic
from gesture_hri.data.locate import REPO_ROOT
from gesture_hri.yaml_file import read_yaml


def shipped_params_file(name: str) -> Path:
    """params/<name> of the source tree, else of the install (share/gesture_hri/params under an ament prefix
    or sys.prefix), whatever the working directory."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    candidates = [REPO_ROOT / "params" / name] + [Path(p) / "share" / "gesture_hri" / "params" / name
                                                  for p in prefixes]
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(f"{name} not found; tried: {', '.join(map(str, candidates))}")


def node_keys(node: str) -> tuple[str, str]:
    """The keys of ``node``'s section in a parameter file: its name, or its fully qualified name in the root
    namespace (``/node``), as ROS reads them."""
    return node, f"/{node}"


def read_node_parameters(path, node: str) -> dict:
    """The ``ros__parameters`` of ``node`` (the section ``node:`` or ``/node:``) in the YAML file ``path``."""
    return _node_parameters(read_yaml(path, ValueError, "parameter file"), node, Path(path))


def _node_parameters(data, node: str, path: Path) -> dict:
    """``node``'s ``ros__parameters`` in ``data`` (a parameter file's contents); ValueError naming ``path``."""
    key = next((k for k in node_keys(node) if isinstance(data, dict) and k in data), node)
    try:
        params = data[key]["ros__parameters"]
    except (TypeError, KeyError):
        raise ValueError(f"{path}: expected '{node}: {{ros__parameters: ...}}'") from None
    if not isinstance(params, dict):
        raise ValueError(f"{path}: {node}.ros__parameters must be a mapping")
    return params


def check_parameters_out(path, node: str, inputs=()) -> None:
    """Raise ValueError unless ``path`` can take ``node``'s parameter file: its directory exists, it is none of
    the ``inputs`` (files the run reads), and it is absent or a parameter file of ``node`` alone already (which
    a re-run replaces; another node's section would be lost): checked before a long run, not after it."""
    path = Path(path)
    if not path.parent.is_dir():
        raise ValueError(f"{path}: no directory {path.parent} to write the parameter file into")
    for other in inputs:
        if Path(other).exists() and path.exists() and path.resolve() == Path(other).resolve():
            raise ValueError(f"{path}: is an input of this run; choose another output file")
    if path.exists() or path.is_symlink():
        try:
            data = read_yaml(path, ValueError, "parameter file")
            _node_parameters(data, node, path)
            only_this_node = len(data) == 1  # (its section found: a mapping)
        except ValueError:
            only_this_node = False
        if not only_this_node:  # (a file with other nodes' sections too would lose them)
            raise ValueError(f"{path}: exists and is not a parameter file of the {node} node alone; not replacing "
                             f"it: remove it or choose another path")


def write_node_parameters(path, node: str, params: dict, header: str = "") -> Path:
    """Write ``params`` as the ``ros__parameters`` of ``node``, after ``header`` comment lines (atomically)."""
    path = Path(path)
    comments = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    body = yaml.safe_dump({node: {"ros__parameters": params}}, sort_keys=False, default_flow_style=False)
    return write_text_atomic(path, comments + body)
