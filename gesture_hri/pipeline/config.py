"""The node graph of scripts/run_pipeline.sh: params/pipeline.yaml, validated, and each node's command line."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from gesture_hri.data.locate import REPO_ROOT

DEFAULT_PIPELINE = REPO_ROOT / "params" / "pipeline.yaml"


class PipelineConfigError(ValueError):
    """params/pipeline.yaml (or the file given) is malformed: the message names the file and the field."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: its executable name, parameter file and the topics it must match."""

    name: str
    params: Path | None = None
    models: bool = False
    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()

    def command(self, models_dir: str | Path | None = None, overrides: dict | None = None) -> list[str]:
        """``gesture-hri run NAME --ros-args [--params-file FILE] [-p models_dir:=DIR] [-p k:=v ...]``."""
        cmd = ["gesture-hri", "run", self.name, "--ros-args"]
        if self.params is not None:
            cmd += ["--params-file", str(self.params)]
        if self.models and models_dir is not None:
            cmd += ["-p", f"models_dir:={models_dir}"]
        for key, value in (overrides or {}).items():
            cmd += ["-p", f"{key}:={value}"]
        return cmd


@dataclass(frozen=True)
class PipelineConfig:
    """The graph's nodes (started in order) and the two drivers (started last)."""

    nodes: tuple[NodeSpec, ...]
    drivers: tuple[NodeSpec, ...]
    source: str = ""
    root: Path = field(default=REPO_ROOT)
    operator: NodeSpec | None = None  # the simulated operator, in place of the drivers (run_pipeline.sh --operator)

    def without_recognition(self) -> "PipelineConfig":
        """The graph for perfect recognition: without the nodes that feed /gesture/decision (the operator
        publishes the decisions itself)."""
        upstream, topics = set(), {"/gesture/decision"}
        while True:
            more = {s.name for s in self.nodes if set(s.publishes) & topics} - upstream
            if not more:
                break
            upstream |= more
            topics |= {t for s in self.nodes if s.name in more for t in s.subscribes}
        operator = self.operator
        if operator is not None:
            operator = NodeSpec(operator.name, operator.params, operator.models,
                                tuple(dict.fromkeys(operator.publishes + ("/gesture/decision",))), operator.subscribes)
        return PipelineConfig(tuple(s for s in self.nodes if s.name not in upstream), self.drivers, self.source,
                              self.root, operator)

    def node(self, name: str) -> NodeSpec:
        for spec in self.nodes + self.drivers + ((self.operator,) if self.operator else ()):
            if spec.name == name:
                return spec
        raise KeyError(f"{self.source}: no node {name!r}")

    def expected_endpoints(self, include_drivers: bool = False) -> list[tuple[str, str, str]]:
        """(node, "pub" or "sub", topic) for every endpoint that must be matched before the replay starts."""
        specs = self.nodes + (self.drivers if include_drivers else ())
        return [(s.name, "pub", t) for s in specs for t in s.publishes] + \
               [(s.name, "sub", t) for s in specs for t in s.subscribes]


def _topics(value, where: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if not isinstance(value, list) or not all(isinstance(t, str) and t.startswith("/") for t in value):
        raise PipelineConfigError(f"{where}: expected a list of absolute topic names, got {value!r}")
    return tuple(value)


def _node(entry, where: str, root: Path, known: set[str]) -> NodeSpec:
    if not isinstance(entry, dict):
        raise PipelineConfigError(f"{where}: expected a mapping with 'name', got {entry!r}")
    unknown = set(entry) - {"name", "params", "models", "publishes", "subscribes"}
    if unknown:
        raise PipelineConfigError(f"{where}: unknown field(s) {sorted(unknown)}")
    name = entry.get("name")
    if name not in known:
        raise PipelineConfigError(f"{where}.name: {name!r} is not a node of gesture_hri (known: {sorted(known)})")
    params = entry.get("params")
    if params is not None:
        path = Path(params)
        path = path if path.is_absolute() else root / path
        if not path.is_file():
            raise PipelineConfigError(f"{where}.params: parameter file {path} not found")
        params = path
    models = entry.get("models", False)
    if not isinstance(models, bool):
        raise PipelineConfigError(f"{where}.models: expected true or false, got {models!r}")
    return NodeSpec(name, params, models, _topics(entry.get("publishes"), f"{where}.publishes"),
                    _topics(entry.get("subscribes"), f"{where}.subscribes"))


def load_pipeline(path: str | Path | None = None, root: str | Path = REPO_ROOT) -> PipelineConfig:
    """Read and validate a pipeline file (default params/pipeline.yaml); parameter files resolve against ``root``."""
    from gesture_hri.nodes import NODES

    path = Path(path) if path is not None else DEFAULT_PIPELINE
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise PipelineConfigError(f"{path}: cannot read pipeline file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise PipelineConfigError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("nodes"), list) or not data["nodes"]:
        raise PipelineConfigError(f"{path}: expected a mapping with a non-empty 'nodes' list")
    unknown = set(data) - {"nodes", "drivers", "operator"}
    if unknown:
        raise PipelineConfigError(f"{path}: unknown field(s) {sorted(unknown)}")
    root = Path(root)
    known = set(NODES)
    nodes = tuple(_node(e, f"{path.name}: nodes[{i}]", root, known) for i, e in enumerate(data["nodes"]))
    drivers = tuple(_node(e, f"{path.name}: drivers[{i}]", root, known)
                    for i, e in enumerate(data.get("drivers") or []))
    operator = _node(data["operator"], f"{path.name}: operator", root, known) if data.get("operator") else None
    names = [s.name for s in nodes + drivers]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise PipelineConfigError(f"{path}: node(s) listed twice: {duplicates}")
    return PipelineConfig(nodes, drivers, str(path), root, operator)
