"""DEM realisations (seeds) in campaigns and verdicts: the MPM is compared with their mean.

A DEM run is one realisation of a random packing; at a = 0.7 four insertion seeds gave
grain-scale runouts 0.925 / 0.825 / 0.753 / 0.831 (docs/known-limits.md), a spread as wide as
the 10 % tolerance. A ``dem.seed`` product varies the DEM runs only, and the pair checks read
the mean of the realisations (``comparisons.verdicts.dem_ensemble``).
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from comparisons import rundirs as R
from comparisons import verdicts as V
from comparisons.campaign import CampaignError, parse_campaign

RUNS = Path(__file__).parent / "data" / "runs"
NOSLIP = RUNS / "mpm_plane_a0.70_no-slip"
DEM = RUNS / "dem_plane_a0.71"
CASE = {"column": {"geometry": "plane", "width": 0.05, "aspect": 0.7},
        "base": {"condition": "coulomb"}, "dem": {"diameter": 0.0025}}


def _dem(tmp_path, name, seed, *, runout, height, h_scale=1.0, case=CASE):
    """A copy of the stored DEM run with its runout, height and profile set, and a run.json
    whose case carries ``seed`` (None: no case recorded)."""
    dst = tmp_path / name
    shutil.copytree(DEM, dst)
    metrics = json.loads((dst / "metrics.json").read_text())
    metrics.update(runout_norm=runout, height_norm=height)
    (dst / "metrics.json").write_text(json.dumps(metrics))
    prof = pd.read_csv(dst / "profile.csv")
    prof["h"] *= h_scale
    prof.to_csv(dst / "profile.csv", index=False)
    info = {"engine": "dem"}
    if seed is not None:
        info["case"] = json.loads(json.dumps(case))
        info["case"]["dem"]["seed"] = seed
    (dst / "run.json").write_text(json.dumps(info))
    return dst


def _rows(paths, check):
    df = V.evaluate([R.load_run(p) for p in paths])
    return df[df["check"] == check].set_index("run")


def test_pair_checks_read_the_mean_of_the_seeds(tmp_path):
    """Three seeds of one case: the runout and height checks compare with their means
    (closed form), and the note says how many and their standard deviation."""
    runouts, heights = [0.925, 0.825, 0.753], [0.723, 0.694, 0.713]
    dems = [_dem(tmp_path, f"d{k}", seed, runout=r, height=h)
            for k, (seed, r, h) in enumerate(zip((15485863, 32452843, 49979687), runouts, heights))]
    run = R.load_run(NOSLIP)
    row = _rows([NOSLIP, *dems], "mpm_vs_dem_runout").loc[str(NOSLIP)]
    assert_allclose(row["value"], abs(run.metric("runout_norm") / np.mean(runouts) - 1), rtol=1e-12)
    assert f"DEM mean {np.mean(runouts):.3f} of 3 seeds (sd {np.std(runouts, ddof=1):.3f})" in row["reason"]
    row = _rows([NOSLIP, *dems], "mpm_vs_dem_height").loc[str(NOSLIP)]
    assert_allclose(row["value"], abs(run.metric("height_norm") / np.mean(heights) - 1), rtol=1e-12)


def test_runs_of_another_case_are_not_realisations(tmp_path):
    """A DEM run whose case differs in more than the seed (another grain size) is not in the
    ensemble: the partner alone is compared."""
    other = json.loads(json.dumps(CASE))
    other["dem"]["diameter"] = 0.005
    a = _dem(tmp_path, "a", 15485863, runout=0.90, height=0.70)
    b = _dem(tmp_path, "b", 32452843, runout=0.50, height=0.50, case=other)
    runs = [R.load_run(p) for p in (NOSLIP, a, b)]
    dems, why = V.dem_ensemble(runs[0], runs)
    assert why == "" and [d.path for d in dems] == [a]
    row = _rows([NOSLIP, a, b], "mpm_vs_dem_runout").loc[str(NOSLIP)]
    assert "vs DEM 0.900 (" in row["reason"] and "DEM mean" not in row["reason"]


def test_a_partner_without_a_recorded_case_is_an_ensemble_of_one(tmp_path):
    a = _dem(tmp_path, "a", None, runout=0.90, height=0.70)
    b = _dem(tmp_path, "b", None, runout=0.50, height=0.50)
    runs = [R.load_run(p) for p in (NOSLIP, a, b)]
    dems, _ = V.dem_ensemble(runs[0], runs)
    assert len(dems) == 1


def test_profile_check_uses_the_mean_profile(tmp_path):
    """Two seeds whose profiles are the stored one scaled by 0.9 and 1.1: their mean is the
    stored profile, so the distance equals the single-run distance to the stored DEM run."""
    a = _dem(tmp_path, "a", 15485863, runout=0.9, height=0.7, h_scale=0.9)
    b = _dem(tmp_path, "b", 32452843, runout=0.9, height=0.7, h_scale=1.1)
    one = _rows([NOSLIP, DEM], "mpm_vs_dem_profile").loc[str(NOSLIP), "value"]
    two = _rows([NOSLIP, a, b], "mpm_vs_dem_profile").loc[str(NOSLIP)]
    assert_allclose(two["value"], one, rtol=1e-9)
    assert "the mean of 2 DEM profiles" in two["reason"]


def test_mean_profile_reads_zero_beyond_each_front():
    """(0, 1, 2) at h = 1 and (0, 1) at h = 1: the mean is 1 up to x = 1 and falls to 1/2 at
    x = 2 (the shorter deposit reads 0 there)."""
    x, h = V.mean_profile([(np.array([0.0, 1.0, 2.0]), np.ones(3)),
                           (np.array([0.0, 1.0]), np.ones(2))])
    assert_allclose(x, [0.0, 1.0, 2.0])
    assert_allclose(h, [1.0, 1.0, 0.5])


# ---- the campaign: a dem.seed product varies the DEM runs only ----------------------------

def test_seed_product_multiplies_the_dem_points_only():
    c = parse_campaign({"product": {"engine": ["mpm", "dem"], "aspect": [0.7, 1.4],
                                    "dem.seed": [15485863, 32452843]}})
    names = [p.name for p in c.points]
    assert names == ["mpm-a0.7", "mpm-a1.4", "dem-a0.7-seed15485863", "dem-a0.7-seed32452843",
                     "dem-a1.4-seed15485863", "dem-a1.4-seed32452843"]
    by_name = {p.name: p for p in c.points}
    assert "dem" not in by_name["mpm-a0.7"].sections
    assert by_name["dem-a1.4-seed32452843"].sections["dem"]["seed"] == 32452843


def test_seed_product_without_dem_runs_is_refused():
    with pytest.raises(CampaignError, match=r"product\.dem\.seed: .*runs no DEM"):
        parse_campaign({"product": {"engine": ["mpm"], "dem.seed": [15485863]}})
