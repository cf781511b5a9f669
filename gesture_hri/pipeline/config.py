"""The node graph of scripts/run_pipeline.sh: params/pipeline.yaml, validated, and each node's command line."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from gesture_hri.data.locate import REPO_ROOT
from gesture_hri.yaml_file import read_yaml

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
        """``gesture-hri run NAME --ros-args [--params-file FILE] [-p models_dir:=DIR] [-p k:=v ...]``;
        ``overrides``: ``{node: {name: value}}``, this node's apply."""
        return ["gesture-hri", "run", self.name, "--ros-args",
                *self.ros_args(models_dir, (overrides or {}).get(self.name))]

    def ros_args(self, models_dir=None, overrides: dict | None = None, prefix: str = "") -> list[str]:
        """Its ``--params-file`` and ``-p`` arguments; with ``prefix`` ``NODE:``, ``-p`` applies to this node only."""
        args = []
        if self.params is not None:
            args += ["--params-file", str(self.params)]
        if self.models and models_dir is not None:
            args += ["-p", f"{prefix}models_dir:={models_dir}"]
        for key, value in (overrides or {}).items():
            args += ["-p", f"{prefix}{key}:={value}"]
        return args


@dataclass(frozen=True)
class GroupSpec:
    """Nodes that run in one process (``gesture-hri run-group``) when the pipeline runs composed."""

    name: str
    nodes: tuple[NodeSpec, ...]
    intra_process: bool = False  # messages between its nodes handed over in the process (run-group --intra-process)

    def command(self, models_dir: str | Path | None = None, overrides: dict | None = None) -> list[str]:
        """``gesture-hri run-group --name NAME [--intra-process] NODE... --ros-args`` + every node's arguments,
        ``-p`` per node; ``overrides``: ``{node: {name: value}}``."""
        cmd = ["gesture-hri", "run-group", "--name", self.name, *(["--intra-process"] if self.intra_process else []),
               *(s.name for s in self.nodes), "--ros-args"]
        for spec in self.nodes:
            cmd += spec.ros_args(models_dir, (overrides or {}).get(spec.name), prefix=f"{spec.name}:")
        return cmd


@dataclass(frozen=True)
class PipelineConfig:
    """The graph's nodes (started in order), the two drivers (started last) and the composed groups."""

    nodes: tuple[NodeSpec, ...]
    drivers: tuple[NodeSpec, ...]
    source: str = ""
    root: Path = field(default=REPO_ROOT)
    groups: tuple[GroupSpec, ...] = ()
    operator: NodeSpec | None = None  # the simulated operator, in place of the drivers (run_pipeline.sh --operator)

    def processes(self, composed: bool = False) -> list[NodeSpec | GroupSpec]:
        """What to start, in order: every node, or (composed) each group in place of its first node and
        the nodes of no group."""
        if not composed:
            return list(self.nodes)
        out = []
        for spec in self.nodes:
            group = next((g for g in self.groups if spec in g.nodes), None)
            if group is None:
                out.append(spec)
            elif group not in out:
                out.append(group)
        return out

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
        nodes = tuple(s for s in self.nodes if s.name not in upstream)
        groups = tuple(GroupSpec(g.name, tuple(s for s in g.nodes if s in nodes), g.intra_process)
                       for g in self.groups)
        return PipelineConfig(nodes, self.drivers, self.source, self.root, tuple(g for g in groups if g.nodes),
                              operator)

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
    data = read_yaml(path, PipelineConfigError, "pipeline file")
    if not isinstance(data, dict) or not isinstance(data.get("nodes"), list) or not data["nodes"]:
        raise PipelineConfigError(f"{path}: expected a mapping with a non-empty 'nodes' list")
    unknown = set(data) - {"nodes", "drivers", "groups", "operator"}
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
    return PipelineConfig(nodes, drivers, str(path), root, _groups(data.get("groups"), path.name, nodes),
                          operator)


def _groups(value, where: str, nodes: tuple[NodeSpec, ...]) -> tuple[GroupSpec, ...]:
    if value is None:
        return ()
    if not isinstance(value, dict):
        raise PipelineConfigError(f"{where}: groups: expected a mapping GROUP: [NODE, ...] or "
                                  f"GROUP: {{nodes: [NODE, ...], intra_process: BOOL}}, got {value!r}")
    by_name = {s.name: s for s in nodes}
    groups, seen = [], {}
    for name, members in value.items():
        here = f"{where}: groups.{name}"
        intra_process = False
        if isinstance(members, dict):
            unknown = set(members) - {"nodes", "intra_process"}
            if unknown:
                raise PipelineConfigError(f"{here}: unknown field(s) {sorted(unknown)}")
            intra_process = members.get("intra_process", False)
            if not isinstance(intra_process, bool):
                raise PipelineConfigError(f"{here}.intra_process: expected true or false, got {intra_process!r}")
            members = members.get("nodes")
        if not isinstance(members, list) or not members:
            raise PipelineConfigError(f"{here}: expected a non-empty list of node names, got {members!r}")
        for member in members:
            if member not in by_name:
                raise PipelineConfigError(f"{here}: {member!r} is not one of the pipeline's nodes "
                                          f"({sorted(by_name)})")
            if member in seen:
                raise PipelineConfigError(f"{here}: {member!r} is already in group {seen[member]!r}")
            seen[member] = name
        if name in by_name:
            raise PipelineConfigError(f"{here}: a group may not have a node's name")
        groups.append(GroupSpec(str(name), tuple(by_name[m] for m in members), intra_process))
    return tuple(groups)
