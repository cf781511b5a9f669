"""Entry point of `gesture-hri`: one sub-command per module of gesture_hri.cli.

Each sub-command module exposes ``register(subparsers)`` which adds its parser and
sets ``func`` (called with the parsed arguments, returning an exit code). The
module of sub-command ``foo-bar`` is ``gesture_hri.cli.foo_bar_cmd``; only that one
is imported when it is named (fast start for ``gesture-hri run``), all of them for
``--help``.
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
    "gesture_hri.cli.train_cmd",
    "gesture_hri.cli.enroll_cmd",
    "gesture_hri.cli.evaluate_cmd",
    "gesture_hri.cli.calibrate_cmd",
    "gesture_hri.cli.param_cmd",
    "gesture_hri.cli.score_stream_cmd",
    "gesture_hri.cli.pipeline_cmd",
]


def command_module(argv) -> str | None:
    """The module of the sub-command named first in ``argv``, if it is one."""
    if argv and not argv[0].startswith("-"):
        name = f"gesture_hri.cli.{argv[0].replace('-', '_')}_cmd"
        if name in COMMAND_MODULES:
            return name
    return None


def build_parser(modules=COMMAND_MODULES) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gesture-hri", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in modules:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(subparsers)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    only = command_module(argv)
    parser = build_parser([only] if only else COMMAND_MODULES)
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
