"""The nonlocal fluidity model against mu(I) on the collapse column: runout, H_inf, the
stress-free fraction of the flowing mass and the fluidity solve's iterations, at several
resolutions (no-slip base, plane strain, USL, quadratic B-spline, 2 x 2 particles per cell).

Two set-ups:

``--setup campaign`` (the session-8 study): the default campaign's plane MPM point at
``--aspect`` (``comparisons/campaigns/default.toml``: L0 = 0.1 m, ``[material] from =
"calibration"`` with ``diameter`` = ``--diameter``, 41 snapshots, 10 sqrt(H0/g), stop at
rest), built by the harness (``engines.mpm_case`` of the campaign's own point) and changed
only as each variant says. The nonlocal runs take ``material.model = "nonlocal"`` and
``grain_diameter`` = ``--diameter`` (the calibration's ``diameter`` sets xi only), A = 0.48
(Henann & Kamrin 2013's glass-bead fit, published, not measured on our grains).

``--setup sweep`` (the session-7 table): the validation sweep's column
(``comparisons.validation.sweep_case``: L0 = 0.2 m, 6 sqrt(H0/g), the glass-bead default
material, d = material.grain_diameter, or x 10 with ``--big-d``).

Variants (``--variants``, comma-separated):
  mu_i-blend       mu(I) with the default numerical viscosity (pic_viscosity_number 0.02)
  mu_i-flip        mu(I), pure FLIP (pic_viscosity_number = 0)
  ngf-capped       nonlocal, pure FLIP, the default solve (fluidity.h: tol 1e-3, at most 10)
  ngf-converged    nonlocal, pure FLIP, the solve at ``--nl-tol`` / ``--nl-maxit``
                   (default 1e-6 and 200)

The solve's stop test and cap are engine settings (``nl_tol``, ``nl_maxit`` of the settings
dict, mpm/src/mpm.h), not case keys: the script sets them by wrapping
``mpm.solver.material_settings`` for the run, and writes them with the CG counters
(``_core.fluidity_stats``: steps, iterations, the most in one step) to ``solve.json`` in the
run directory. Runout and H_inf are the harness's (``engines.run_mpm``'s metrics: the front
is the farthest point of the main mass + d/2, H_inf from the particle domains).

The stress-free fraction: at the snapshot nearest ``--t-free`` sqrt(H0/g) after release, the
mass fraction of the flowing particles (|v| > 0.05 sqrt(g L0)) whose stress is exactly zero
(the return's stress-free branch); ``dilated`` is the part of that with rho = m / V below
rho_c (the rest took the trial p <= 0 branch).

    python benchmarks/ngf_convergence.py --setup campaign --aspect 0.7 --cells 16,32 \\
        --variants ngf-capped,ngf-converged,mu_i-flip,mu_i-blend --out ngf_study

Prints one markdown row per run as it finishes, appends it as JSON to DIR/rows.jsonl, and
reuses a finished run of the same case and solve (``--force`` reruns).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import time
from pathlib import Path

import numpy as np

import mpm
import mpm.solver
from comparisons import engines, profiles
from comparisons.campaign import load_campaign, run_state
from comparisons.validation import sweep_case
from mpm import _core
from mpm import io as mpm_io

#: The DEM's numbers on the same columns (default campaign, plane slab on the glued base,
#: 20 grains across L0; benchmarks/results/dem.md "glued base" table, docs/known-limits.md):
#: runout (L_inf - L0) / L0 and H_inf / L0. Reference values, not computed here.
DEM_DEFAULT = {0.7: (0.925, 0.723), 2.7: (3.775, 1.363)}
FLOW_SPEED = 0.05   # |v| / sqrt(g L0) above which a particle counts as flowing
VARIANTS = ("mu_i-blend", "mu_i-flip", "ngf-capped", "ngf-converged")


def campaign_case(aspect: float, cells: int, model: str, number: float | None,
                  d: float, amplitude: float | None = None) -> mpm.Case:
    """The default campaign's plane MPM point at ``aspect`` with ``cells`` across L0, the
    calibration at grain size ``d``; ``model`` and the blend number as given (None: the
    default blend)."""
    points = [p for p in load_campaign().points
              if p.engine == "mpm" and p.params.get("geometry") == "plane"]
    if not points:
        raise SystemExit("the default campaign has no plane MPM point")
    sections = json.loads(json.dumps(points[0].sections))
    sections["column"]["aspect"] = aspect
    sections.setdefault("domain", {})["cells_per_width"] = cells
    sections["material"]["diameter"] = d
    record = engines.mpm_case(sections).to_dict()
    record["material"]["model"] = model
    if model == "nonlocal":
        record["material"]["grain_diameter"] = d
        if amplitude is not None:
            record["material"]["nonlocal_amplitude"] = amplitude
    if number is not None:
        record["solver"]["pic_viscosity_number"] = number
    return mpm.case_from_dict(record)


def sweep_setup_case(aspect: float, cells: int, model: str, number: float | None,
                     d: float | None) -> mpm.Case:
    base = sweep_case(aspect, cells, 1, "plane",
                      {} if number is None else {"pic_viscosity_number": number}).to_dict()
    base["material"] = {**base["material"], "model": model}
    if d is not None:
        base["material"]["grain_diameter"] = d
    base["material"].pop("calibration", None)
    return mpm.case_from_dict(base)


@contextlib.contextmanager
def solve_settings(nl_tol: float | None, nl_maxit: int | None):
    """Within the block, every Simulation built gets ``nl_tol`` / ``nl_maxit`` (None: the
    engine's default, fluidity.h)."""
    original = mpm.solver.material_settings
    extra = {k: v for k, v in (("nl_tol", nl_tol), ("nl_maxit", nl_maxit)) if v is not None}

    def wrapped(material, *args):
        return {**original(material, *args), **extra}

    mpm.solver.material_settings = wrapped
    try:
        yield
    finally:
        mpm.solver.material_settings = original


def stress_free(run_dir: Path, t_norm: float, rho_c: float, g: float) -> dict:
    """The stress-free fraction of the flowing mass at the snapshot nearest ``t_norm``
    sqrt(H0/g) after release (see the module doc); NaNs when there is no snapshot."""
    run = mpm_io.read_json(run_dir / "run.json")
    metrics = mpm_io.read_json(run_dir / "metrics.json")
    L0, H0 = metrics["L0"], metrics["H0"]
    tau = math.sqrt(H0 / g)
    snaps = sorted((run_dir / "snapshots").glob("snap_*.npz"))
    if not snaps:
        return {"t_free": math.nan, "free": math.nan, "free_dilated": math.nan}
    times = [float(np.load(s)["t"]) for s in snaps]
    t_release = float(run.get("t_release", 0.0) or 0.0)
    k = int(np.argmin([abs((t - t_release) / tau - t_norm) for t in times]))
    snap = np.load(snaps[k])
    speed = np.linalg.norm(snap["v"], axis=1)
    flowing = speed > FLOW_SPEED * math.sqrt(g * L0)
    zero = np.all(snap["stress"] == 0.0, axis=1)
    rho = snap["mass"] / snap["volume"]
    m = snap["mass"]
    m_flow = m[flowing].sum()
    if m_flow == 0.0:
        return {"t_free": (times[k] - t_release) / tau, "free": 0.0, "free_dilated": 0.0}
    free = m[flowing & zero].sum()
    dilated = m[flowing & zero & (rho < rho_c)].sum()
    return {"t_free": (times[k] - t_release) / tau, "free": free / m_flow,
            "free_dilated": dilated / free if free > 0 else 0.0}


def point_height(run_dir: Path, case: mpm.Case, height_norm: float) -> float:
    """H_inf / L0 of the final cloud read from the points (each a square of one spacing,
    ``p_F`` left out) by the harness's own :func:`comparisons.profiles.height_at_wall`: under
    pure FLIP separated particles carry nonsense F whose domains spike the surface. Checked:
    with the final F it gives the metrics' ``height_norm`` (the same spacing and cloud)."""
    final = np.load(run_dir / "final.npz")
    L0 = case.column.width
    spacing = L0 / (case.domain.cells_per_width * case.domain.particles_per_cell)
    with_F = profiles.height_at_wall(final["x"], spacing, mass=final["mass"], p_F=final["F"]) / L0
    if not math.isclose(with_F, height_norm, rel_tol=1e-9):
        raise SystemExit(f"{run_dir}: H_inf from the final cloud {with_F} is not the metrics' "
                         f"{height_norm}: the spacing or cloud is not the harness's")
    return profiles.height_at_wall(final["x"], spacing, mass=final["mass"]) / L0


def run_one(case: mpm.Case, target: Path, nl_tol, nl_maxit, force: bool) -> dict:
    record = json.loads(json.dumps(mpm_io.jsonable(case.to_dict())))
    solve_file = target / "solve.json"
    wanted = {"nl_tol": nl_tol, "nl_maxit": nl_maxit}
    if (not force and run_state(target, record, ignore=("solver.threads",)) == "done"
            and solve_file.is_file()
            and {k: mpm_io.read_json(solve_file).get(k) for k in wanted} == wanted):
        return {**mpm_io.read_json(target / "metrics.json"), **mpm_io.read_json(solve_file)}
    _core.fluidity_stats()                      # reset the CG counters
    t0 = time.perf_counter()
    with solve_settings(nl_tol, nl_maxit):
        m = engines.run_mpm(case, target, force=True, progress=False, resume=False)
    steps, its, most = _core.fluidity_stats()
    solve = {**wanted, "cg_steps": steps, "cg_iterations": its, "cg_most": most,
             "wall_total_s": time.perf_counter() - t0}
    mpm_io.write_json(solve_file, solve)
    return {**m, **solve}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--setup", choices=("campaign", "sweep"), default="campaign")
    parser.add_argument("--out", type=Path, default=Path("ngf_convergence"))
    parser.add_argument("--cells", default="16,32")
    parser.add_argument("--aspect", type=float, default=0.7)
    parser.add_argument("--diameter", type=float, default=0.005,
                        help="campaign: the grain size d [m] (xi and the NGF length)")
    parser.add_argument("--amplitude", type=float, default=None,
                        help="campaign: the NGF amplitude A (default: material.nonlocal_amplitude, "
                             "0.48); 0 is the local control through the same code")
    parser.add_argument("--big-d", action="store_true", help="sweep: also d = 10 x the default")
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--nl-tol", type=float, default=1e-6, help="ngf-converged: stop test")
    parser.add_argument("--nl-maxit", type=int, default=200, help="ngf-converged: CG cap")
    parser.add_argument("--t-free", type=float, default=2.0,
                        help="the stress-free snapshot, t / sqrt(H0/g) after release")
    parser.add_argument("--force", action="store_true", help="rerun finished runs")
    args = parser.parse_args(argv)
    variants = [v for v in args.variants.split(",") if v]
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        parser.error(f"--variants: {bad[0]!r} is not one of {', '.join(VARIANTS)}")
    cells = [int(c) for c in args.cells.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    dem = DEM_DEFAULT.get(args.aspect) if args.setup == "campaign" else None
    print(f"DEM (default campaign, glued base): runout {dem[0]}, H_inf/L0 {dem[1]}" if dem
          else "no DEM reference for this set-up")
    print("| model | blend | solve | cells | a seeded | runout | vs DEM | H_inf/L0 | vs DEM | "
          "H_inf/L0 points | "
          "stress-free (dilated part) | CG its/step (most) | t_stop | steps | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    plan = []
    for v in variants:
        model = "mu_i" if v.startswith("mu_i") else "nonlocal"
        number = None if v == "mu_i-blend" else 0.0
        tol, maxit = (args.nl_tol, args.nl_maxit) if v == "ngf-converged" else (None, None)
        ds = [None]
        if args.setup == "sweep" and model == "nonlocal" and args.big_d:
            ds.append(10 * mpm.config.Material().grain_diameter)
        for d in ds:
            plan += [(v, model, number, tol, maxit, d, n) for n in cells]
    for v, model, number, tol, maxit, d, n in plan:
        if args.setup == "campaign":
            case = campaign_case(args.aspect, n, model, number, args.diameter, args.amplitude)
            tag = f"campaign-a{args.aspect:g}-n{n}-{v}-d{args.diameter:g}"
            if model == "nonlocal" and args.amplitude is not None:
                tag += f"-A{args.amplitude:g}"
        else:
            case = sweep_setup_case(args.aspect, n, model, number, d)
            tag = f"sweep-a{args.aspect:g}-n{n}-{v}" + (f"-d{d:g}" if d else "")
        if v == "ngf-converged":
            tag += f"-tol{tol:g}-it{maxit}"
        target = args.out / "runs" / tag
        m = run_one(case, target, tol, maxit, args.force)
        h_points = point_height(target, case, m["height_norm"])
        free = stress_free(target, args.t_free, case.material.critical_density, case.solver.gravity)
        its = m["cg_iterations"] / m["cg_steps"] if m.get("cg_steps") else math.nan
        row = {"setup": args.setup, "variant": v, "model": model, "aspect": args.aspect,
               "cells": n, "d": case.material.grain_diameter if model == "nonlocal" else None,
               "A": case.material.nonlocal_amplitude if model == "nonlocal" else None,
               "blend": "default" if number is None else f"pic_viscosity_number={number:g}",
               "nl_tol": tol, "nl_maxit": maxit, "runout": m["runout_norm"],
               "height": m["height_norm"], "height_points": h_points, "a_seeded": m["aspect_ratio"],
               "t_stop_norm": m["t_stop_norm"], "main_mass": m["n_main_mass"] / m["n_particles"],
               "n_steps": m["n_steps"], "wall_s": m["wall_s"],
               "cg_per_step": its, "cg_most": m.get("cg_most"), **free,
               "dem_runout": dem[0] if dem else None, "dem_height": dem[1] if dem else None,
               "run": str(target)}
        with open(args.out / "rows.jsonl", "a") as fh:
            fh.write(json.dumps(mpm_io.jsonable(row)) + "\n")
        solve = ("-" if model != "nonlocal" else
                 f"tol {tol:g}, cap {maxit}" if tol is not None else "default (1e-3, cap 10)")
        if model == "nonlocal":
            solve += f", A = {row['A']:g}, d = {row['d']:g}"
        cg = f"{its:.1f} ({row['cg_most']})" if model == "nonlocal" else "-"
        vs = (lambda x, ref: f"{100 * (x / ref - 1):+.1f} %") if dem else (lambda x, ref: "-")
        print(f"| {model} | {row['blend']} | {solve} | {n} | {row['a_seeded']:.4f} | {row['runout']:.4f} | "
              f"{vs(row['runout'], dem[0] if dem else 1)} | {row['height']:.4f} | "
              f"{vs(row['height'], dem[1] if dem else 1)} | {h_points:.4f} | {row['free']:.2f} "
              f"({row['free_dilated']:.2f}) at t = {row['t_free']:.2f} | "
              f"{cg} | {row['t_stop_norm']:.2f} | {row['n_steps']} | "
              f"{row['wall_s']:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
