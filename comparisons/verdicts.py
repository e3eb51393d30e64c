"""Tolerance verdicts on finished runs: what `collapse check DIR...` prints.

Each check has a name, a threshold and the reason for that threshold, in
``comparisons/tolerances.toml`` (another file can be given). :data:`CHECKS` maps the name to
the quantity it measures and the sense of the comparison (``<=`` or ``>=``). A check gives
one row per run it applies to, with a verdict:

``pass`` / ``fail``
    The value is within / outside the threshold. A value that cannot be computed (a metric
    missing from ``metrics.json``) fails: an unverified run never passes silently.
``n/a``
    The check does not apply, and the row says why: a frictionless base has no law
    (docs/references.md: its runout is not bounded by basal friction and overshoots every law);
    an MPM run has no DEM partner; the base is not recorded.

Reference laws: :data:`REFERENCE_LAWS` (``lube2005`` plane, ``lube2004`` axisymmetric). MPM
and DEM runs are paired by geometry and aspect ratio within :data:`PAIR_ASPECT_RTOL`; the
closest DEM run in aspect ratio is the partner, and with it every DEM run of the same case
but another seed (its realisations, :func:`dem_ensemble`): the pair checks compare the MPM
run with their mean runout, mean H_inf and mean profile, and say how many and their standard
deviation. A single DEM run is its own ensemble. Profiles are compared on nondimensional axes
(x / L0, h / L0 of each run), so a DEM column a tenth the size of the MPM one compares fine.
"""

from __future__ import annotations

import math
import sys
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import pandas as pd

from comparisons import align
from comparisons.laws import get_law
from comparisons.rundirs import RunDirError, UnfinishedRunError, find_runs, load_run
from mpm.rest import REST_TOLERANCE, SAMPLED_TOLERANCE, rest_state

__all__ = [
    "REFERENCE_LAWS",
    "PAIR_ASPECT_RTOL",
    "FRICTIONLESS_BASES",
    "VERDICTS",
    "CHECKS",
    "Tolerance",
    "ToleranceError",
    "load_tolerances",
    "reference_law",
    "dem_partner",
    "dem_ensemble",
    "evaluate",
    "format_table",
    "check_main",
]

#: The law each geometry is checked against (docs/references.md, "Which law fits which run").
REFERENCE_LAWS = {"plane": "lube2005", "axisym": "lube2004"}
#: MPM and DEM runs pair when |a_mpm / a_dem - 1| <= this.
PAIR_ASPECT_RTOL = 0.05
#: Bases without basal friction: no law applies, and no DEM slab (grains on a wall) matches.
FRICTIONLESS_BASES = ("free-slip",)
VERDICTS = ("pass", "fail", "n/a")
COLUMNS = ["check", "run", "value", "sense", "threshold", "verdict", "reason"]
TOLERANCE_KEYS = ("threshold", "reason")

_NO_LAW_FRICTIONLESS = (
    "frictionless (free-slip) base: no law bounds it, its deposit is not limited by basal "
    "friction and its runout overshoots every law (docs/references.md)"
)
_NO_BASE = (
    "base not recorded (metrics.json 'base' or run.json case.base.condition); the laws "
    "hold for a frictional base only"
)


class ToleranceError(ValueError):
    """A tolerances file is missing, unreadable, or holds an unknown check or key."""


@dataclass(frozen=True)
class Tolerance:
    """One named check's threshold and the reason for it."""

    name: str
    threshold: float
    reason: str


# ---------------------------------------------------------------------------------------
# Tolerances file
# ---------------------------------------------------------------------------------------


def _parse_tolerance(name, table, source):
    if name not in CHECKS:
        raise ToleranceError(
            f"{source}: unknown check {name!r}; valid checks: {', '.join(CHECKS)}"
        )
    if not isinstance(table, dict):
        raise ToleranceError(f"{source}: [{name}] must be a table with threshold and reason")
    unknown = sorted(set(table) - set(TOLERANCE_KEYS))
    if unknown:
        raise ToleranceError(f"{source}: [{name}] unknown key(s) {', '.join(unknown)}; "
                             f"allowed: {', '.join(TOLERANCE_KEYS)}")
    missing = [k for k in TOLERANCE_KEYS if k not in table]
    if missing:
        raise ToleranceError(f"{source}: [{name}] missing {', '.join(missing)}")
    threshold = table["threshold"]
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) \
            or not math.isfinite(threshold) or threshold < 0:
        raise ToleranceError(f"{source}: [{name}] threshold must be a finite number >= 0, "
                             f"got {threshold!r}")
    reason = table["reason"]
    if not isinstance(reason, str) or not reason.strip():
        raise ToleranceError(f"{source}: [{name}] reason must be a non-empty string")
    return Tolerance(name, float(threshold), reason.strip())


