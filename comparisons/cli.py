"""``collapse``: run, compare and check granular column collapses (docs/design.md).

It parses and calls library functions; bad input exits with status 2 and one line naming
the field."""
from __future__ import annotations

import argparse
import io
import math
import signal
import sys
import threading
from pathlib import Path

from mpm.config import MODELS, SHAPES

from . import engines, figure_cli
from .case import BASES, ENGINES, GATES, GEOMETRIES

EXIT_BAD_INPUT = 2


def _run_parser(sub):
    run = sub.add_parser("run", help="run one column with one engine into a run directory")
    run.add_argument("--engine", choices=ENGINES, default="mpm")
    run.add_argument("--geometry", choices=GEOMETRIES)
    run.add_argument("--aspect", type=float, help="aspect ratio a = H0 / L0")
    run.add_argument("--width", type=float, help="column width L0 [m] (default 0.2)")
    run.add_argument("--cells-per-width", type=int, help="MPM cells across L0 (default 20)")
    run.add_argument("--base", choices=BASES)
    run.add_argument("--base-friction", type=float, help="Coulomb friction of the base")
    run.add_argument("--model", choices=MODELS)
    run.add_argument("--gate", choices=GATES)
    run.add_argument("--t-end", type=float, help="simulated time after release [s]")
    run.add_argument("--threads", type=int, help="MPM threads / DEM MPI ranks")
    run.add_argument("--preset", choices=("seed",), help="the source paper's set-up")
    run.add_argument("--case", type=Path, help="TOML case file (flags override it)")
    run.add_argument("--out", type=Path, help="run directory (default runs/<engine>-<geometry>-a<A>)")
    run.add_argument("--force", action="store_true", help="overwrite a finished run directory")
    run.add_argument("--step-order", choices=("usl", "musl", "usf"),
                     help="MPM step order (default usl)")
    run.add_argument("--shape", choices=SHAPES,
                     help="MPM shape functions (default quadratic; gimp: uGIMP; cpdi: CPDI1, plane and r-z; "
                          "docs/numerics.md)")
    run.add_argument("--cpdi-max-aspect", metavar="A",
                     help="largest aspect ratio of a CPDI particle domain, a number >= 1 or inf "
                          "(solver.cpdi_max_aspect, default 4; with --shape cpdi)")
    run.add_argument("--vtk", action="store_const", const=True,
                     help="also write the snapshots as ParaView files (needs the extra 'vtk')")
    run.add_argument("--resume", action="store_true",
                     help="continue the MPM run in --out from its checkpoint (an error if it has none)")
    run.add_argument("--binary", help="LIGGGHTS binary for --engine dem (default $LIGGGHTS_BIN or /usr/bin/liggghts)")
    run.add_argument("--dem-timeout", type=float, metavar="S",
                     help="wall-clock limit of each LIGGGHTS phase [s] (default: [dem] wall_limit, "
                          "else scaled from the phase's grain-steps)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="collapse", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    _run_parser(sub)
    figure_cli.add_parsers(sub)
    compare = sub.add_parser("compare", help="tables and figures from finished runs")
    compare.add_argument("dirs", nargs="+", type=Path)
    compare.add_argument("--out", type=Path, default=Path("comparison"))
    compare.add_argument("--format", choices=("png", "pdf", "svg"), default="png")
    compare.add_argument("--dpi", type=float, default=150.0, help="resolution (300 for print)")
    check = sub.add_parser("check", help="tolerance verdicts; exit 1 when one falls short")
    check.add_argument("dirs", nargs="+", type=Path)
    check.add_argument("--tolerances", type=Path, help="tolerances TOML (default: the shipped one)")
    bench = sub.add_parser("bench", help="speed of the MPM step loop (JSON lines)")
    bench.add_argument("--sizes", default="1e4,1e5,1e6", help="particle counts, comma separated")
    bench.add_argument("--threads", default="1,2", help="thread counts, comma separated")
    bench.add_argument("--steps", type=int, help="timed steps per size (default ~2e7 particle-steps)")
    bench.add_argument("--shape", choices=SHAPES, default="quadratic",
                       help="shape functions of the timed column (default quadratic)")
    bench.add_argument("--step-order", choices=("usl", "musl", "usf"), default="usl",
                       help="step order of the timed column (default usl)")
    bench.add_argument("--warmup-time", type=float,
                       help="simulated seconds before timing (default: 20 steps; the peers use 0.02)")
    bench.add_argument("--models", default="mu_i",
                       help="material models, comma separated: mu_i, nonlocal, mu_i_hysteretic, "
                            "mu_i_dilatant, mu_i_depth (default mu_i)")
    demo = sub.add_parser("demo", help="what `make demo` runs")
    demo.add_argument("--out", type=Path, default=Path("demo"))
    campaign = sub.add_parser("campaign", help="run a campaign file (default: the shipped one)")
    campaign.add_argument("file", nargs="?", type=Path,
                          help="campaign TOML (default: the shipped default campaign)")
    campaign.add_argument("--out", type=Path,
                          help="campaign folder (default campaigns/<campaign name>)")
    campaign.add_argument("--jobs", type=int, default=1, help="local worker processes (default 1)")
    campaign.add_argument("--scheduler", help="dask.distributed scheduler address (instead of "
                          "the local pool), e.g. tcp://host:8786")
    from dem_reference.calibrate_cli import add_parser as add_calibrate  # collapse calibrate
    add_calibrate(sub)
    return parser


def _fail(message: str, code: int = EXIT_BAD_INPUT) -> int:
    print(f"collapse: error: {message}", file=sys.stderr)
    return code


def _floats(text: str, name: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--{name} must be numbers separated by commas (got {text!r})") from None
    if not values or any(not (math.isfinite(v) and v > 0) for v in values):
        raise ValueError(f"--{name} must be finite positive numbers (got {text!r})")
    return values


MAX_THREADS = 256   # solver.threads' range (mpm.config)


def _bench_threads(text: str) -> list[int]:
    values = _floats(text, "threads")
    if any(v != int(v) or not 1 <= v <= MAX_THREADS for v in values):
        raise ValueError(f"--threads must be whole numbers from 1 to {MAX_THREADS} (got {text!r})")
    return [int(v) for v in values]


def _cpdi_aspect(text: str) -> float:
    """--cpdi-max-aspect's value: the case key's range (mpm.config.Solver), a number >= 1
    or inf."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not value >= 1.0:
        raise ValueError(f"--cpdi-max-aspect must be a number >= 1 (the largest aspect ratio of a "
                         f"CPDI particle domain) or inf (got {text!r})")
    return value


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if (args.command == "run" and args.engine == "dem"
            and threading.current_thread() is threading.main_thread()):
        signal.signal(signal.SIGTERM, _interrupt)   # so a SIGTERM ends LIGGGHTS and records
    try:
        if args.command == "run":
            if args.dem_timeout is not None and not (math.isfinite(args.dem_timeout)
                                                     and args.dem_timeout > 0):
                return _fail(f"--dem-timeout must be a finite number of seconds > 0, "
                             f"got {args.dem_timeout}")
            if args.cpdi_max_aspect is not None:
                args.cpdi_max_aspect = _cpdi_aspect(args.cpdi_max_aspect)
            out = engines.run_from_args(args)
            print(out)
            return 0
        if args.command == "bench":
            from mpm.bench import run_bench
            sizes = _floats(args.sizes, "sizes")
            if any(s < 1 or s > 1e9 for s in sizes):
                return _fail(f"--sizes must be particle counts from 1 to 1e9 (got {args.sizes!r})")
            threads = _bench_threads(args.threads)
            if args.steps is not None and args.steps < 1:
                return _fail(f"--steps must be a whole number >= 1, got {args.steps}")
            if args.warmup_time is not None and not (math.isfinite(args.warmup_time)
                                                     and args.warmup_time >= 0):
                return _fail(f"--warmup-time must be a finite number >= 0 s, got {args.warmup_time}")
            from mpm.bench import BENCH_MODELS, bench_case

            from .limits import check_mpm
            for size in sizes:                  # refuse a size that cannot fit in memory
                check_mpm(bench_case(size, max(threads), shape=args.shape), stream=io.StringIO())
            models = [m.strip() for m in args.models.split(",") if m.strip()]
            if not models or any(m not in BENCH_MODELS for m in models):
                return _fail(f"--models must be some of {', '.join(BENCH_MODELS)}, comma "
                             f"separated (got {args.models!r})")
            run_bench(sizes, threads, args.steps, warmup_time=args.warmup_time, shape=args.shape,
                      models=models, step_order=args.step_order)
            return 0
        if args.command == "check":
            from .verdicts import check_main
            return check_main(args.dirs, args.tolerances)
        if args.command == "compare":
            from .figures import compare_main
            return compare_main(args.dirs, args.out, fmt=args.format, dpi=args.dpi)
        if args.command in figure_cli.COMMANDS:
            return figure_cli.main(args)
        if args.command == "demo":
            from .demo import run_demo
            return run_demo(args.out)
        if args.command == "calibrate":
            from dem_reference.calibrate_cli import main as calibrate_main
            return calibrate_main(args, argv)
        if args.command == "campaign":
            from .campaign import campaign_main
            return campaign_main(args.file, args.out, jobs=args.jobs, scheduler=args.scheduler)
    except engines.BAD_INPUT as exc:
        return _fail(str(exc))
    except engines.RUN_FAILED as exc:
        return _fail(f"the run failed: {exc}", code=1)
    except KeyboardInterrupt:
        return _fail("interrupted; finished files are kept", code=130)
    except OSError as exc:       # e.g. an --out that cannot be written: one line, no traceback
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        return _fail(f"{exc.strerror or exc}{where}", code=EXIT_BAD_INPUT)
    return _fail(f"unknown command {args.command}")


if __name__ == "__main__":
    sys.exit(main())
