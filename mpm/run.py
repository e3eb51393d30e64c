"""Run one MPM case into a run directory (docs/design.md, run directory).

:func:`run_case` seeds the column, runs the C step loop from output time to output time,
and writes ``run.json``, ``series.csv``, ``final.npz``, ``snapshots/`` and, last of all,
``metrics.json`` (its presence marks a finished run). The engine knows nothing of fronts and
profiles: a harness passes ``observer`` (extra series columns at each output time, e.g. the
front) and ``finalize`` (extra metrics and files before ``metrics.json`` is written); that is
how ``collapse run`` adds the comparison quantities of :mod:`comparisons.profiles`.
"""
from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from . import checkpoint, io, vtk
from .config import GRANULAR_MODELS, PIC_VISCOSITY_NUMBER, Case, CaseError
from .grid import cell_size, grid_for_case
from .materials import stable_dt
from .particles import block, geostatic_stress
from .progress import Progress
from .rest import REST_FLOOR, REST_WINDOW, rest_state
from .solver import Simulation, SimulationError

#: The settle phase's rest: the largest grid kinetic energy of each interval below
#: SETTLE_TOLERANCE times its peak, or below mpm.rest.REST_FLOOR m g H0 (a start already in
#: balance has no peak to speak of), over mpm.rest.REST_WINDOW sqrt(H0/g).
SETTLE_TOLERANCE = 1e-7
#: The settle phase gives up after this many sqrt(H0/g) (recorded as not settled).
SETTLE_MAX = 10.0


# what mass, kinetic energy and the particle volumes are counted per (metrics.json and
# final.npz): a metre of thickness in plane strain, a radian about the axis (axisymmetric:
# multiply by 2 pi for the whole cylinder)
EXTENSIVE_PER = {"plane": "metre of thickness", "axisym": "radian"}


#: The time unit of a run without gravity (no collapse, so no sqrt(H0 / g)): the default
#: t_end is 10 and the series interval 1/20 of it, as with gravity.
ZERO_GRAVITY_TIME = 0.1


def time_scale(H0: float, gravity: float) -> float:
    """The collapse time scale sqrt(H0 / g) [s]; :data:`ZERO_GRAVITY_TIME` when g = 0."""
    return math.sqrt(H0 / gravity) if gravity > 0 else ZERO_GRAVITY_TIME


class RunDirError(ValueError):
    """The output directory holds a finished run (or is not a directory)."""


@dataclass
class Prepared:
    """Everything resolved from a case before the first step."""

    case: Case
    simulation: Simulation
    L0: float                 # seeded column width [m]
    H0: float                 # seeded column height [m]
    spacing: float            # particle spacing [m]
    t_end: float
    series_dt: float
    pic_time: float | None = None     # the resolved PIC relaxation time [s] (None: none)
    pic_viscosity: float | None = None  # its numerical viscosity h^2 / pic_time [m^2/s]

    @property
    def tau_c(self) -> float:
        return time_scale(self.H0, self.case.solver.gravity)


def energy_scale(prepared: Prepared) -> float:
    """m g H0 [J per metre or per radian], the unit of :data:`mpm.rest.REST_FLOOR` (g at
    least 1e-300, so that a run without gravity gets a floor of 0, not NaN)."""
    return (prepared.simulation.total_mass() * max(prepared.case.solver.gravity, 1e-300)
            * prepared.H0)


def blend(case: Case, h: float, dt: float, L0: float) -> tuple[float, float | None, float | None]:
    """The FLIP fraction per step, the PIC relaxation time [s] and its numerical viscosity
    [m^2/s] of ``solver.flip`` / ``pic_time`` / ``pic_viscosity`` / ``pic_viscosity_number``
    (at most one is given; none: the default of :class:`mpm.config.Solver`)."""
    sol = case.solver
    if sol.transfer != "flip" or sol.xpic_order > 0:   # APIC, XPIC: no blend
        return 1.0, None, None
    if sol.flip is not None:
        return sol.flip, None, None
    if sol.pic_time is not None:
        return math.exp(-dt / sol.pic_time), sol.pic_time, h * h / sol.pic_time
    nu = sol.pic_viscosity
    if nu is None:
        number = sol.pic_viscosity_number
        if number is not None and number > 0 and sol.gravity <= 0:
            raise CaseError("solver.pic_viscosity_number", "scales nu with sqrt(g L0) and needs "
                            "solver.gravity > 0; give solver.pic_viscosity [m^2/s] instead")
        if number is None:      # the default; without gravity (no collapse) pure FLIP
            number = PIC_VISCOSITY_NUMBER if case.material.model in GRANULAR_MODELS else 0.0
        nu = number * L0 * math.sqrt(max(sol.gravity, 0.0) * L0)
    if nu <= 0.0:
        return 1.0, None, None
    pic_time = h * h / nu
    return math.exp(-dt / pic_time), pic_time, nu


