"""Finishing a run directory: the harness's fronts, profile and law-facing metrics.

The MPM writes its own run directory (``mpm.run_case``) and this module adds, through the
observer and finalize hooks, with the one extraction of :mod:`comparisons.profiles`, the
``front`` and ``height_at_wall`` columns of ``series.csv``, ``profile.csv`` and the metrics
``L_inf, H_inf, runout_norm, height_norm, t_stop, t_stop_norm`` (docs/design.md, run directory). The
DEM hands back its raw result (:func:`dem_reference.simulate_dem`) and :func:`write_dem_run`
writes the whole run directory from it. Every file of the contract goes through the one
writer, :func:`mpm.io.write_run_files`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from dem_reference.run import write_liggghts_files
from mpm import io

from . import profiles
from .case import axes_gravity, time_scale

#: The front reported as L_inf (and the series' ``front``): the grain-scale front
#: (:func:`comparisons.profiles.grain_front`), the same for MPM particles and DEM grains. The
#: connected front (farthest particle linked to the main mass) is kept as ``L_connected``.
FRONT = "grain"


def cloud_measures(p_x, spacing, mass=None, p_F=None, *, grains=None) -> dict:
    """Front and height at the wall of one (N,2) cloud, for a series row (the height from the
    particle domains when the cloud carries its deformation gradients ``p_F``).

    ``grains`` = ``(volume, d, geometry)``: the bulk volumes, grain diameter and geometry of
    :func:`comparisons.profiles.grain_front`, whose front is then the row's ``front``, and the
    height is read on bins of max(d, spacing); without it the connected front and bins of
    one spacing."""
    width = None if grains is None else profiles.grain_window(grains[1], spacing)
    front, height = profiles.front_and_wall_height(p_x, spacing, mass=mass, p_F=p_F,
                                                   bin_width=width)
    if grains is not None:
        volume, d, geometry = grains
        front = profiles.grain_front(p_x, volume, spacing, d, geometry=geometry, mass=mass)
    return {"front": front, "height_at_wall": height}


def law_metrics(p_x, spacing, series: dict, L0: float, H0: float, *, g: float | None = None,
                domain_length: float | None = None, mass=None,
                p_F=None, grains=None) -> tuple[dict, dict]:
    """The law-facing metrics of the final cloud, and its surface profile ``{x, h}``.

    ``series`` holds ``t`` and ``front`` (the stop time is read from it with a tolerance
    of one particle spacing, :func:`comparisons.profiles.front_stop`); ``g`` is the run's
    gravity for t_stop / sqrt(H0 / g) (:func:`comparisons.case.axes_gravity`). ``p_F``
    (an MPM cloud's deformation gradients) makes front, profile and H_inf those of the
    particle domains (:mod:`comparisons.profiles`, "Particle domain"). ``grains`` =
    ``(volume, d, geometry)`` makes L_inf the grain-scale front (:data:`FRONT`); the
    connected front is ``L_connected`` either way.
    """
    volume, d, geometry = (None, None, "plane") if grains is None else grains
    ex = profiles.extract(p_x, spacing, mass=mass, p_F=p_F, volume=volume, grain=d,
                          geometry=geometry)
    front = ex.front if ex.front_grain is None else ex.front_grain
    definition = (f"grain (windows of {profiles.grain_window(d, spacing):.4g} m at least half as thick, main "
                  f"mass linked within {ex.link:g} windows)" if grains is not None else
                  f"connected (neighbours within {ex.link:g} spacings of {spacing:.4g} m)")
    x, h = ex.profile
    stop = profiles.front_stop(np.asarray(series["t"]), np.asarray(series["front"]), atol=spacing)
    tau_c = time_scale(H0, axes_gravity(g))
    metrics = {
        "L_inf": front, "H_inf": ex.H_inf,
        "runout_norm": (front - L0) / L0, "height_norm": ex.H_inf / L0,
        "L_connected": ex.front, "runout_connected_norm": (ex.front - L0) / L0,
        "t_stop": stop.t_stop, "t_stop_norm": stop.t_stop / tau_c, "stopped": bool(stop.stopped),
        "front_definition": definition,
        "front_percentile": ex.front_percentile, "front_percentile_q": ex.q,
        "n_main_mass": ex.n_main,
    }
    if domain_length is not None:
        metrics["front_reached_domain_edge"] = bool(max(front, ex.front)
                                                    >= domain_length - 2 * spacing)
    return metrics, {"x": x, "h": h}


# ---- MPM ----------------------------------------------------------------------------------

def mpm_grains(prepared) -> tuple:
    """``(volume, d, geometry)`` of the MPM cloud for the grain-scale front: each particle's
    volume at the column's bulk density (its mass, per metre or per radian, over
    ``material.density``), the grain diameter the material stands for
    (``material.grain_diameter``) and the geometry."""
    case = prepared.case
    return (prepared.simulation.particles.mass / case.material.density,
            case.material.grain_diameter, case.column.geometry)


def mpm_observer(prepared, t):
    """Series columns at each MPM output time (passed to :func:`mpm.run_case`)."""
    p = prepared.simulation.particles
    row = cloud_measures(p.x, prepared.spacing, p.mass, p_F=p.F, grains=mpm_grains(prepared))
    if prepared.case.obstacle.present:    # the flow depth before the obstacle (wall_force.py)
        row["obstacle_probe_depth"] = _mpm_probe_depth(prepared, p.x)
    return row


def _mpm_probe_depth(prepared, p_x) -> float:
    from mpm.run import obstacle_place

    from .wall_force import probe_depth, probe_x
    face_x, _ = obstacle_place(prepared.case, prepared.simulation.grid, prepared.L0)
    return probe_depth(p_x, probe_x(face_x, face_x - prepared.L0), prepared.spacing)


def mpm_finalize(prepared, out, series):
    """Metrics and ``profile.csv`` of a finished MPM run (passed to :func:`mpm.run_case`)."""
    p = prepared.simulation.particles
    # weighted by particle mass: per radian in r-z (m_p ~ r_p), so the percentile front and
    # the main mass count what the cylinder holds (2 pi m_p); equal masses in plane strain
    metrics, profile = law_metrics(p.x, prepared.spacing, series, prepared.L0, prepared.H0,
                                   g=prepared.case.solver.gravity,
                                   domain_length=prepared.simulation.grid.length, mass=p.mass,
                                   p_F=p.F, grains=mpm_grains(prepared))
    io.write_run_files(Path(out), profile=profile)
    metrics["base"] = prepared.case.base.condition
    if prepared.case.obstacle.present:    # wall_force.csv and the force metrics
        from .wall_force import mpm_wall
        metrics.update(mpm_wall(prepared, Path(out), series, profile))
    return metrics


# ---- DEM ----------------------------------------------------------------------------------

def _dem_common_cloud(raw, geometry: str) -> dict:
    """The DEM grains in the common ``final.npz`` layout (docs/design.md, run directory).

    ``x`` and ``v`` become (N, 2) in the (runout, up) plane: (x, y) for the slab, (r, y) with
    the radial velocity v_r = (x v_x + z v_z) / r for the quarter cylinder. The raw 3D
    positions and velocities are kept as ``x_3d`` and ``v_3d``, with ``id`` and ``radius``.
    """
    x3, v3 = np.asarray(raw["x"], dtype=float), np.asarray(raw["v"], dtype=float)
    p_x = profiles.project_cloud(x3, geometry)
    p_v = profiles.project_velocity(x3, v3, geometry)
    return {"x": p_x, "v": p_v, "mass": np.asarray(raw["mass"], dtype=float),
            "volume": np.asarray(raw["volume"], dtype=float), "id": np.asarray(raw["id"]),
            "radius": np.asarray(raw["radius"], dtype=float), "x_3d": x3, "v_3d": v3}


def dem_grains(info: dict, volume, spacing: float) -> tuple:
    """``(volume, d, geometry)`` of DEM grains for the grain-scale front: each grain's volume
    at the settled column's packing fraction, per metre of slab (over the slab width) or per
    radian of the quarter cylinder (over pi / 2), the mean grain diameter ``spacing``, and
    the geometry."""
    geometry = info["geometry"]
    extent = (info["config"]["derived"]["slab_width_m"] if geometry == "plane"
              else profiles.QUARTER)
    return (np.asarray(volume, dtype=float) / info["packing_fraction"] / extent, spacing,
            geometry)


def _dem_files(result, sections: dict | None) -> dict:
    """The common run-directory files of a raw DEM result (see `write_dem_run`)."""
    info = result.info
    geometry = info["geometry"]
    final = _dem_common_cloud(result.final, geometry)
    settled_ids, mass0 = np.asarray(result.settled["id"]), float(np.sum(result.settled["mass"]))
    spacing = float(2 * np.mean(final["radius"]))
    rows = {"t": [], "front": [], "height_at_wall": []}
    for snap in result.snapshots:
        rows["t"].append(float(snap["t"]))
        cloud = profiles.project_cloud(snap["x"], geometry)
        grains = dem_grains(info, snap["volume"], spacing)
        for k, v in cloud_measures(cloud, spacing, snap["mass"], grains=grains).items():
            rows[k].append(v)
    t = np.asarray(rows["t"])
    if len(t) and (t[0] != 0.0 or np.any(np.diff(t) <= 0)):
        raise ValueError(f"DEM snapshot times must start at the release (t = 0) and "
                         f"increase; got {t[:3]} ...")
    energy = result.energy
    ke = np.interp(t, energy["t"], energy["kinetic_energy"]) if len(t) else t
    series = {"t": t, "front": np.asarray(rows["front"]),
              "height_at_wall": np.asarray(rows["height_at_wall"]), "kinetic_energy": ke}

    L0, H0 = info["L0"], info["H0_settled"]
    column = info.get("config", {}).get("column", {})
    length, H0_requested = column.get("domain_length"), column.get("H0")
    metrics, profile = law_metrics(final["x"], spacing, series, L0, H0, domain_length=length,
                                   mass=final["mass"],
                                   grains=dem_grains(info, final["volume"], spacing))
    mass = float(np.sum(final["mass"]))
    accounted = bool(len(final["id"]) == len(settled_ids)
                     and np.array_equal(np.sort(final["id"]), np.sort(settled_ids)))
    metrics = {
        "engine": "dem", "geometry": geometry, "aspect_ratio": H0 / L0, "L0": L0, "H0": H0,
        **metrics, "n_particles": info["n_particles"], "n_steps": info["n_steps"],
        "wall_s": info["wall_s"], "particle_steps_per_s": info.get("particle_steps_per_s"),
        "mass_initial": mass0, "mass_final": mass,
        "grains_across_L0": info.get("grains_across_L0"),
        "packing_fraction": info.get("packing_fraction"),
        "aspect_settled": info.get("aspect_settled", H0 / L0),
        "aspect_requested": H0_requested / L0 if H0_requested else None,
        "H0_requested": H0_requested,
        "grain_diameter": spacing,
        "n_grains_final": int(len(final["id"])),
        "grains_accounted": accounted,
        "n_steps_settle": info.get("n_steps_settle"),
        "n_steps_collapse": info.get("n_steps_collapse"),
        "t_end": info.get("t_end"),
        "at_rest": info.get("at_rest"),
        "mpi_ranks": info.get("mpi_ranks"),
        "base": (sections or {}).get("base", {}).get("condition"),
    }
    run = {**info, "package_version": io.package_version(), "git_commit": io.git_commit()}
    if sections is not None:
        run["case"] = sections
    snapshots = {f"snap_{k:04d}": snap for k, snap in enumerate(result.snapshots)}
    return {"final": final, "snapshots": snapshots, "series": series, "profile": profile,
            "run": run, "metrics": metrics}


def dem_metrics(result, sections: dict | None = None) -> dict:
    """The metrics of a raw DEM result (what `write_dem_run` writes as ``metrics.json``)."""
    return _dem_files(result, sections)["metrics"]


def finished_dem_key(out: Path) -> str | None:
    """The DEM cache key of the finished run directory ``out``, or None if it is not one."""
    try:
        if (out / "metrics.json").is_file():
            return io.read_json(out / "run.json").get("cache_key", "")
    except (OSError, ValueError):
        return ""
    return None


def write_dem_run(result, out: Path, sections: dict | None = None) -> dict:
    """Write the common run directory of a raw DEM result; return its metrics.

    The slab is projected on (x, y), the quarter cylinder on (r, y); the spacing of the
    connectivity is the mean grain diameter and the main mass is picked by mass.
    ``series.csv`` has the common columns at the dump times (t = 0 at release), with the
    kinetic energy interpolated from the engine's energies, which are kept as ``energy.csv``;
    ``final.npz`` is the common (N, 2) layout (see `_dem_common_cloud`; the raw 3D arrays are
    kept in it), ``snapshots/`` and ``settled.npz`` the raw 3D clouds, ``liggghts/`` the
    engine's inputs and logs. ``run.json`` is the engine's record with the harness's resolved
    ``case`` sections, the package version and the git commit.

    Every file is written atomically and ``metrics.json``, which marks the run finished, last;
    nothing else in ``out`` is touched (the caller clears the run's own earlier files and
    refuses a folder that is not a run directory: :mod:`comparisons.outdir`).

    Parameters
    ----------
    result : dem_reference.DemResult
    out : path
    sections : dict, optional
        The DEM sections the harness resolved (:func:`comparisons.case.dem_sections`).
    """
    out = Path(out)
    files = _dem_files(result, sections)
    write_liggghts_files(result, out / "liggghts")
    io.save_npz(out / "settled.npz", **result.settled)
    io.write_csv(out / "energy.csv", result.energy)
    io.write_run_files(out, **files)        # metrics.json, the finished mark, last
    return files["metrics"]
