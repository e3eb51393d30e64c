"""Checkpoint and restart (mpm/checkpoint.py): a run killed by SIGKILL and resumed ends
bitwise equal to an uninterrupted one (one thread); a checkpoint cut short is refused and
the one before it is used; a checkpoint of another case is not resumed."""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mpm import case_from_dict, checkpoint, run_case

KILL_AT = 6     # the observer's call (output time) at which the child kills itself


def _spec(**solver):
    return {"column": {"aspect": 1.4, "width": 0.1}, "domain": {"cells_per_width": 10},
            "solver": {"t_end": 0.1, "stop_at_rest": False, "transfer": "apic", **solver},
            "output": {"series_dt": 0.01, "snapshots": 3, "checkpoint_every": 1}}


CHILD = """
import json, os, signal, sys
from mpm import case_from_dict, run_case
calls = []
def observer(prepared, t):
    calls.append(t)
    if len(calls) == {kill_at}:
        os.kill(os.getpid(), signal.SIGKILL)
    return {{}}
run_case(case_from_dict(json.loads(sys.argv[1])), sys.argv[2], observer=observer, progress=False)
"""


def _killed_run(spec, out: Path):
    """Run ``spec`` into ``out`` in a child process that SIGKILLs itself at an output time."""
    code = CHILD.format(kill_at=KILL_AT)
    env = dict(os.environ)
    proc = subprocess.run([sys.executable, "-c", code, json.dumps(spec), str(out)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert not (out / "metrics.json").exists()
    assert checkpoint.exists(out)


def _same_final(a: Path, b: Path):
    fa, fb = np.load(a / "final.npz"), np.load(b / "final.npz")
    for key in fa.files:
        assert np.array_equal(fa[key], fb[key]), key
    assert (a / "series.csv").read_text() == (b / "series.csv").read_text()
    ma = json.loads((a / "metrics.json").read_text())
    mb = json.loads((b / "metrics.json").read_text())
    assert ma["n_steps"] == mb["n_steps"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "run"
    run_case(case_from_dict(_spec()), out, progress=False)
    return out


def test_killed_and_resumed_run_equals_the_uninterrupted_one_bitwise(tmp_path, reference, capsys):
    out = tmp_path / "run"
    _killed_run(_spec(), out)
    state = checkpoint.load(out, case_from_dict(_spec()))
    assert state["loop"]["k"] == KILL_AT - 2        # the last output time that completed
    run_case(case_from_dict(_spec()), out, progress=False)       # resumes by itself
    assert "resuming from the checkpoint" in capsys.readouterr().err
    _same_final(out, reference)
    assert not checkpoint.exists(out)                # a finished run drops its checkpoints


def test_on_two_threads_too_the_resumed_run_is_bitwise_the_uninterrupted_one(tmp_path):
    """The P2G's two colours and private grids sum in an order fixed by the thread count,
    so at two threads the same holds (the case is the same; a checkpoint may also be
    resumed on another thread count, which then differs by round-off only)."""
    spec = _spec(threads=2, sort_every=7)
    run_case(case_from_dict(spec), tmp_path / "whole", progress=False)
    out = tmp_path / "run"
    _killed_run(spec, out)
    run_case(case_from_dict(spec), out, progress=False)
    _same_final(out, tmp_path / "whole")


def test_a_checkpoint_cut_short_is_refused_and_the_previous_one_used(tmp_path, reference, capsys):
    out = tmp_path / "run"
    _killed_run(_spec(), out)
    path = out / checkpoint.NAME
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    case = case_from_dict(_spec())
    state = checkpoint.load(out, case)
    assert state["loop"]["k"] == KILL_AT - 3        # the one before
    run_case(case, out, progress=False, resume=True)
    err = capsys.readouterr().err
    assert "checkpoint refused" in err and "does not load" in err
    _same_final(out, reference)


def test_a_checkpoint_of_another_case_is_not_resumed(tmp_path):
    out = tmp_path / "run"
    _killed_run(_spec(), out)
    other = case_from_dict(_spec(cfl=0.3))
    with pytest.raises(checkpoint.CheckpointError, match="another case"):
        run_case(other, out, progress=False, resume=True)
    with pytest.raises(checkpoint.CheckpointError, match="no checkpoint"):
        run_case(other, tmp_path / "empty", progress=False, resume=True)


def test_every_state_variable_is_in_the_checkpoint(tmp_path):
    """Saved and restored into a fresh seed, the simulation's state is the saved one."""
    from mpm import prepare
    case = case_from_dict(_spec())
    sim = prepare(case).simulation
    sim.advance(37)
    sim.release_gate()
    checkpoint.save(tmp_path, case, sim, {"k": 3, "quiet": 1, "wall_s": 0.5},
                    {"t": [0.0, 0.01], "kinetic_energy": [0.0, 1.5]})
    fresh = prepare(case).simulation
    state = checkpoint.load(tmp_path, case)
    checkpoint.restore(fresh, state)
    for name in checkpoint.PARTICLE_FIELDS:
        assert np.array_equal(getattr(fresh.particles, name), getattr(sim.particles, name)), name
    assert (fresh.t, fresh.steps) == (sim.t, sim.steps)
    assert fresh.settings == sim.settings            # the released gate (inf) included
    assert state["loop"] == {"k": 3, "quiet": 1, "wall_s": 0.5}
    assert state["series"]["kinetic_energy"] == [0.0, 1.5]


HYSTERETIC = {"mu_start": 0.45}     # the hysteretic mu(I): its rest flag p_g is state
# the dilatant mu(I) with its packing as a state (p_g starts at density / grain_density)
PACKING = {"dilatancy": 4.0, "dilatancy_volume": "state", "dilatancy_contracts": False,
           "dilatancy_phi_slope": 0.1163, "grain_density": 2450.0, "density": 1500.0,
           "critical_density": 1450.0}


@pytest.mark.parametrize("material", [HYSTERETIC, {"model": "nonlocal", "nonlocal_form": "dynamic"},
                                      PACKING])
def test_the_models_state_p_g_is_in_the_checkpoint(tmp_path, material):
    from mpm import prepare
    case = case_from_dict({**_spec(), "material": material})
    sim = prepare(case).simulation
    start = sim.p_g.copy()
    if material is PACKING:   # the settled packing, phi = density / grain_density
        assert np.all(start == 1500.0 / 2450.0)
    sim.release_gate()
    sim.advance(60)
    assert np.any(sim.p_g != start)
    checkpoint.save(tmp_path, case, sim, {"k": 1}, {"t": [0.0]})
    fresh = prepare(case).simulation
    checkpoint.restore(fresh, checkpoint.load(tmp_path, case))
    assert np.array_equal(fresh.p_g, sim.p_g)


def test_the_hysteretic_run_resumes_bitwise(tmp_path):
    spec = {**_spec(), "material": HYSTERETIC}
    run_case(case_from_dict(spec), tmp_path / "whole", progress=False)
    out = tmp_path / "run"
    _killed_run(spec, out)
    run_case(case_from_dict(spec), out, progress=False)
    _same_final(out, tmp_path / "whole")


@pytest.mark.parametrize("value", [-1, 1.5, True, "2"])
def test_checkpoint_every_is_validated(value):
    from mpm.config import CaseError
    spec = _spec()
    spec["output"]["checkpoint_every"] = value
    with pytest.raises(CaseError, match="output.checkpoint_every"):
        case_from_dict(spec)


def test_command_line_resume_and_options(tmp_path, capsys):
    """``collapse run --resume`` without a checkpoint: one line, exit 2, and --step-order /
    --vtk reach the run (run.json, the .pvd)."""
    from comparisons.cli import main
    args = ["run", "--aspect", "1.0", "--width", "0.1", "--cells-per-width", "8", "--t-end", "0.02",
            "--step-order", "musl", "--vtk"]
    assert main(args + ["--out", str(tmp_path / "none"), "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no checkpoint" in err[0]
    assert not (tmp_path / "none").exists()
    pytest.importorskip("meshio")
    assert main(args + ["--out", str(tmp_path / "run")]) == 0
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["resolved"]["step_order"] == "musl"
    assert (tmp_path / "run" / "particles.pvd").exists()


def test_a_run_resumed_after_it_came_to_rest_takes_no_more_steps(tmp_path):
    """A checkpoint whose series already meets the rest criterion (a peak, then a quiet
    stretch longer than the rest window): the resumed run finishes at once, at rest, with
    the checkpoint's step count."""
    from mpm import prepare
    from mpm.rest import REST_FLOOR
    from mpm.run import energy_scale, series_rest
    case = case_from_dict({**_spec(), "solver": {**_spec()["solver"], "stop_at_rest": True}})
    prepared = prepare(case)
    sim = prepared.simulation
    sim.advance(sim.steps_until(0.05))
    quiet = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    series = {"t": [0.0, 0.01, 0.02, 0.03, 0.04, 0.05], "kinetic_energy": quiet,
              "kinetic_energy_max": quiet}
    assert series_rest(prepared, series, REST_FLOOR * energy_scale(prepared)).at_rest  # premise
    checkpoint.save(tmp_path, case, sim, {"k": 5, "wall_s": 0.1, "settled": None}, series)
    metrics = run_case(case, tmp_path, progress=False)
    assert metrics["n_steps"] == sim.steps
    assert json.loads((tmp_path / "run.json").read_text())["finished"]["stopped_at_rest"]


def test_checkpoints_by_wall_time(tmp_path):
    """checkpoint_wall_s (here 1e-9 s: at every series time) with checkpoint_every = 0: at
    each output time after the first the directory holds the one before's checkpoint; the
    checkpoint settings may change between the killed run and the resumed one."""
    spec = _spec()
    spec["output"].update({"checkpoint_every": 0, "checkpoint_wall_s": 1e-9})
    case = case_from_dict(spec)
    out = tmp_path / "run"
    seen = []

    def observer(prepared, t):
        if seen:
            seen.append(checkpoint.load(out, case)["loop"]["k"])
        else:
            seen.append(None)
        return {}

    run_case(case, out, progress=False, observer=observer)
    assert seen[1:] == list(range(len(seen) - 1))
    assert checkpoint.case_key(case) == checkpoint.case_key(case_from_dict(_spec()))
    from mpm.config import CaseError
    with pytest.raises(CaseError, match="output.checkpoint_wall_s"):
        spec["output"]["checkpoint_wall_s"] = -1.0
        case_from_dict(spec)
