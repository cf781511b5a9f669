"""Reading a user's YAML file: every way it can fail is one error that names the file."""
from __future__ import annotations

from pathlib import Path

import yaml


def read_yaml(path, error: type[Exception] = ValueError, what: str = "file"):
    """The parsed contents of the YAML file ``path``; ``error`` (its message starts with the path) when it is
    missing, unreadable, no text (a binary file), or not valid YAML."""
    path = Path(path)
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise error(f"{path}: a directory, not a {what}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not a text file (a binary file? byte {exc.start} is no UTF-8)") from None
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML ({yaml_problem(exc)})") from None
    except RecursionError:
        raise error(f"{path}: not valid YAML (nested too deeply)") from None


def yaml_problem(exc: yaml.YAMLError) -> str:
    """A YAML parse error in one line: where (line, column) and what."""
    mark, problem = getattr(exc, "problem_mark", None), getattr(exc, "problem", None)
    if mark is None or problem is None:
        return " ".join(str(exc).split())
    return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
