"""Entry point of `gesture-hri`: one sub-command per module of gesture_hri.cli.

Each sub-command module exposes ``register(subparsers)`` which adds its parser and
sets ``func`` (called with the parsed arguments, returning an exit code).
"""
import argparse
import importlib
import sys

# Sub-command modules, in the order `gesture-hri --help` lists them.
COMMAND_MODULES = [
    "gesture_hri.cli.run_cmd",
    "gesture_hri.cli.data_cmd",
    "gesture_hri.cli.compose_cmd",
    "gesture_hri.cli.topic_cmd",
    "gesture_hri.cli.bag_cmd",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gesture-hri", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(subparsers)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and not getattr(args, "accepts_extra", False):
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    args.extra = extra
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
