"""Speed of the step loop (docs/speed.md): the plane-strain mu(I) column, quadratic
B-spline, the default blend (the PIC relaxation of solver.pic_viscosity_number), USL, at a
given particle count and thread count.

The column is the peers' (benchmarks/compare_peers.py): 0.2 m x 0.14 m in a 1.0 m x 0.15 m domain,
2 x 2 particles per cell, the cell size chosen for the particle count, with the peers'
elastic skeleton (E = 1 MPa, nu = 0.3, rho = 1600 kg/m^3; critical density 1 % below), so
that the CFL time step, and the number of steps to the peers' timing window at t = 0.02 s,
are theirs too. The mu(I) parameters are the defaults. It is released from
rest and run ``warmup`` steps, or to ``warmup_time`` seconds of simulated time (the peers time
the window after t = 0.02 s, when the column is yielding), then ``steps`` steps are timed
(median of ``repeats``). Each size
runs in a fresh process (``python -m mpm.bench``) so that its peak resident memory is its own.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import time

from .config import PRESSURES, SHAPES, STEP_ORDERS, case_from_dict
from .run import prepare

COLUMN_W, COLUMN_H, DOMAIN_L, DOMAIN_H = 0.2, 0.14, 1.0, 0.15
PEERS_E, PEERS_NU, PEERS_RHO = 1.0e6, 0.3, 1600.0      # the peers' mpm_common.py
#: The models ``collapse bench --models`` times.
BENCH_MODELS = ("mu_i", "nonlocal", "mu_i_hysteretic", "mu_i_dilatant", "mu_i_depth")
HYSTERETIC_MU_START = 0.43     # mu_i_hysteretic: 0.05 above the default mu_s (0.3819)
#: mu_i_dilatant: Pailha & Pouliquen (2009)'s K, phi_eq(I) through the column's own packing
#: (phi_c = critical_density / rho_s) with the DEM grains' measured slope, stress-free at 0.45
DILATANT = {"dilatancy": 4.09, "dilatancy_phi_slope": 0.1163, "loose_fraction": 0.45}
#: mu_i_depth: the layer-depth friction's floor with the DEM grains' h_stop law
DEPTH = {"depth_friction": "floor", "depth_friction_rise": 0.5065, "depth_friction_length": 6.18}
MATERIALS = {"mu_i_hysteretic": {"model": "mu_i", "mu_start": HYSTERETIC_MU_START},
             "mu_i_dilatant": {"model": "mu_i", **DILATANT},
             "mu_i_depth": {"model": "mu_i", **DEPTH}}


def bench_case(n_particles: float, threads: int, pressure: str = "particle",
               shape: str = "quadratic", model: str = "mu_i", step_order: str = "usl"):
    """The mu(I) column with about ``n_particles`` particles (2 x 2 per cell); ``pressure``
    is ``solver.pressure`` (the peers' codes have no pressure projection: ``particle`` is
    their algorithm), ``shape`` is ``solver.shape``, ``step_order`` ``solver.step_order``;
    ``model`` is ``material.model``
    (``nonlocal``: the same column under the nonlocal fluidity model, for its cost next to
    mu(I)'s), or ``mu_i_hysteretic``: mu(I) with the starting friction HYSTERETIC_MU_START
    (the hysteretic law's state array and branch, for their cost), or ``mu_i_dilatant``:
    the dilatant mu(I) of :data:`DILATANT` (its return, for its cost), or ``mu_i_depth``:
    the layer-depth friction of :data:`DEPTH` (its per-step depth pass)."""
    spacing = math.sqrt(COLUMN_W * COLUMN_H / n_particles)
    material = MATERIALS.get(model, {"model": model})
    return case_from_dict({
        "column": {"aspect": COLUMN_H / COLUMN_W, "width": COLUMN_W},
        "domain": {"length": DOMAIN_L, "height": DOMAIN_H, "cell_size": 2 * spacing,
                   "particles_per_cell": 2},
        "material": {"youngs_modulus": PEERS_E, "poisson_ratio": PEERS_NU, "density": PEERS_RHO,
                     "critical_density": 0.99 * PEERS_RHO, **material},
        "base": {"condition": "free-slip"},
        "solver": {"shape": shape, "threads": threads, "pressure": pressure, "step_order": step_order},
    })


def measure(n_particles: float, threads: int, steps: int | None = None, warmup: int = 20,
            repeats: int = 3, warmup_time: float | None = None, pressure: str = "particle",
            shape: str = "quadratic", model: str = "mu_i", step_order: str = "usl") -> dict:
    """Time the step loop in this process; returns one JSON-able record."""
    prepared = prepare(bench_case(n_particles, threads, pressure, shape, model, step_order))
    sim = prepared.simulation
    n = sim.particles.n
    if steps is None:                      # about 2e7 particle-steps per repeat, >= 20 steps
        steps = max(20, int(2e7 / n))
    if warmup_time is not None:
        warmup = sim.steps_until(warmup_time)
    sim.advance(warmup)
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.advance(steps)
        walls.append(time.perf_counter() - t0)
    wall = statistics.median(walls)
    state_bytes = sim.particles.nbytes_per_particle
    grid_bytes = (sim.g_node.nbytes + sim.g_work.nbytes) / n
    # the sort's workspace inside a call (mpm/src/sort.c): order, perm, a 4-double buffer per
    # particle and one count per node
    sort_bytes = (48 + 8 * sim.grid.n_nodes / n) if prepared.case.solver.sort_every > 0 else 0.0
    return {
        "particles": n, "steps": steps, "threads": threads, "warmup_steps": warmup,
        "t_start_s": round(warmup * sim.dt, 6), "wall_s": round(wall, 4),
        "particle_steps_per_s": round(n * steps / wall),
        "state_bytes_per_particle": state_bytes, "grid_bytes_per_particle": round(grid_bytes, 1),
        "sort_workspace_bytes_per_particle": round(sort_bytes, 1),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "model": model, "shape": prepared.case.solver.shape, "transfer": prepared.case.solver.transfer,
        "flip_per_step": sim.settings["flip"], "pic_viscosity": prepared.pic_viscosity,
        "step_order": prepared.case.solver.step_order,
        "pressure": prepared.case.solver.pressure,
        "cell_size": sim.grid.h, "dt_s": sim.dt, "sort_every": prepared.case.solver.sort_every,
        "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
    }


def run_bench(sizes=(1e4, 1e5, 1e6), threads=(1, 2), steps=None, stream=sys.stdout,
              warmup_time=None, pressure: str = "particle", shape: str = "quadratic",
              models=("mu_i",), step_order: str = "usl") -> list[dict]:
    """One fresh process per (size, threads); prints and returns the JSON records."""
    records = []
    for size in sizes:
        for nt, model in [(nt, model) for nt in threads for model in models]:
            cmd = [sys.executable, "-m", "mpm.bench", "--size", str(size), "--threads", str(nt),
                   "--pressure", pressure, "--shape", shape, "--model", model,
                   "--step-order", step_order]
            if steps:
                cmd += ["--steps", str(steps)]
            if warmup_time is not None:
                cmd += ["--warmup-time", str(warmup_time)]
            env = {**os.environ, "OMP_NUM_THREADS": str(nt)}
            out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
            record = json.loads(out.stdout.strip().splitlines()[-1])
            print(json.dumps(record), file=stream, flush=True)
            records.append(record)
    return records


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mpm.bench")
    parser.add_argument("--size", type=float, required=True)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--warmup-time", type=float, default=None,
                        help="simulated seconds to run before timing (default: 20 steps)")
    parser.add_argument("--pressure", choices=PRESSURES, default="particle",
                        help="solver.pressure (default particle, the solver's and the peers')")
    parser.add_argument("--shape", choices=SHAPES, default="quadratic",
                        help="solver.shape (default quadratic)")
    parser.add_argument("--model", choices=BENCH_MODELS, default="mu_i",
                        help="material.model (default mu_i)")
    parser.add_argument("--step-order", choices=STEP_ORDERS, default="usl",
                        help="solver.step_order (default usl)")
    args = parser.parse_args(argv)
    print(json.dumps(measure(args.size, args.threads, args.steps,
                             warmup_time=args.warmup_time, pressure=args.pressure,
                             shape=args.shape, model=args.model, step_order=args.step_order)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
