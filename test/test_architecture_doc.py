"""docs/architecture.md stays true: every node and every topic of the code is documented."""
import re
from pathlib import Path

from gesture_hri.nodes import NODES

REPO = Path(__file__).resolve().parents[1]
DOC = (REPO / "docs" / "architecture.md").read_text()


def test_every_node_is_documented():
    for name in NODES:
        assert f"`{name}`" in DOC, f"node {name} missing from docs/architecture.md"


def test_every_topic_in_the_nodes_is_relative_and_documented():
    """Nodes name topics and services relative to their namespace; the doc lists them resolved in the root."""
    pattern = re.compile(r'create_(?:publisher|subscription|service)\(\s*\w+,\s*f?"([^"]+)"')
    names = set()
    for path in (REPO / "gesture_hri" / "nodes").glob("*.py"):
        names |= set(pattern.findall(path.read_text()))
    assert names, "no topics found: the pattern no longer matches the node code"
    absolute = sorted(name for name in names if name.startswith("/"))
    assert not absolute, f"absolute names defeat namespacing and remapping: {absolute}"
    for name in names:
        documented = "/" + name.replace("{name}", "<object>")
        assert f"`{documented}`" in DOC, f"topic {documented} missing from docs/architecture.md"
