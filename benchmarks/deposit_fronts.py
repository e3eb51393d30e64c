"""Where a final deposit ends, read several ways, for MPM and DEM run directories alike.

    python benchmarks/deposit_fronts.py RUN [RUN ...] [--grain-diameter D]

For each run directory (its ``final.npz``, ``metrics.json`` and ``run.json``) one JSON line:

- ``connected``: the connected front as (L - L0) / L0 (farthest particle linked to the main
  mass within 1.5 particle spacings, plus half a spacing; ``runout_connected_norm``, or
  ``runout_norm`` of a run made before session 10);
- ``p90``, ``p95``, ``p99``: the mass-weighted percentiles of x, as (x - L0) / L0;
- ``H``: the run's own H_inf / L0 (``height_norm``, as extracted when it ran: on bins one
  particle spacing wide before session 10); ``H_grain``: H_inf / L0 read again on bins one
  grain wide (max(d, spacing)), the harness's rule since session 10;
- ``grain``: the grain-scale front, the harness's runout since session 10
  (``comparisons.profiles.grain_front``): the far edge of the farthest window of width
  l = max(d, particle spacing) whose bulk thickness (volume at the bulk density / l) is at
  least l / 2, over the main mass linked within 1.5 l. A DEM grain layer reads about 0.9 d
  in bulk thickness, so its connected front and this one agree within ~2 %; for an MPM
  cloud finer than the grains it ignores the film thinner than half a grain that the
  connected front follows.

d is the grain diameter: the DEM's own, or for the MPM ``--grain-diameter`` (default: the
``d=`` of the run's calibration record, else its ``material.grain_diameter``). The bulk
density is the MPM material's density, or the DEM grains' density times their settled
packing fraction; in r-z the volumes are per radian (the percentiles are then per radian of
mass, i.e. the cylinder's).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from comparisons import finish, profiles


def _spacing(metrics: dict, info: dict) -> float:
    if metrics["engine"] == "dem":
        return float(metrics["grain_diameter"])
    return float(info["resolved"]["particle_spacing"])


def bulk_volumes(final, metrics: dict, info: dict) -> np.ndarray:
    """Each particle's or grain's volume at the bulk density, per metre of slab or per radian
    (the harness's rule: comparisons/finish.py ``mpm_grains`` / ``dem_grains``)."""
    if metrics["engine"] == "dem":
        info = {**info, "geometry": metrics["geometry"],
                "packing_fraction": metrics["packing_fraction"]}
        return finish.dem_grains(info, final["volume"], metrics["grain_diameter"])[0]
    return np.asarray(final["mass"]) / info["case"]["material"]["density"]


def mpm_grain(info: dict) -> float | None:
    """The grain diameter an MPM run's material stands for: the ``d=`` of its calibration
    record (a run made before the resolved material carried it), else its grain_diameter."""
    material = info["case"]["material"]
    for part in str(material.get("calibration") or "").split():
        if part.startswith("d="):
            return float(part[2:])
    return material.get("grain_diameter")


def measure(run: Path, grain_diameter: float | None) -> dict:
    final = np.load(run / "final.npz")
    metrics = json.loads((run / "metrics.json").read_text())
    info = json.loads((run / "run.json").read_text())
    L0 = metrics["L0"]
    connected = metrics.get("runout_connected_norm", metrics["runout_norm"])  # older runs: L_inf
    row = {"run": str(run), "engine": metrics["engine"], "geometry": metrics["geometry"],
           "connected": round(connected, 4), "H": round(metrics["height_norm"], 4)}
    p_x, mass = np.asarray(final["x"])[:, :2], np.asarray(final["mass"])
    weights = mass / mass.sum()
    order = np.argsort(p_x[:, 0])
    cum = np.cumsum(weights[order])
    for q in (90, 95, 99):
        row[f"p{q}"] = round((p_x[order][np.searchsorted(cum, q / 100), 0] - L0) / L0, 4)
    if metrics["engine"] == "dem":
        d = metrics["grain_diameter"]
    else:
        d = grain_diameter or mpm_grain(info) or L0 / 20
    spacing = _spacing(metrics, info)
    front = profiles.grain_front(p_x, bulk_volumes(final, metrics, info), spacing, d,
                                 geometry=metrics["geometry"], mass=mass)
    p_F = np.asarray(final["F"]) if "F" in final.files else None
    _, height = profiles.front_and_wall_height(p_x, spacing, mass=mass, p_F=p_F,
                                               bin_width=profiles.grain_window(d, spacing))
    return row | {"grain": round((front - L0) / L0, 4), "H_grain": round(height / L0, 4), "d": d}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--grain-diameter", type=float, default=None,
                        help="the MPM's grain diameter d [m] (default: the run's own)")
    args = parser.parse_args(argv)
    for run in args.runs:
        print(json.dumps(measure(run, args.grain_diameter)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
