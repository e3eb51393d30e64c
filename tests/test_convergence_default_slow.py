"""Slow tier: the default campaign's MPM point under refinement (issue 14's goals).

The comparison case itself (comparisons/campaigns/default.toml: the grains' calibrated
material, pure FLIP, no-slip base), plane strain, a = 0.7, at 16, 32 and 64 cells across L0
with nothing else changed (comparisons.validation.default_point_sections). The goals: the
runout and H_inf move < 5 % from 16 to 32 cells and < 3 % from 32 to 64. What fails today is
a strict xfail whose reason gives the measured numbers; the thresholds are the goals, never
widened.

Measured 2026-12-17, session 11 (two threads; `python benchmarks/case_variant.py plane 0.7 N
OUT solver.threads=2`), the runout as the harness reads it since session 10, the grain-scale
front (comparisons/profiles.py grain_front, d = L0 / 20): 0.825 / 0.913 / 0.922 (+9.6 %,
+1.0 % of the finer value); H_inf 0.687 / 0.703 / 0.703 (+2.3 %, 0.0 %). The 16 -> 32 runout
misses its goal: a strict xfail below. Before the symmetry plane's FLIP fix of session 11
(mpm/src/grid.c 6.; the wall braked the first particle column) the same runs read 0.828 /
0.866 / 0.884 (+4.3 %, +2.1 %): the brake slowed the spreading layer more at 32 and 64 cells
than at 16. At 16 cells with 2 x 2 particles a layer d / 2 thick is 0.8 particle spacings, so
the tip that the grain front reads is under-resolved there (benchmarks/results/convergence.md,
sessions 10 and 11).
"""
import json

import pytest

from comparisons import engines
from comparisons.validation import default_point_sections

pytestmark = pytest.mark.slow

ASPECT = 0.7
CELLS = (16, 32, 64)
GOAL = {(16, 32): 0.05, (32, 64): 0.03}


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("convergence_default")
    result = {}
    for n in CELLS:
        case = engines.mpm_case(default_point_sections("plane", ASPECT, n, threads=2))
        engines.run_mpm(case, out / f"c{n}", force=True, progress=False)
        m = json.loads((out / f"c{n}" / "metrics.json").read_text())
        result[n] = {"runout": m["runout_norm"], "height": m["height_norm"]}
    print("\n" + "\n".join(f"a = {ASPECT}, {n} cells: runout {r['runout']:.4f}, H_inf/L0 "
                           f"{r['height']:.4f}" for n, r in result.items()))
    return result


def _change(rows, pair, key):
    coarse, fine = rows[pair[0]][key], rows[pair[1]][key]
    return abs(fine - coarse) / fine


@pytest.mark.parametrize("pair", [
    pytest.param((16, 32), id="16-32", marks=pytest.mark.xfail(strict=True, reason=(
        "the a = 0.7 runout moves +9.6 % from 16 to 32 cells (0.825 -> 0.913, grain-scale "
        "fronts; goal 5 %): 16 cells at 2 x 2 particles under-resolve the tip"))),
    pytest.param((32, 64), id="32-64")])
def test_runout_converges(rows, pair):
    change = _change(rows, pair, "runout")
    print(f"runout {pair[0]} -> {pair[1]} cells: {change:.1%} (goal {GOAL[pair]:.0%})")
    assert change < GOAL[pair]


@pytest.mark.parametrize("pair", [(16, 32), (32, 64)], ids=["16-32", "32-64"])
def test_final_height_converges(rows, pair):
    change = _change(rows, pair, "height")
    print(f"H_inf {pair[0]} -> {pair[1]} cells: {change:.1%} (goal {GOAL[pair]:.0%})")
    assert change < GOAL[pair]