def prepare(case: Case) -> Prepared:
    """Seed the column and build the :class:`Simulation` (CaseError on bad values)."""
    grid = grid_for_case(case)
    h = cell_size(case)
    spacing = h / case.domain.particles_per_cell
    col, mat, sol = case.column, case.material, case.solver
    particles = block(0.0, 0.0, col.width, col.height, spacing, mat.density, col.geometry)
    L0 = float(np.max(particles.x[:, 0]) + 0.5 * spacing)
    H0 = float(np.max(particles.x[:, 1]) + 0.5 * spacing)
    if sol.initial_stress == "geostatic":
        particles.stress[:] = geostatic_stress(particles.x, H0, mat.density, sol.gravity,
                                               mat.poisson_ratio)
    limit = stable_dt(mat, h)
    dt = sol.dt if sol.dt is not None else sol.cfl * limit
    if dt > limit:
        raise CaseError("solver.dt", f"{dt:.4g} s exceeds the stable limit h / c_p = {limit:.4g} s "
                        f"(h = {h:g} m, c_p = {mat.p_wave_speed:.4g} m/s)")
    gate = case.gate
    gate_x = math.inf if gate.mode == "instant" else L0
    gate_speed = gate.lift_speed if gate.mode == "lift" else 0.0
    flip, pic_time, nu = blend(case, h, dt, L0)
    tau_c = time_scale(H0, sol.gravity)
    xpic_every = 1 if sol.xpic_interval is None else max(1, round(sol.xpic_interval * tau_c / dt))
    sim = Simulation(grid, particles, mat, dt=dt, transfer=sol.transfer, flip=flip, gravity=sol.gravity,
                     base=case.base.condition, base_friction=case.base.friction, gate_x=gate_x,
                     gate_speed=gate_speed, damping=sol.damping, threads=sol.threads,
                     sort_every=sol.sort_every, pressure=sol.pressure,
                     step_order=sol.step_order, xpic_order=sol.xpic_order, xpic_every=xpic_every,
                     particle_spacing=spacing, **obstacle_settings(case, grid, L0))
    t_end = sol.t_end if sol.t_end is not None else 10.0 * tau_c
    series_dt = case.output.series_dt if case.output.series_dt is not None else tau_c / 20.0
    check_times(case, dt, t_end, series_dt)
    return Prepared(case, sim, L0, H0, spacing, t_end, min(series_dt, t_end), pic_time, nu)


def obstacle_place(case: Case, grid, L0: float) -> tuple[float, float]:
    """The obstacle's face x_w (the node line nearest L0 + ``obstacle.distance``) and top y_t
    [m] (``inf``: full height); CaseError when it leaves no room in the domain."""
    ob = case.obstacle
    h = grid.h
    x_w = round((L0 + ob.distance) / h) * h
    if x_w > grid.length - 2.0 * h:
        raise CaseError("obstacle.distance", f"the face at x = {x_w:.4g} m leaves no room in the "
                        f"domain ({grid.length:.4g} m long, two cells beyond it at least); "
                        "raise domain.length or lower the distance")
    if case.gate.mode == "closed" and x_w <= L0 + 1e-9 * h:
        raise CaseError("obstacle.distance", "0 with gate.mode = \"closed\": the gate itself "
                        "holds the column there; use gate.mode = \"instant\" for a column "
                        "resting on the obstacle")
    top = math.inf if ob.height == "full" else float(ob.height)
    if top < h:
        raise CaseError("obstacle.height", f"{top:g} m is lower than one cell ({h:g} m)")
    return x_w, top


def obstacle_settings(case: Case, grid, L0: float) -> dict:
    """The :class:`Simulation` keywords of the case's obstacle ({} without one)."""
    if not case.obstacle.present:
        return {}
    x_w, top = obstacle_place(case, grid, L0)
    return {"obstacle_x": x_w, "obstacle_top": top, "obstacle_friction": case.obstacle.friction,
            "obstacle_mu": case.obstacle.coefficient}


#: series.csv columns of the obstacle: the mean force over each output interval (its impulse
#: over the interval divided by the interval; NaN at t = 0) [N per metre or per radian]
OBSTACLE_COLUMNS = ("obstacle_force_n", "obstacle_force_t", "obstacle_force_top")