def load_tolerances(path=None) -> dict[str, Tolerance]:
    """Read a tolerances file (default: the shipped ``comparisons/tolerances.toml``).

    Returns
    -------
    dict of str to Tolerance
        In file order. Only the checks listed in the file are evaluated.

    Raises
    ------
    ToleranceError
        Missing or unreadable file, unknown check name (the message lists the valid ones),
        unknown or missing key, threshold not a number >= 0, empty reason.
    """
    if path is None:
        source = "comparisons/tolerances.toml"
        text = resources.files("comparisons").joinpath("tolerances.toml").read_text()
    else:
        source = str(path)
        try:
            text = Path(path).read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise ToleranceError(f"{source}: cannot read the tolerances file ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ToleranceError(f"{source}: not valid TOML ({exc})") from None
    if not data:
        raise ToleranceError(f"{source}: no checks in the file")
    return {name: _parse_tolerance(name, table, source) for name, table in data.items()}


def _as_tolerances(tolerances):
    if tolerances is None or isinstance(tolerances, (str, Path)):
        return load_tolerances(tolerances)
    return dict(tolerances)


# ---------------------------------------------------------------------------------------
# Rows
# ---------------------------------------------------------------------------------------


def _row(tol, run, value, note, *, verdict=None):
    """One verdict row; ``verdict`` None compares ``value`` with the threshold."""
    sense = CHECKS[tol.name][0]
    value = float(value) if value is not None else math.nan
    if verdict is None:
        if not math.isfinite(value):
            verdict, note = "fail", f"{note} (value missing or not finite)"
        elif sense == "<=":
            verdict = "pass" if value <= tol.threshold else "fail"
        else:
            verdict = "pass" if value >= tol.threshold else "fail"
    return {"check": tol.name, "run": str(run.path if hasattr(run, "path") else run),
            "value": value, "sense": sense, "threshold": tol.threshold, "verdict": verdict,
            "note": note, "why": tol.reason}


def _na(tol, run, note):
    return _row(tol, run, math.nan, note, verdict="n/a")


def _rel(value, ref):
    return abs(value / ref - 1.0) if math.isfinite(value) and ref > 0 else math.nan


def reference_law(geometry):
    """The law a run of ``geometry`` is checked against (:data:`REFERENCE_LAWS`)."""
    return get_law(REFERENCE_LAWS[geometry], geometry)


def _law_value(run, quantity):
    """``(law, value at the run's a, inside the stated range)`` for runout or height."""
    law = reference_law(run.geometry)
    a = run.aspect_ratio
    if quantity == "runout":
        return law, float(law.runout(a, warn=False)), bool(law.runout_valid(a))
    return law, float(law.final_height(a, warn=False)), bool(law.height_valid(a))


def _law_check(engine, quantity):
    metric = {"runout": "runout_norm", "height": "height_norm"}[quantity]

    def check(runs, tol):
        rows = []
        for run in runs:
            if run.engine != engine:
                continue
            if run.base is None:
                rows.append(_na(tol, run, _NO_BASE))
                continue
            if run.base in FRICTIONLESS_BASES:
                rows.append(_na(tol, run, _NO_LAW_FRICTIONLESS))
                continue
            law, ref, valid = _law_value(run, quantity)
            value = run.metric(metric)
            note = (f"{metric} {value:.3f} vs {law.name} {ref:.3f} at a = "
                    f"{run.aspect_ratio:.2f}")
            if not valid:
                note += " (a outside the law's stated range: extrapolated)"
            rows.append(_row(tol, run, _rel(value, ref), note))
        return rows

    return check


def dem_partner(run, runs):
    """The DEM run of ``runs`` paired with MPM ``run``, or ``(None, why not)``.

    Same geometry, |a / a_dem - 1| <= :data:`PAIR_ASPECT_RTOL`, neither base frictionless;
    the closest in aspect ratio wins (ties: the first).
    """
    if run.base in FRICTIONLESS_BASES:
        return None, ("frictionless (free-slip) MPM base against grains on a frictional "
                      "wall is not like-for-like")
    best, best_gap = None, math.inf
    for other in runs:
        if other.engine != "dem" or other.geometry != run.geometry:
            continue
        if other.base in FRICTIONLESS_BASES:
            continue
        gap = abs(run.aspect_ratio / other.aspect_ratio - 1.0)
        if gap <= PAIR_ASPECT_RTOL and gap < best_gap:
            best, best_gap = other, gap
    if best is None:
        return None, (f"no DEM run of geometry {run.geometry} with a = "
                      f"{run.aspect_ratio:.2f} +- {PAIR_ASPECT_RTOL:.0%} among the runs given")
    return best, ""


def _case_without_seed(run):
    """A DEM run's resolved case (``run.json`` case) without ``dem.seed``, or None."""
    case = run.info.get("case") if isinstance(run.info, dict) else None
    if not isinstance(case, dict):
        return None
    case = {k: (dict(v) if isinstance(v, dict) else v) for k, v in case.items()}
    if isinstance(case.get("dem"), dict):
        case["dem"].pop("seed", None)
    return case


def dem_ensemble(run, runs):
    """The DEM realisations paired with MPM ``run``: ``(list of runs, why not)``.

    The partner (:func:`dem_partner`) and every other DEM run of ``runs`` whose resolved case
    (``run.json`` case) is the partner's but for ``dem.seed``: the same column and grains
    inserted with another random seed, whose spread is the DEM's own scatter (at a = 0.7
    the grain-scale runouts of four seeds span 0.753-0.925, docs/known-limits.md). A partner
    without a recorded case is an ensemble of one.
    """
    partner, why = dem_partner(run, runs)
    if partner is None:
        return [], why
    key = _case_without_seed(partner)
    if key is None:
        return [partner], ""
    others = [r for r in runs if r is not partner and r.engine == "dem"
              and r.geometry == partner.geometry and _case_without_seed(r) == key]
    return [partner] + others, ""


def _ensemble_note(values, fmt="{:.3f}"):
    """``DEM 0.925`` for one run; ``DEM mean 0.834 of 4 seeds (sd 0.071)`` for several."""
    if len(values) == 1:
        return "DEM " + fmt.format(values[0])
    sd = pd.Series(values, dtype=float).std(ddof=1)
    return (f"DEM mean {fmt.format(sum(values) / len(values))} of {len(values)} seeds "
            f"(sd {fmt.format(sd)})")


def _pair_check(measure):
    def check(runs, tol):
        rows = []
        for run in runs:
            if run.engine != "mpm":
                continue
            dems, why = dem_ensemble(run, runs)
            if not dems:
                rows.append(_na(tol, run, why))
                continue
            value, note = measure(run, dems)
            paths = ", ".join(str(d.path) for d in dems)
            rows.append(_row(tol, run, value, f"{note} ({paths})"))
        return rows

    return check


def _pair_metric(name):
    """|mean over the DEM realisations / MPM - 1| of a metric (runout_norm, height_norm)."""
    def measure(mpm, dems):
        m = mpm.metric(name)
        values = [d.metric(name) for d in dems]
        return _rel(m, sum(values) / len(values)), f"{name} {m:.3f} vs {_ensemble_note(values)}"

    return measure


_pair_runout = _pair_metric("runout_norm")
#: mpm_vs_dem_height: H_inf of the pair (height_norm = H_inf / L0 of each run, the profile's
#: reading next to the wall on bins a grain wide: :mod:`comparisons.profiles`).
_pair_height = _pair_metric("height_norm")


def _run_profile(run):
    """``(x / L0, h / L0)`` of a run's final profile."""
    return align.nondim_profile((run.profile["x"].to_numpy(), run.profile["h"].to_numpy()),
                                run.L0)


def mean_profile(profiles):
    """The mean of nondimensional profiles ``(x, h)`` on their common grid
    (:func:`comparisons.align.common_grid`), each read as 0 beyond its own front
    (:func:`comparisons.align.resample_profile`). One profile is returned as it is."""
    if len(profiles) == 1:
        return profiles[0]
    grid = align.common_grid(*profiles)
    heights = [align.resample_profile(prof, grid) for prof in profiles]
    return grid, sum(heights) / len(heights)


def _pair_profile(mpm, dems):
    profiles = [_run_profile(d) for d in dems]
    mean, peak = align.profile_distance(_run_profile(mpm), mean_profile(profiles),
                                        mpm.aspect_ratio)
    what = "the DEM profile" if len(dems) == 1 else f"the mean of {len(dems)} DEM profiles"
    return mean, f"mean |dh| / H0 {mean:.3f} (max {peak:.3f}) against {what}"


def _each_run(measure):
    """A check of every run; ``measure(run) -> (value, note)``, value None for n/a."""
    def check(runs, tol):
        rows = []
        for run in runs:
            value, note = measure(run)
            rows.append(_na(tol, run, note) if value is None else _row(tol, run, value, note))
        return rows

    return check


def _mass(run):
    m0, m1 = run.metric("mass_initial"), run.metric("mass_final")
    change = m1 / m0 - 1.0 if m0 > 0 else math.nan
    return abs(change), f"mass_final / mass_initial - 1 = {change:.3g}"


def _mass_conserved(run):
    """The mass check: ``|mass_final / mass_initial - 1|`` of metrics.json and, for an MPM
    run, the share of its own ``final.npz`` mass on particles that are lost: a non-finite
    position, velocity or mass, or (when run.json records ``resolved.domain``) a position
    outside ``[0, length] x [0, height]``. The MPM's ``mass_final`` sums masses that no
    kernel writes, so by itself it cannot fail; the particles' state can. The larger of the
    two is the value."""
    import numpy as np

    value, note = _mass(run)
    if run.engine != "mpm":
        return value, note
    final = run.path / "final.npz"
    if not final.is_file():
        return math.nan, f"{note}; final.npz missing: the particles cannot be counted"
    with np.load(final) as data:
        x, v, mass = (np.asarray(data[k], dtype=float) for k in ("x", "v", "mass"))
    kept = np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1) & np.isfinite(mass)
    domain = (run.info.get("resolved") or {}).get("domain")
    where = ""
    if domain is not None:
        length, height = (float(d) for d in domain)
        with np.errstate(invalid="ignore"):
            kept &= (x[:, 0] >= 0.0) & (x[:, 0] <= length) & (x[:, 1] >= 0.0) & (x[:, 1] <= height)
        where = " inside the domain"
    total = float(mass.sum())
    share = float(mass[~kept].sum()) / total if total > 0 else math.nan
    lost = int((~kept).sum())
    note = (f"{note}; final.npz: {lost} of {len(mass)} particles lost (non-finite or outside"
            f"{where}), {share:.3g} of its mass")
    return max(value, share) if math.isfinite(share) else math.nan, note


