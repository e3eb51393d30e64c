"""The default campaign's MPM column (calibrated material, no-slip base) at other
resolutions, numerical viscosities and disconnection densities: runout and H_inf, to set
beside the DEM runs of the same campaign.

    python benchmarks/default_case_runout.py --aspect 0.7 --cells 16,32 --nu 0.02,0 \
        [--geometry plane|axisym] [--critical-density cal,1263] [--shape quadratic,cpdi] [--out DIR]

Each run is the default campaign's ``mpm-<geometry>-a<aspect>`` point
(comparisons/campaigns/default.toml) with ``domain.cells_per_width`` and
``solver.pic_viscosity_number`` set (and ``solver.shape`` with ``--shape``); nothing else
changes. ``--critical-density`` values other than ``cal`` (the calibration's) replace it in the
resolved case. One JSON line per run on
stdout (runout = (L_inf - L0) / L0 of the connected front, H = H_inf / L0); the runs are kept
in DIR (default ``default_case_runout/``).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import mpm
from comparisons import engines
from comparisons.validation import default_point_sections


def case_for(aspect: float, cells: int, nu: float, critical_density: str,
             geometry: str = "plane", shape: str | None = None) -> mpm.Case:
    """The default campaign's MPM point of ``geometry`` at ``aspect`` with the changes named.

    The material is the campaign's own (``from = "calibration"`` with its ``diameter``, which
    sets xi for the grain size the column stands for); a ``critical_density`` other than
    ``cal`` replaces the calibration's in the resolved case."""
    try:
        sections = default_point_sections(geometry, aspect, cells)
    except ValueError as exc:
        raise SystemExit(f"--aspect: {exc}") from None
    sections.setdefault("solver", {})["pic_viscosity_number"] = nu
    if shape is not None:
        sections["solver"]["shape"] = shape
    case = engines.mpm_case(sections)
    if critical_density == "cal":
        return case
    record = case.to_dict()
    record["material"].pop("calibration", None)
    record["material"]["critical_density"] = float(critical_density)
    return mpm.case_from_dict(record)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aspect", type=float, default=0.7)
    parser.add_argument("--cells", default="16,32")
    parser.add_argument("--nu", default="0.02,0", help="solver.pic_viscosity_number values")
    parser.add_argument("--critical-density", default="cal", help="'cal' or kg/m3 values")
    parser.add_argument("--geometry", default="plane", choices=("plane", "axisym"))
    parser.add_argument("--shape", default=None,
                        help="solver.shape values (linear, quadratic, gimp, cpdi); default: the case's own")
    parser.add_argument("--threads", type=int, default=1, help="solver.threads (default 1)")
    parser.add_argument("--resume", action="store_true",
                        help="continue each run from its checkpoint in --out (the same case: the "
                             "same --threads too), instead of starting over")
    parser.add_argument("--out", type=Path, default=Path("default_case_runout"))
    args = parser.parse_args(argv)
    if args.threads < 1:
        parser.error("--threads must be >= 1")
    shapes = args.shape.split(",") if args.shape else [None]
    for shape, rho_c, nu, cells in ((sh, r, float(n), int(c)) for sh in shapes
                                    for r in args.critical_density.split(",")
                                    for n in args.nu.split(",") for c in args.cells.split(",")):
        case = case_for(args.aspect, cells, nu, rho_c, args.geometry, shape)
        if args.threads != 1:
            record = case.to_dict()
            record["solver"]["threads"] = args.threads
            case = mpm.case_from_dict(record)
        tag = f"-{shape}" if shape else ""
        out = args.out / f"{args.geometry}-a{args.aspect}-c{cells}-nu{nu}-rc{rho_c}{tag}"
        t0 = time.perf_counter()
        engines.run_mpm(case, out, force=not args.resume, resume=True if args.resume else None,
                        progress=False)
        m = json.loads((out / "metrics.json").read_text())
        print(json.dumps({"geometry": args.geometry, "aspect": args.aspect, "cells": cells, "nu": nu,
                          "critical_density": rho_c, "shape": case.solver.shape,
                          "runout": round(m["runout_norm"], 4), "H": round(m["height_norm"], 4),
                          "steps": m["n_steps"], "wall_s": round(time.perf_counter() - t0, 1)}),
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