def check_times(case: Case, dt: float, t_end: float, series_dt: float) -> None:
    """Refuse, before the first step, output times that the time step cannot resolve."""
    why = ("solver.dt" if case.solver.dt is not None else
           f"solver.cfl = {case.solver.cfl:g} x the stable limit")
    if t_end < dt:
        raise CaseError("solver.t_end", f"{t_end:.4g} s is shorter than one time step dt = "
                        f"{dt:.4g} s ({why}); give solver.t_end >= dt")
    if series_dt < dt:
        given = "" if case.output.series_dt is not None else " (the default sqrt(H0/g) / 20)"
        raise CaseError("output.series_dt", f"{series_dt:.4g} s{given} is shorter than the time "
                        f"step dt = {dt:.4g} s ({why}); give output.series_dt >= dt")


def settle(prepared: Prepared) -> dict:
    """Bring the column to rest under gravity behind the closed gate, before release.

    The gate stands closed at x = L0 and every nodal force is damped by Cundall's local
    non-viscous damping (``solver.settle_damping`` = alpha; Cundall 1987, the default 0.7
    of Itasca's PFC), the way a DEM column is settled before its gate opens. The damping
    force vanishes with the unbalanced force, so it leaves the equilibrium (sigma_yy =
    -rho g (H - y), K0 where elastic) as it is and only decides how fast it is reached;
    it is switched off, the particle velocities set to zero (and the hysteretic mu(I)'s
    particles set at rest) and the clock set back to
    t = 0 before the release. The phase ends by :func:`mpm.rest.rest_state` on the
    largest grid kinetic energy of each interval (SETTLE_TOLERANCE relative to its peak
    or REST_FLOOR m g H0, over REST_WINDOW sqrt(H0/g)), or after SETTLE_MAX sqrt(H0/g).

    Returns the record written to ``run.json`` (``settle``): its duration, steps, whether
    it came to rest, the last kinetic energy relative to m g H0.

    References
    ----------
    Cundall, P. A. (1987). Distinct element models of rock and soil structure. In
    Analytical and Computational Methods in Engineering Rock Mechanics, ch. 4, 129-163.
    """
    sim, case = prepared.simulation, prepared.case
    s = sim.settings
    kept = {k: s[k] for k in ("gate_x", "gate_y0", "gate_speed", "local_damping")}
    s.update(gate_x=prepared.L0, gate_y0=-math.inf, gate_speed=0.0,
             local_damping=case.solver.settle_damping)
    scale = energy_scale(prepared)
    tau_c, dt_out = prepared.tau_c, prepared.tau_c / 20.0
    t, e, rest = [0.0], [0.0], None
    try:
        while sim.t < SETTLE_MAX * tau_c:
            sim.advance(max(sim.steps_until(sim.t + dt_out), 1))
            t.append(sim.t)
            e.append(sim.ke_max)
            rest = rest_state(t, e, tau_c=tau_c, tolerance=SETTLE_TOLERANCE,
                              window=REST_WINDOW, floor=REST_FLOOR * scale)
            if rest.at_rest:
                break
    finally:
        s.update(kept)
    record = {"t": sim.t, "steps": sim.steps, "settled": bool(rest is not None and rest.at_rest),
              "kinetic_energy_last": e[-1] / scale, "local_damping": case.solver.settle_damping}
    p = sim.particles
    p.v[:] = 0.0
    p.C[:] = 0.0
    if case.material.hysteretic:
        # the settled column is a packing at rest (constitutive.h 7.): the plastic and
        # stress-free steps of the settle bring it to equilibrium, they are not a flow
        sim.p_g[:] = 0.0
    if case.material.packing_state:
        # the dilatant mu(I)'s packing state: the settled packing, whatever the settle moved
        sim.p_g[:] = case.material.settled_packing
    sim.t, sim.steps = 0.0, 0
    return record


def check_out_dir(out: Path, force: bool = False) -> None:
    """Refuse to overwrite a finished run (one with ``metrics.json``) unless ``force``."""
    if out.exists() and not out.is_dir():
        raise RunDirError(f"--out {out} exists and is not a directory")
    if (out / "metrics.json").exists() and not force:
        raise RunDirError(f"--out {out} already holds a finished run (metrics.json); "
                          "choose another directory or pass --force")