def _rest_atol(run):
    """How far the front may move at rest: the particle spacing (MPM run.json) or the grain
    diameter L0 / grains_across_L0 (DEM), else 1 % of the front's advance."""
    try:
        return float(run.info["resolved"]["particle_spacing"]), "particle spacing"
    except (KeyError, TypeError, ValueError):
        pass
    n = run.metric("grains_across_L0")
    if math.isfinite(n) and n > 0:
        return run.L0 / n, "grain diameter"
    front = run.series["front"].to_numpy(dtype=float)
    return 0.01 * abs(front[-1] - front[0]), "1 % of the front's advance"


def _stopped_check(runs, tol):
    """The one rest criterion (:func:`mpm.rest.rest_state`, the MPM run's stop_at_rest)
    on the written series: the kinetic energy (``kinetic_energy_max`` where the engine
    writes it) at most the run's rest tolerance times its peak and the front within a
    particle spacing, for the threshold's stretch of sqrt(H0/g) before the series ends.
    The tolerance is the run's own (``rest_definition`` in metrics.json); a series without
    one takes REST_TOLERANCE with ``kinetic_energy_max``, SAMPLED_TOLERANCE (the DEM's
    grain agitation at rest) with the sampled ``kinetic_energy`` only."""
    rows = []
    for run in runs:
        series = run.series
        energy = "kinetic_energy_max" if "kinetic_energy_max" in series else "kinetic_energy"
        if energy not in series:
            rows.append(_na(tol, run, "series.csv has no kinetic_energy column"))
            continue
        definition = run.metrics.get("rest_definition") or {}
        default = REST_TOLERANCE if energy == "kinetic_energy_max" else SAMPLED_TOLERANCE
        tolerance = float(definition.get("tolerance", default))
        floor = float(definition.get("floor_over_mgH0", 0.0)) * run.metric("mass_initial") \
            * run.gravity * run.H0
        atol, atol_name = _rest_atol(run)
        t = series["t"].to_numpy(dtype=float)
        rest = rest_state(t, series[energy].to_numpy(dtype=float),
                          series["front"].to_numpy(dtype=float), tau_c=run.tau_c, atol=atol,
                          tolerance=tolerance, window=tol.threshold,
                          floor=floor if math.isfinite(floor) else 0.0)
        note = (f"t_rest {rest.t_rest / run.tau_c:.2f}, series ends at {t[-1] / run.tau_c:.2f} "
                f"sqrt(H0/g): {energy} <= {tolerance:g} x peak, front within the {atol_name}")
        rows.append(_row(tol, run, rest.quiet_for / run.tau_c, note,
                         verdict="pass" if rest.at_rest else "fail"))
    return rows


