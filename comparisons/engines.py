"""One column case, two engines: map a case (TOML sections plus command-line flags) through
the column case of :mod:`comparisons.case` onto the MPM :class:`mpm.Case` and the DEM
:class:`dem_reference.DemConfig`, run it, and write the common run directory with
:mod:`comparisons.finish`.

The shared sections are checked once, by the column case; the MPM case is built from them
plus ``[material]`` and ``[solver]``, the DEM config from them plus ``[dem]`` (and the run
control ``solver.t_end`` / ``solver.threads``): a DEM case never passes through the MPM's
configuration. When ``[dem]`` names no grain diameter, the grains are sized so that
``DEFAULT_GRAINS_ACROSS`` of them span L0.
"""
from __future__ import annotations

import copy
import json
import tomllib
from pathlib import Path

import mpm
from dem_reference import LiggghtsError, LiggghtsNotFound, config_from_case_dict, run_key, simulate_dem
from dem_reference.run import DEFAULT_GRAINS_ACROSS  # >= 20 grains across L0 (issue 4)
from dem_reference.runner import find_binary

from . import case as column
from . import finish, limits, outdir
from .case import ColumnCase, column_case, mpm_sections

BAD_INPUT = (ValueError, FileExistsError, LiggghtsNotFound, FileNotFoundError)  # not TypeError: a bug, not input
RUN_FAILED = (mpm.SimulationError, LiggghtsError)

# flag -> (section, key)
FLAGS = {
    "geometry": ("column", "geometry"), "aspect": ("column", "aspect"),
    "width": ("column", "width"), "cells_per_width": ("domain", "cells_per_width"),
    "base": ("base", "condition"), "base_friction": ("base", "friction"),
    "model": ("material", "model"), "gate": ("gate", "mode"), "t_end": ("solver", "t_end"),
    "threads": ("solver", "threads"),
    "step_order": ("solver", "step_order"), "vtk": ("output", "vtk"),
    "shape": ("solver", "shape"), "cpdi_max_aspect": ("solver", "cpdi_max_aspect"),
}


def read_case_file(path: Path | None) -> dict:
    if path is None:
        return {}
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"--case: file {path} does not exist") from None
    except IsADirectoryError:
        raise ValueError(f"--case: {path} is a directory, not a TOML case file") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"--case: {path} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise ValueError(f"--case: cannot read {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"--case: {path} is not valid TOML: {exc}") from None
    for section, values in data.items():
        if not isinstance(values, dict):
            raise ValueError(f"--case: {section} = {values!r} must be a table ([{section}] "
                             "with key = value lines)")
    return data


def sections_from_args(args) -> dict:
    """The case file's sections with the flags given on the command line laid over them."""
    data = copy.deepcopy(read_case_file(getattr(args, "case", None)))
    for flag, (section, key) in FLAGS.items():
        value = getattr(args, flag, None)
        if value is not None:
            data.setdefault(section, {})[key] = value
    if data.get("base", {}).get("condition") == "coulomb" and "friction" not in data["base"]:
        raise ValueError("--base-friction: a coulomb base needs its friction coefficient")
    return data


def _as_column_case(case, preset: str | None = None) -> ColumnCase:
    """A :class:`ColumnCase` from one, or from TOML-style sections (with a preset's
    column, domain, base and gate as their defaults)."""
    if isinstance(case, ColumnCase):
        return case
    if preset is None:
        return column_case(case)
    data = {name: dict(values) if isinstance(values, dict) else values for name, values in case.items()}
    aspect = data.get("column", {}).pop("aspect", 0.7)
    shared = mpm.PRESETS[preset](aspect).to_dict()
    base = {name: shared[name] for name in ("column", "domain", "base", "gate", "output")}
    return column_case(data, base=base, preset=preset)


def mpm_case(data, preset: str | None = None) -> mpm.Case:
    """The resolved MPM case of a column case (or of its sections; ``[dem]`` is left out)."""
    case = _as_column_case(data, preset)
    sections = mpm_sections(case)
    if case.preset is not None:
        return mpm.case_from_dict(sections, base=mpm.PRESETS[case.preset](case.aspect))
    return mpm.case_from_dict(sections)


def dem_sections(data, preset: str | None = None) -> dict:
    """The DEM sections of the same column (:func:`comparisons.case.dem_sections` with
    ``DEFAULT_GRAINS_ACROSS`` grains across L0 unless ``[dem]`` sets the diameter)."""
    return column.dem_sections(_as_column_case(data, preset), DEFAULT_GRAINS_ACROSS)


def dem_config(data, preset: str | None = None):
    """The :class:`dem_reference.DemConfig` of the column, and the sections it came from.

    ``solver.threads`` > 1 becomes that many MPI ranks (unless ``[dem] mpi_ranks`` is set).
    The sections (what ``run.json`` records as the case) carry the ``[obstacle]`` when there
    is one, as :func:`run_dem_case` writes them, so that a campaign keeps a finished DEM wall
    run instead of rerunning it as "another case".
    """
    case = _as_column_case(data, preset)
    sections = dem_sections(case)
    config_sections = copy.deepcopy(sections)
    if case.threads > 1:
        config_sections["dem"].setdefault("mpi_ranks", case.threads)
    if case.obstacle.get("distance") is not None:
        sections = {**sections, "obstacle": dict(case.obstacle)}
    try:
        config = config_from_case_dict(config_sections)
    except ValueError as exc:     # the DEM's dump interval came from the case's series interval
        prefix = "dem.dump_interval: "
        if (str(exc).startswith(prefix) and "dump_interval" not in case.dem
                and case.output.get("series_dt") is not None):
            raise ValueError("output.series_dt (the DEM's snapshot interval): "
                             + str(exc)[len(prefix):]) from None
        raise
    return config, sections