def output_times(t_end: float, series_dt: float, dt: float | None = None) -> np.ndarray:
    """Series times 0, dt, 2 dt, ... up to and including t_end; with the time step ``dt``,
    a last interval shorter than dt is merged into the one before (no repeated time)."""
    n = max(int(math.ceil(t_end / series_dt - 1e-9)), 1)
    times = np.minimum(np.arange(n + 1) * series_dt, t_end)
    if dt is not None and len(times) > 2 and times[-1] - times[-2] < dt:
        times = np.delete(times, -2)
    return times


def snapshot(sim: Simulation, t: float) -> dict:
    p = sim.particles
    return {"t": np.float64(t), "x": p.x.copy(), "v": p.v.copy(), "mass": p.mass.copy(),
            "volume": p.volume, "stress": p.stress.copy(), "F": p.F.copy()}


def run_case(case: Case, out_dir, *, observer: Callable | None = None,
             finalize: Callable | None = None, force: bool = False,
             progress: bool | None = None, resume: bool | None = None) -> dict:
    """Run ``case`` into ``out_dir``; return the metrics.

    Parameters
    ----------
    observer : callable(prepared, t) -> dict, optional
        Extra series columns computed at each output time (``front``, ``height_at_wall``).
    finalize : callable(prepared, out_dir, series) -> dict, optional
        Extra metrics (and files) computed from the finished run before ``metrics.json``.
    force : bool
        Overwrite a finished run directory.
    progress : bool, optional
        Show the progress bar (default: when stderr is a terminal).
    resume : bool, optional
        Continue from the directory's checkpoint (:mod:`mpm.checkpoint`): ``None`` (the
        default) when it holds one of this case, ``True`` insist (CheckpointError if there is
        none), ``False`` start over.
    """
    out = Path(out_dir)
    check_out_dir(out, force)
    prepared = prepare(case)
    sim = prepared.simulation
    if case.output.vtk:
        vtk.require()
    state = _resume_state(case, out, resume)
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("metrics.json", "failed.json"):
        (out / stale).unlink(missing_ok=True)
    where = {"phase": "settle" if state is None and case.solver.settle else "collapse"}
    with terminate_as_interrupt() as caught, recording_interrupt(out, case, sim, where, caught):
        return _steps(case, out, prepared, state, observer, finalize, progress, where)