def _inside(run):
    edge = run.metrics.get("front_reached_domain_edge")
    if edge is None:  # optional key (not in docs/design.md's list): not recorded is not a failure
        return None, "front_reached_domain_edge not recorded in metrics.json"
    if not isinstance(edge, bool):
        return math.nan, f"front_reached_domain_edge must be true or false, got {edge!r}"
    return float(edge), "front reached the domain edge" if edge else "front inside the domain"


# ---- the force on the obstacle (issue 17, comparisons/wall_force.py) -------------------------


def _wall_distance(run):
    """The wall's distance from the gate over L0, NaN for a run without an obstacle."""
    return run.metric("obstacle_distance") / run.L0


def _wall_check(metric):
    """mpm_vs_dem_wall_peak / _static: ``|metric_mpm / metric_dem - 1|`` of an MPM wall run
    and its DEM partner (:func:`dem_partner` among the DEM runs whose wall stands at the same
    distance / L0 within ``wall_figures.DISTANCE_RTOL``); runs without an obstacle give no
    row. Neither front reaching the wall (both forces 0) is n/a; one reaching it alone fails."""
    from comparisons.wall_figures import DISTANCE_RTOL

    def check(runs, tol):
        rows = []
        for run in runs:
            d = _wall_distance(run)
            if run.engine != "mpm" or not math.isfinite(d):
                continue
            same = [r for r in runs if r.engine == "dem" and math.isfinite(_wall_distance(r))
                    and abs(_wall_distance(r) - d) <= DISTANCE_RTOL * max(d, 1.0)]
            dem, why = dem_partner(run, same)
            if dem is None:
                rows.append(_na(tol, run, f"{why} with the wall at {d:.2g} L0"))
                continue
            f_m, f_d = run.metric(metric), dem.metric(metric)
            note = f"{metric} {f_m:.3g} vs DEM {f_d:.3g}, wall at {d:.2g} L0 ({dem.path})"
            if f_m == 0 and f_d == 0:
                rows.append(_na(tol, run, f"neither front reaches the wall: {note}"))
            elif f_d <= 0 < f_m or f_m <= 0 < f_d:
                rows.append(_row(tol, run, math.inf, f"one engine alone loads the wall: {note}"))
            else:
                rows.append(_row(tol, run, _rel(f_m, f_d), note))
        return rows

    return check


