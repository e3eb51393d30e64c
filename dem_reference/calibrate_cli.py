"""``calibrate`` on the command line (``python -m dem_reference calibrate`` and
``collapse calibrate``): parse, call `calibrate.calibrate`, print the directory.

``--shear`` adds the plane shears at imposed pressure (`calibrate.ShearPlan`) to the fit.
``--deep-hstop`` adds the deeper h_stop layers (30 d re-bracketed, 40 d, 60 d:
`calibrate.deep_plan`) to the default plan; like ``--shear`` it writes its own directory.
``--check`` reruns every chute flow from nothing into ``--out`` (default a fresh directory
``calibration-check``) and exits 1 when a fitted value of the shipped calibration is not
reproduced within `calibrate.CHECK_SIGMAS` combined standard errors. Bad input exits 2.
"""
from __future__ import annotations

import json
import shlex
import sys
import tomllib
from pathlib import Path

from .calibrate import DEFAULT_DIR, ShearPlan, calibrate, compare, deep_plan
from .log import LiggghtsError
from .run import _GRAIN_KEYS
from .runner import LiggghtsNotFound


def add_parser(sub):
    cal = sub.add_parser("calibrate", help="measure the MPM's mu(I) material from the DEM grains "
                         "(steady chute flows)")
    cal.add_argument("--case", type=Path, help="TOML case file whose [dem] grains to calibrate "
                     "(default: the default grains)")
    cal.add_argument("--out", type=Path, help="calibration directory (default: the shipped "
                     f"{DEFAULT_DIR.name} for the default grains, else calibration-<case>)")
    cal.add_argument("--check", action="store_true", help="rerun from nothing and exit 1 unless "
                     "the shipped values are reproduced within their errors")
    cal.add_argument("--shear", action="store_true", help="also run the plane shears at imposed "
                     "pressure (calibrate.ShearPlan, I ~ 0.3-0.8) and fit them with the chute flows "
                     "(default --out: calibration-shear)")
    cal.add_argument("--deep-hstop", action="store_true", help="also run the deeper h_stop layers "
                     "(calibrate.DEEP_HSTOP_LAYERS: 30 d to 0.25 deg, 40 d, 60 d) and fit h_stop and mu_s "
                     "with them (default --out: calibration-deep)")
    cal.add_argument("--jobs", type=int, default=1, help="chute flows side by side (default 1)")
    cal.add_argument("--force", action="store_true", help="rerun every chute flow")
    cal.add_argument("--binary", help="LIGGGHTS binary (default $LIGGGHTS_BIN or /usr/bin/liggghts)")
    return cal


def _grains(case: Path | None):
    from .config import GrainSet
    if case is None:
        return GrainSet()
    with open(case, "rb") as fh:
        dem = tomllib.load(fh).get("dem", {})
    return GrainSet(**{k: v for k, v in dem.items() if k in _GRAIN_KEYS})


def main(args, argv=None) -> int:
    try:
        grains = _grains(args.case)
        if args.jobs < 1:
            raise ValueError(f"--jobs = {args.jobs}: must be an integer >= 1")
    except (OSError, tomllib.TOMLDecodeError, ValueError, TypeError) as exc:
        print(f"error: {args.case or 'calibrate'}: {exc}", file=sys.stderr)
        return 2
    if args.shear and args.check:
        print("error: --shear: --check reruns the shipped calibration, which has no shear points; "
              "drop one of them", file=sys.stderr)
        return 2
    if args.deep_hstop and args.check:
        print("error: --deep-hstop: --check reruns the shipped calibration, whose plan has no deeper "
              "h_stop layers; drop one of them", file=sys.stderr)
        return 2
    if args.out is not None:
        out = args.out
    elif args.shear or args.deep_hstop:
        stem = "-".join(n for n, on in (("shear", args.shear), ("deep", args.deep_hstop)) if on)
        out = Path(f"calibration-{stem}" if args.case is None else f"calibration-{stem}-{args.case.stem}")
    elif args.check:
        out = Path("calibration-check")
    elif args.case is None:
        out = DEFAULT_DIR
    else:
        out = Path(f"calibration-{args.case.stem}")
    from .config import GrainSet
    if args.check and grains != GrainSet():
        print("error: --check: compares with the shipped calibration of the default grains; "
              "the case's [dem] grains differ (drop --case, or run without --check)", file=sys.stderr)
        return 2
    if args.check and not (DEFAULT_DIR / "calibration.json").is_file():
        print(f"error: --check: no shipped calibration in {DEFAULT_DIR} to check against; "
              "make it with `collapse calibrate`", file=sys.stderr)
        return 2
    if args.check and out.resolve() == DEFAULT_DIR.resolve():
        print("error: --out: --check must not overwrite the shipped calibration", file=sys.stderr)
        return 2
    command = shlex.join(sys.argv if argv is None else ["calibrate", *argv])
    try:
        done = calibrate(grains, out, deep_plan() if args.deep_hstop else None, jobs=args.jobs,
                         binary=args.binary,
                         force=args.force or args.check, command=command,
                         shear_plan=ShearPlan() if args.shear else None,
                         progress=lambda line: print(line, file=sys.stderr, flush=True))
    except LiggghtsNotFound as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except LiggghtsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(done)
    record = json.loads((done / "calibration.json").read_text())
    if record["fit"]["error"]:
        print(f"error: {record['fit']['error']}", file=sys.stderr)
        return 1
    if args.check:
        shipped = json.loads((DEFAULT_DIR / "calibration.json").read_text())
        bad = compare(shipped, record)
        for line in bad:
            print(f"check: {line}", file=sys.stderr)
        print("check: " + ("FAILED" if bad else "the shipped calibration is reproduced"), file=sys.stderr)
        return 1 if bad else 0
    return 0