def _steps(case, out, prepared, state, observer, finalize, progress, where: dict) -> dict:
    """:func:`run_case` from the settle phase to ``metrics.json``; ``where["phase"]`` follows
    the phase (the record of an interrupted run)."""
    sim = prepared.simulation
    if state is None:           # a fresh start: no snapshot of an earlier run stays beside ours
        for stale in (out / "snapshots").glob("snap_*.npz"):
            stale.unlink()
    times = output_times(prepared.t_end, prepared.series_dt, sim.dt)
    n_snap = case.output.snapshots
    snap_at = set(np.unique(np.round(np.linspace(0, len(times) - 1, n_snap)).astype(int))) if n_snap else set()
    mass0 = sim.total_mass()
    series: dict[str, list] = {"t": [], "kinetic_energy": [], "kinetic_energy_max": []}
    wall0 = time.perf_counter()
    settled, k_start, wall_before = None, 0, 0.0
    if state is not None:       # the checkpoint holds the settled state: no second settle
        checkpoint.restore(sim, state)
        series = state["series"]
        loop = state["loop"]
        settled, k_start, wall_before = loop.get("settled"), loop["k"] + 1, loop["wall_s"]
    elif case.solver.settle:
        try:
            settled = settle(prepared)
        except SimulationError as exc:
            io.write_json(out / "failed.json", {"error": f"settle: {exc}", "step": sim.steps, "t": sim.t})
            raise
    where["phase"] = "collapse"
    bar = Progress(prepared.t_end, label=f"mpm a={case.column.aspect:g}", enabled=progress)
    floor = REST_FLOOR * energy_scale(prepared)
    at_rest, rest = False, None
    if state is not None and k_start > 0:
        rest = series_rest(prepared, series, floor)
        if case.solver.stop_at_rest and rest.at_rest:   # it had come to rest: no more steps
            at_rest, k_start = True, len(times)
    every, wall_every = case.output.checkpoint_every, case.output.checkpoint_wall_s
    last_checkpoint = time.perf_counter()
    try:
        for k, t_out in enumerate(times):
            if k < k_start:
                continue
            t_before = sim.t
            sim.advance(sim.steps_until(t_out))
            ke = sim.kinetic_energy()
            series["t"].append(sim.t)
            if case.obstacle.present:   # impulse / interval: the mean force, not a sample
                span = sim.t - t_before
                for name, impulse in zip(OBSTACLE_COLUMNS, sim.obstacle_impulse):
                    series.setdefault(name, []).append(impulse / span if span > 0 else math.nan)
            series["kinetic_energy"].append(ke)
            series["kinetic_energy_max"].append(sim.ke_max if k > 0 else ke)
            if observer is not None:
                for key, value in observer(prepared, sim.t).items():
                    series.setdefault(key, []).append(value)
            if k in snap_at:
                snap = snapshot(sim, sim.t)
                io.write_run_files(out, snapshots={f"snap_{k:05d}": snap})
                if case.output.vtk:
                    vtk.mpm_snapshot(out, f"snap_{k:05d}", snap, sim.grid, sim.g_node)
            bar.update(sim.t)
            rest = series_rest(prepared, series, floor)
            due = (k in snap_at) if every is None else (every > 0 and k % every == 0)
            if wall_every is not None and time.perf_counter() - last_checkpoint >= wall_every:
                due = True
            if due:
                last_checkpoint = time.perf_counter()
                loop = {"k": k, "wall_s": wall_before + time.perf_counter() - wall0,
                        "settled": settled}
                checkpoint.save(out, case, sim, loop, series)
            if case.solver.stop_at_rest and rest.at_rest:
                at_rest = True
                break
    except SimulationError as exc:
        bar.close()
        io.write_json(out / "failed.json", {"error": str(exc), "step": sim.steps, "t": sim.t})
        raise
    except BaseException:       # an interrupt: the bar's line ends before the message
        bar.close()
        raise
    bar.close()
    wall = wall_before + time.perf_counter() - wall0
    p = sim.particles
    order = (["t"] + [k for k in series if k not in ("t", "kinetic_energy", "kinetic_energy_max")]
             + ["kinetic_energy", "kinetic_energy_max"])
    series = {k: series[k] for k in order}
    io.write_run_files(out, final=dict(x=p.x, v=p.v, mass=p.mass, volume=p.volume, stress=p.stress,
                                             F=p.F),
                       series=series, run=run_record(prepared, wall, at_rest, settled))
    metrics = {
        "engine": "mpm", "geometry": case.column.geometry,
        "aspect_ratio": prepared.H0 / prepared.L0, "L0": prepared.L0, "H0": prepared.H0,
        "n_particles": p.n, "n_steps": sim.steps, "wall_s": wall,
        # the wall time includes the settle phase, so its steps count too
        "particle_steps_per_s": (p.n * (sim.steps + (settled["steps"] if settled else 0)) / wall
                                 if wall > 0 else float("nan")),
        "mass_initial": mass0, "mass_final": sim.total_mass(),
        "extensive_per": EXTENSIVE_PER[case.column.geometry],
        "at_rest": bool(rest.at_rest) if rest is not None else False,
        "t_rest": rest.t_rest if rest is not None else float("nan"),
        "rest_definition": rest_definition(case),
    }
    if finalize is not None:
        metrics.update(finalize(prepared, out, {k: np.asarray(v) for k, v in series.items()}))
    io.write_run_files(out, metrics=metrics)
    checkpoint.remove(out)
    return metrics


class _Caught:
    """The signal :func:`terminate_as_interrupt` turned into KeyboardInterrupt (None: none)."""

    signum: int | None = None


@contextlib.contextmanager
def terminate_as_interrupt():
    """While the block runs, SIGTERM raises KeyboardInterrupt, as Ctrl-C (SIGINT) does, so
    that an MPM run ended by a process manager records it like an interrupt
    (:func:`recording_interrupt`) instead of vanishing. Python runs the handler between
    two calls into C, i.e. at the next output time (or settle interval). Only in the main
    thread, and only when SIGTERM has its default action: a caller's own handler (a
    campaign worker's, the DEM command line's) is left as it is. Yields a :class:`_Caught`."""
    caught = _Caught()
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield caught
        return

    def handler(signum, frame):
        caught.signum = signum
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, handler)
    try:
        yield caught
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def recording_interrupt(out: Path, case: Case, sim: Simulation, where: dict, caught: _Caught):
    """Write ``out/failed.json`` when the block is interrupted (KeyboardInterrupt: SIGINT,
    or SIGTERM under :func:`terminate_as_interrupt`; SystemExit) before ``metrics.json``
    exists, then re-raise. The record says where the run stopped (``where["phase"]``, t,
    step) and which checkpoint a rerun continues from: the one :func:`mpm.checkpoint.load`
    finds on disk (the interrupt may land inside a checkpoint's write), or none."""
    try:
        yield
    except (KeyboardInterrupt, SystemExit):
        if not (out / "metrics.json").exists():
            what = (signal.Signals(caught.signum).name if caught.signum is not None
                    else "SIGINT (KeyboardInterrupt)")
            saved = _kept_checkpoint(out, case)
            if saved:
                then = (f"its checkpoint at t = {saved['t']:.6g} s (step {saved['step']}) is "
                        "kept: rerun the same command (or add --resume) to continue from it")
            else:
                then = "no checkpoint was written: a rerun starts from t = 0"
            with contextlib.suppress(OSError):
                io.write_json(out / "failed.json", {
                    "error": f"interrupted by {what} in the {where['phase']} phase at t = "
                             f"{sim.t:.6g} s (step {sim.steps}); the run did not finish; {then}",
                    "interrupted": what, "phase": where["phase"], "step": sim.steps,
                    "t": sim.t, "checkpoint": saved})
        raise