#: name -> (sense, check function(runs, tolerance) -> rows). Plain dict: choose by name.
CHECKS = {
    "mpm_vs_law_runout": ("<=", _law_check("mpm", "runout")),
    "mpm_vs_law_height": ("<=", _law_check("mpm", "height")),
    "dem_vs_law_runout": ("<=", _law_check("dem", "runout")),
    "mpm_vs_dem_runout": ("<=", _pair_check(_pair_runout)),
    "mpm_vs_dem_height": ("<=", _pair_check(_pair_height)),
    "mpm_vs_dem_profile": ("<=", _pair_check(_pair_profile)),
    "mass_conservation": ("<=", _each_run(_mass_conserved)),
    "stopped": (">=", _stopped_check),
    "inside_domain": ("<=", _each_run(_inside)),
    "mpm_vs_dem_wall_peak": ("<=", _wall_check("F_peak_norm")),
    "mpm_vs_dem_wall_static": ("<=", _wall_check("F_static_norm")),
}


def _rows(runs, tolerances):
    rows = []
    for name, tol in tolerances.items():
        rows.extend(CHECKS[name][1](runs, tol))
    return rows


def _frame(rows):
    df = pd.DataFrame(rows, columns=COLUMNS + ["note", "why"])
    judged = df["verdict"] != "n/a"
    df["reason"] = df["note"].where(~judged, df["note"] + "; threshold: " + df["why"])
    return df[COLUMNS].reset_index(drop=True)