def default_out(engine: str, case: ColumnCase) -> Path:
    """``runs/<engine>-<geometry>-a<A>[-seed]``."""
    tag = f"{engine}-{case.geometry}-a{case.aspect:g}"
    return Path("runs") / (tag + ("-seed" if case.preset else ""))


def run_mpm(case: mpm.Case, out: Path, *, force: bool = False, progress=None,
            resume: bool | None = None) -> dict:
    """An MPM run with the harness's series columns, profile and metrics (``resume``: see
    :func:`mpm.run_case`)."""
    limits.check_mpm(case)           # refuses what cannot fit in memory, notes a long run
    started = outdir.Started()

    def observer(prepared, t):       # first called once the case is validated, before a write
        if not started:
            started.set()
            if not (Path(out) / "checkpoint.npz").exists():
                outdir.clear(out)    # a forced run starts from a clean set of its own files
        return finish.mpm_observer(prepared, t)

    with outdir.recording_failure(out, started=started):
        return mpm.run_case(case, out, observer=observer, finalize=finish.mpm_finalize,
                            force=force, progress=progress, resume=resume)


def run_dem_case(data, out: Path, *, force: bool = False, binary=None, cache_dir=None,
                 timeout: float | None = None, preset: str | None = None) -> dict:
    """The DEM run of a column case (or of its sections) into the common run directory.

    LIGGGHTS runs (or its phases are reused from the cache) and hands back its raw result;
    :func:`comparisons.finish.write_dem_run` writes the run directory from it. A finished
    directory of the same DEM run is left as it is; one of another run is refused unless
    ``force``. ``cache_dir`` and ``timeout`` go to :func:`dem_reference.simulate_dem`.
    Returns the metrics.
    """
    config, sections = dem_config(data, preset)
    binary = find_binary(binary)     # a missing LIGGGHTS is bad input: found before any write
    limits.check_dem(config)
    column_case_ = _as_column_case(data, preset)
    vtk = column_case_.output.get("vtk", False)
    if vtk:
        mpm.vtk.require()
    obstacle, plan = _dem_obstacle(column_case_, config, binary)
    if obstacle is not None:
        sections = {**sections, "obstacle": dict(obstacle)}
    key = plan["collapse_key"] if plan is not None else run_key(config, binary)
    existing = finish.finished_dem_key(Path(out))
    if existing is not None and not force:
        if existing != key:
            raise FileExistsError(f"{out}: a finished run directory from a different case or "
                                  "binary; choose another --out or rerun with --force")
        if obstacle is not None:     # the finished directory holds the wall metrics
            return json.loads((Path(out) / "metrics.json").read_text())
        result = simulate_dem(config, binary=binary, cache_dir=cache_dir, timeout=timeout)
        return finish.dem_metrics(result, sections)
    with outdir.recording_failure(out):
        outdir.clear(out)            # a forced run starts from a clean set of its own files
        result = simulate_dem(config, force=force, binary=binary, cache_dir=cache_dir,
                              timeout=timeout, plan=plan)
        if obstacle is not None:
            _dem_obstacle_files(result)
        metrics = finish.write_dem_run(result, Path(out), sections)
        if obstacle is not None:     # wall_force.csv and the force metrics, metrics.json again
            from .wall_force import dem_wall
            metrics.update(dem_wall(result, Path(out), obstacle, column_case_.material))
            mpm.io.write_run_files(Path(out), metrics=metrics)
        if vtk:
            mpm.vtk.dem_run(out)
        return metrics


# ---- the obstacle in the DEM (dem_reference/wall.py) ----------------------------------------

def _dem_obstacle(case: ColumnCase, config, binary):
    """(the case's obstacle, the LIGGGHTS plan with its block) or (None, None) without one;
    ObstacleError (bad input) for what the DEM's wall cannot be."""
    if case.obstacle.get("distance") is None:
        return None, None
    from dem_reference.run import _plan
    from dem_reference.wall import plan_with_obstacle
    return dict(case.obstacle), plan_with_obstacle(_plan(config, binary), config, case.obstacle)


def _dem_obstacle_files(result) -> None:
    """The force file of the collapse joins the LIGGGHTS files copied into the run."""
    from dem_reference.wall import FORCE_FILE
    collapse_dir = Path(result.files["in.collapse"]).parent
    result.files[FORCE_FILE] = collapse_dir / FORCE_FILE


def run_from_args(args) -> Path:
    data = sections_from_args(args)
    case = _as_column_case(data, args.preset)
    out = args.out or default_out(args.engine, case)
    outdir.check(out, args.force)
    if args.engine == "mpm":
        resume = True if getattr(args, "resume", False) else None
        run_mpm(mpm_case(case), out, force=args.force, resume=resume)
    else:
        run_dem_case(case, out, force=args.force, binary=args.binary,
                     timeout=getattr(args, "dem_timeout", None))
    return Path(out)