def _kept_checkpoint(out: Path, case: Case) -> dict | None:
    """{t, step} of the checkpoint a resume of ``case`` would continue from (None: none)."""
    try:
        state = checkpoint.load(out, case)
    except (checkpoint.CheckpointError, OSError):
        return None
    return {"t": state["t"], "step": state["steps"]}


def _resume_state(case: Case, out: Path, resume: bool | None) -> dict | None:
    """The checkpoint to continue from (None: start from t = 0); see :func:`run_case`."""
    if resume is False or (resume is None and not checkpoint.exists(out)):
        checkpoint.remove(out)
        return None
    try:
        state = checkpoint.load(out, case, warn=_warn)
    except checkpoint.CheckpointError:
        if resume:
            raise
        _warn(f"{out}: no usable checkpoint of this case, starting from t = 0")
        checkpoint.remove(out)
        return None
    _warn(f"{out}: resuming from the checkpoint at t = {state['t']:.6g} s "
          f"(step {state['steps']})")
    return state


def _warn(message: str) -> None:
    import sys
    print(f"mpm: {message}", file=sys.stderr)


def series_rest(prepared: Prepared, series: dict, floor: float):
    """:func:`mpm.rest.rest_state` of the series so far, with the case's tolerance and
    window, the front (when the observer gives one) within a particle spacing, and the
    absolute ``floor`` [J] (REST_FLOOR times :func:`energy_scale`)."""
    sol = prepared.case.solver
    front = series.get("front")
    return rest_state(series["t"], series["kinetic_energy_max"],
                      front if front is not None and len(front) == len(series["t"]) else None,
                      tau_c=prepared.tau_c, atol=prepared.spacing, tolerance=sol.rest_tolerance,
                      window=sol.rest_window, floor=floor)


def rest_definition(case: Case) -> dict:
    """The rest criterion's parameters, as the ``stopped`` verdict reads them back."""
    sol = case.solver
    return {"tolerance": sol.rest_tolerance, "window": sol.rest_window,
            "floor_over_mgH0": REST_FLOOR, "energy": "kinetic_energy_max",
            "front_atol": "particle_spacing"}


def run_record(prepared: Prepared, wall: float, at_rest: bool, settled: dict | None = None) -> dict:
    """The resolved case and engine settings written as ``run.json``."""
    sim, case = prepared.simulation, prepared.case
    g = sim.grid
    return {
        "engine": "mpm", "package_version": io.package_version(), "git_commit": io.git_commit(),
        "case": case.to_dict(),
        "resolved": {
            "L0": prepared.L0, "H0": prepared.H0, "aspect_ratio": prepared.H0 / prepared.L0,
            "particle_spacing": prepared.spacing, "cell_size": g.h, "nodes": [g.nx, g.ny],
            "domain": [g.length, g.height], "dt": sim.dt,
            "dt_limit": stable_dt(case.material, g.h), "t_end": prepared.t_end,
            "series_dt": prepared.series_dt, "n_particles": sim.particles.n,
            "threads": sim.threads, "step_order": case.solver.step_order,
            "flip_per_step": sim.settings["flip"],
            "pic_time": prepared.pic_time, "pic_viscosity": prepared.pic_viscosity,
            "extensive_per": EXTENSIVE_PER[case.column.geometry],
        },
        "settle": settled,
        "finished": {"t": sim.t, "steps": sim.steps, "stopped_at_rest": at_rest, "wall_s": wall},
    }
