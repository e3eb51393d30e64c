"""The static core of a collapse and the deposit above it, for MPM and DEM run directories alike.

    python benchmarks/static_zone.py RUN [RUN ...] [--bin 0.1]

A column collapse leaves a wedge at the wall that never moved (Lajeunesse et al. 2004; Lube et
al. 2005): the deposit at the wall is that wedge plus what came down from above and stopped
on it. To tell which of the two sets a low H_inf, this reads, per bin of width ``--bin`` L0 in
x (by initial position for the core, final position for the surface):

- ``core``: the top of the material displaced less than d / 2 between the first and the last
  snapshot (d the grain diameter: the DEM's own, the MPM material's ``grain_diameter``);
- ``surface``: the 98th percentile of the final heights (a top that one stray particle or
  grain does not set).

All heights in L0. One line per run; DEM grains are matched by id between the snapshots.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from deposit_fronts import mpm_grain  # noqa: E402


def _cloud(path: Path, dem: bool) -> tuple[np.ndarray, float]:
    snap = np.load(path)
    x = np.asarray(snap["x"], dtype=float)
    if dem:
        x = x[np.argsort(snap["id"])]
    return x, float(snap["t"])


def static_zone(run: Path, width: float) -> dict:
    """The core top and the surface per bin of ``width`` L0 (module docstring)."""
    info = json.loads((run / "run.json").read_text())
    metrics = json.loads((run / "metrics.json").read_text())
    dem = metrics["engine"] == "dem"
    L0 = float(info["L0"]) if dem else float(info["case"]["column"]["width"])
    d = float(metrics["grain_diameter"]) if dem else float(mpm_grain(info))
    snaps = sorted((run / "snapshots").glob("*.npz"))
    if len(snaps) < 2:
        raise SystemExit(f"error: {run}: needs at least two snapshots, has {len(snaps)}")
    x0, _ = _cloud(snaps[0], dem)
    xf, t_end = _cloud(snaps[-1], dem)
    if len(x0) != len(xf):
        raise SystemExit(f"error: {run}: the first and last snapshots hold {len(x0)} and "
                         f"{len(xf)} particles")
    still = np.hypot(*(xf - x0).T) < 0.5 * d
    edges = np.arange(0.0, 1.0 + 1e-9, width)
    core, surface = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        c = still & (x0[:, 0] >= lo * L0) & (x0[:, 0] < hi * L0)
        core.append(round(float(x0[c, 1].max() / L0), 3) if c.any() else 0.0)
        s = (xf[:, 0] >= lo * L0) & (xf[:, 0] < hi * L0)
        surface.append(round(float(np.percentile(xf[s, 1], 98) / L0), 3) if s.any() else 0.0)
    return {"run": str(run), "engine": metrics["engine"], "t_end": round(t_end, 3),
            "bin_L0": width, "core": core, "surface": surface}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--bin", type=float, default=0.1, help="bin width in L0 (default 0.1)")
    args = ap.parse_args(argv)
    if not 0.0 < args.bin <= 1.0:
        print(f"error: --bin = {args.bin}: must be in (0, 1]", file=sys.stderr)
        return 2
    for run in args.runs:
        print(json.dumps(static_zone(run, args.bin)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