def evaluate(runs, tolerances=None) -> pd.DataFrame:
    """Every check of ``tolerances`` on ``runs``.

    Parameters
    ----------
    runs : list of Run
        Finished runs (:func:`comparisons.rundirs.load_run`).
    tolerances : dict of str to Tolerance, or path, optional
        Default: the shipped ``comparisons/tolerances.toml``.

    Returns
    -------
    pandas.DataFrame
        Columns ``check, run, value, sense, threshold, verdict, reason``: one row per check
        and run it applies to, checks in file order. ``sense`` is ``"<="`` or ``">="``;
        ``verdict`` is ``pass``, ``fail`` or ``n/a``; ``reason`` says what was compared and
        why the threshold (for n/a: why the check does not apply).
    """
    return _frame(_rows(list(runs), _as_tolerances(tolerances)))


# ---------------------------------------------------------------------------------------
# collapse check
# ---------------------------------------------------------------------------------------


def _load_all(dirs):
    """``(runs, failure rows)``: an unreadable or unfinished directory becomes a fail row."""
    runs, rows = [], []
    for d in dirs:
        try:
            runs.append(load_run(d))
        except RunDirError as exc:
            note = str(exc) if isinstance(exc, UnfinishedRunError) else f"unreadable: {exc}"
            rows.append({"check": "run_dir", "run": str(d), "value": math.nan, "sense": "",
                         "threshold": math.nan, "verdict": "fail", "note": note,
                         "why": "a run directory must be finished and readable"})
    return runs, rows


def format_table(rows) -> str:
    """The verdict rows as a left-aligned text table; the note comes last, unpadded."""
    head = ("check", "run", "value", "threshold", "verdict")
    cells = [(r["check"], r["run"],
              "-" if not math.isfinite(r["value"]) else f"{r['value']:.3g}",
              "" if not math.isfinite(r["threshold"]) else f"{r['sense']} {r['threshold']:g}",
              r["verdict"]) for r in rows]
    widths = [max(len(str(c)) for c in col) for col in zip(head, *cells)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths)) + "  note"]
    for r, row in zip(rows, cells):
        lines.append("  ".join(str(c).ljust(w) for c, w in zip(row, widths)) + "  " + r["note"])
    return "\n".join(lines)


def check_main(paths, tolerances_file=None, out=sys.stdout) -> int:
    """``collapse check DIR...``: print the verdict table.

    Parameters
    ----------
    paths : list of str or Path
        Run directories or folders of them (a campaign folder).
    tolerances_file : str or Path, optional
        Default: the shipped ``comparisons/tolerances.toml``.
    out : file
        Where the table goes.

    Returns
    -------
    int
        0 when no verdict is ``fail``, 1 when one is (an unfinished or unreadable run
        directory is a fail), 2 for bad input (a path that does not exist, a bad
        tolerances file), with one line on ``out``.
    """
    try:
        tolerances = _as_tolerances(tolerances_file)
        dirs = find_runs(paths)
    except (ToleranceError, RunDirError) as exc:
        print(f"collapse: error: {exc}", file=out)
        return 2
    runs, rows = _load_all(dirs)
    rows += _rows(runs, tolerances)
    print(format_table(rows), file=out)
    print("\nthresholds:", file=out)
    for tol in tolerances.values():
        print(f"  {tol.name} ({CHECKS[tol.name][0]} {tol.threshold:g}): {tol.reason}", file=out)
    counts = {v: sum(r["verdict"] == v for r in rows) for v in VERDICTS}
    print(f"\n{len(rows)} verdicts on {len(dirs)} run director{'y' if len(dirs) == 1 else 'ies'}: "
          f"{counts['pass']} pass, {counts['fail']} fail, {counts['n/a']} n/a", file=out)
    return 1 if counts["fail"] else 0
