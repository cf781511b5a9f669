"""`gesture-hri data`: inspect, download and synthesise UC2017 data files."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gesture_hri.atomic_io import OutputInTheWay, check_replaceable
from gesture_hri.cli.arg_types import positive_float, positive_int
from gesture_hri.errors import print_error


def _counts(values: np.ndarray) -> str:
    ids, counts = np.unique(values, return_counts=True)
    return ", ".join(f"{i}: {c}" for i, c in zip(ids, counts))


def _describe(path: Path) -> str:
    from gesture_hri.data.uc2017 import file_kind, load_dynamic, load_static

    kind = file_kind(path)
    ds = load_static(path) if kind == "static" else load_dynamic(path)
    lines = [
        f"{path}",
        f"  kind: {kind}{' (SYNTHETIC)' if getattr(ds, 'synthetic', False) else ''}",
        f"  samples: {len(ds)}",
        f"  classes: {len(np.unique(ds.labels))} ({_counts(ds.labels)})",
        f"  subjects: {len(np.unique(ds.subjects))} ({_counts(ds.subjects)})",
    ]
    if kind == "dynamic":
        lines.append(f"  frames per sample: min {ds.lengths.min()}, median {int(np.median(ds.lengths))}, "
                     f"max {ds.lengths.max()}")
        if ds.description:
            lines.append(f"  description: {ds.description}")
    return "\n".join(lines)


def _info(args) -> int:
    from gesture_hri.data.locate import DataNotFoundError, find_data_dir
    from gesture_hri.data.uc2017 import UC2017Error

    try:
        if args.files:
            paths = [Path(f) for f in args.files]
        else:
            data_dir = find_data_dir(args.data)
            paths = sorted(p for p in data_dir.glob("*.h5"))
            print(f"data directory: {data_dir}")
        for path in paths:
            print(_describe(path))
    except (UC2017Error, DataNotFoundError) as exc:
        print_error(exc)
        return 1
    return 0


def _fetch(args) -> int:
    from gesture_hri.data.fetch import DEFAULT_FILES, DYNAMIC_FILES, FetchError, fetch, url_base

    names = list(args.files or DEFAULT_FILES) + (list(DYNAMIC_FILES) if args.dynamic else [])
    print(f"fetching {', '.join(names)} from {url_base(args.url_base)}")
    try:
        results = fetch(names, args.dest, args.url_base, args.allow_unverified, args.force, args.timeout)
    except FetchError as exc:
        print_error(exc)
        return 1
    for path, verified in results:
        print(f"  {path}  {'sha256 ok' if verified else 'UNVERIFIED (structure checked)'}")
    return 0


def is_synthetic_file(path: Path) -> bool:
    """Whether ``path`` is a synthetic DG10 file (one `data generate` wrote)."""
    from gesture_hri.data.uc2017 import UC2017Error, load_dynamic

    try:
        return load_dynamic(path).synthetic
    except (UC2017Error, OSError, ValueError):
        return False


def _generate(args) -> int:
    from gesture_hri.data.locate import DataNotFoundError
    from gesture_hri.data.sources import static_data
    from gesture_hri.data.synthetic import GestureConfigError, generate_dynamic, load_gesture_config
    from gesture_hri.data.uc2017 import UC2017Error, save_dynamic

    try:
        check_replaceable(args.out, is_synthetic_file, args.overwrite, "synthetic DG10 file", is_file=True)
        config = load_gesture_config(args.config)
        static_set = static_data(args.data)  # hand shapes: real SG frames, else the synthetic static set
        ds = generate_dynamic(args.subjects, args.reps, args.seed, config, static_set, args.first_subject_id)
        save_dynamic(args.out, ds)
    except (UC2017Error, DataNotFoundError, GestureConfigError, ValueError, OutputInTheWay) as exc:
        print_error(exc)
        return 1
    print(f"wrote {args.out}: {len(ds)} SYNTHETIC samples, subjects {ds.subjects.min()}..{ds.subjects.max()}, "
          f"frames {ds.lengths.min()}..{ds.lengths.max()}")
    return 0


def register(subparsers) -> None:
    """Add `data info`, `data fetch` and `data generate`."""
    parser = subparsers.add_parser("data", help="inspect, download or synthesise UC2017 data files")
    sub = parser.add_subparsers(dest="data_command", required=True)

    info = sub.add_parser("info", help="samples, classes and subjects (with counts) per file")
    info.add_argument("--data", help="UC2017 data directory (default: discovery order, see docs/data.md)")
    info.add_argument("files", nargs="*", help="files to describe (default: every .h5 of the data directory)")
    info.set_defaults(func=_info)

    fetch = sub.add_parser("fetch", help="download the public release into the user cache (SHA-256 checked)")
    fetch.add_argument("--dest", help="target directory (default: ~/.cache/gesture_hri/uc2017)")
    fetch.add_argument("--url-base", help="release URL base (default: $GESTURE_HRI_DATA_URL or GitHub)")
    fetch.add_argument("--files", nargs="+", help="manifest file names (default: licence and SG24 files)")
    fetch.add_argument("--dynamic", action="store_true", help="also fetch the DG10 files (no known hash)")
    fetch.add_argument("--allow-unverified", action="store_true",
                       help="accept files without a matching hash if they load as UC2017 files")
    fetch.add_argument("--force", action="store_true", help="download even if a verified copy exists")
    fetch.add_argument("--timeout", type=positive_float, default=30.0, help="network timeout per request (s)")
    fetch.set_defaults(func=_fetch)

    gen = sub.add_parser("generate", help="write a SYNTHETIC DG10-layout file (params/dg10_gestures.yaml)")
    gen.add_argument("--out", required=True, type=Path, help="output .h5 file")
    gen.add_argument("--overwrite", action="store_true",
                     help="replace --out if it is a synthetic file written by data generate")
    gen.add_argument("--subjects", type=positive_int, default=6, help="synthetic subjects (default 6)")
    gen.add_argument("--reps", type=positive_int, default=22, help="repetitions per class and subject (default 22)")
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("--first-subject-id", type=int, default=101)
    gen.add_argument("--config", help="gesture definitions YAML (default: params/dg10_gestures.yaml)")
    gen.add_argument("--data", help="UC2017 data directory for the hand shapes")
    gen.set_defaults(func=_generate)
