"""docs/architecture.md stays true: every node and every topic of the code is documented."""
import re
from pathlib import Path

from gesture_hri.nodes import NODES

REPO = Path(__file__).resolve().parents[1]
DOC = (REPO / "docs" / "architecture.md").read_text()


def test_every_node_is_documented():
    for name in NODES:
        assert f"`{name}`" in DOC, f"node {name} missing from docs/architecture.md"


def test_every_topic_in_the_nodes_is_documented():
    pattern = re.compile(r'create_(?:publisher|subscription)\(\s*\w+,\s*f?"([^"]+)"')
    topics = set()
    for path in (REPO / "gesture_hri" / "nodes").glob("*.py"):
        topics |= set(pattern.findall(path.read_text()))
    assert topics, "no topics found: the pattern no longer matches the node code"
    for topic in topics:
        assert not topic.startswith("/"), f"topic {topic} is absolute: node topics are relative (namespacing)"
        documented = "/" + topic.replace("{name}", "<object>")
        assert f"`{documented}`" in DOC, f"topic {topic} missing from docs/architecture.md"
