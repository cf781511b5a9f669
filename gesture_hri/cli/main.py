"""Entry point of `gesture-hri`: one sub-command per module of gesture_hri.cli.

Each sub-command module exposes ``register(subparsers)`` which adds its parser and
sets ``func`` (called with the parsed arguments, returning an exit code). The
module of sub-command ``foo-bar`` is ``gesture_hri.cli.foo_bar_cmd``; only that one
is imported when it is named (fast start for ``gesture-hri run``), all of them for
``--help``. Errors a user can fix end every sub-command with one line and exit
status 1; ``--debug`` (or GESTURE_HRI_DEBUG=1) adds the traceback (gesture_hri.errors).
"""
import argparse
import importlib
import os
import sys

from gesture_hri.errors import DEBUG_ENV, report_user_error, user_errors

# Sub-command modules, in the order `gesture-hri --help` lists them.
COMMAND_MODULES = [
    "gesture_hri.cli.run_cmd",
    "gesture_hri.cli.run_group_cmd",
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
    """The module of the sub-command named first in ``argv`` (after the global flags), if it is one."""
    first = next((arg for arg in argv if not arg.startswith("-")), None)
    if first is not None:
        name = f"gesture_hri.cli.{first.replace('-', '_')}_cmd"
        if name in COMMAND_MODULES:
            return name
    return None


def build_parser(modules=COMMAND_MODULES) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gesture-hri", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true",
                        help=f"print the traceback of errors (like {DEBUG_ENV}=1; nodes started by the command too)")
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
    if args.debug:
        os.environ[DEBUG_ENV] = "1"
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130
    except user_errors() as exc:
        return report_user_error(f"gesture-hri {args.command}", exc)


if __name__ == "__main__":
    sys.exit(main())
