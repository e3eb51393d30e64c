"""Small builders shared by the MPM tests."""
from __future__ import annotations

import importlib.util
import math
import os
import sys

import numpy as np

from mpm import Particles, Simulation, block, make_grid
from mpm.config import Material


def random_cloud(rng, n, grid, margin=2.0):
    """n particles at random inside the grid's interior, with random v, stress, J."""
    lo = np.array([margin * grid.h, margin * grid.h])
    hi = np.array([grid.length - margin * grid.h, grid.height - margin * grid.h])
    x = lo + (hi - lo) * rng.random((n, 2))
    vol0 = grid.h ** 2 / 4 * (0.5 + rng.random(n))
    return Particles(x=x, v=rng.normal(size=(n, 2)), stress=rng.normal(scale=1e3, size=(n, 4)),
                     mass=1500 * vol0, vol0=vol0, J=1 + 0.01 * rng.normal(size=n))


def invariants(s):
    """(p, deviator, tau) of (n, 4) stresses (xx, yy, xy, zz; tension positive):
    p = -tr / 3 over the three normal components, tau = sqrt(dev : dev / 2)."""
    p = -(s[:, 0] + s[:, 1] + s[:, 3]) / 3
    d = s.copy()
    d[:, [0, 1, 3]] += p[:, None]
    tau = np.sqrt(0.5 * (d[:, 0] ** 2 + d[:, 1] ** 2 + d[:, 3] ** 2) + d[:, 2] ** 2)
    return p, d, tau


def trial_stresses(rng, n, mu_2, top=1.5):
    """Trial stresses (xx, yy, xy, zz) with p from -200 to 3000 Pa and tau / p from 0 to
    ``top`` mu_2: stress-free (p <= 0), elastic (mu < mu_s) and flowing particles."""
    p = rng.uniform(-200.0, 3000.0, n)
    ratio = rng.uniform(0.0, top * mu_2, n)
    angle = rng.uniform(0, 2 * np.pi, n)
    tau = ratio * np.abs(p)
    # a deviator with sxx = -syy, szz = 0 has tau = sqrt(sxx^2 + sxy^2)
    return np.stack([-p + tau * np.cos(angle), -p - tau * np.cos(angle), tau * np.sin(angle),
                     -p], axis=1)


def simulation(particles, *, shape="quadratic", geometry="plane", h=0.01, length=0.3,
               height=0.2, material=None, dt=None, half_width=None, **kw):
    """A Simulation on a fresh grid (default material: the mu(I) defaults); ``half_width`` is
    uGIMP's particle half-width (shape "gimp" only)."""
    grid = make_grid(shape, geometry, h, length, height, half_width=half_width)
    material = material or Material()
    dt = dt or 0.4 * h / material.p_wave_speed
    return Simulation(grid, particles, material, dt=dt, **kw)


def load_benchmark(name: str):
    """The script benchmarks/<name>.py as a module (the benchmarks are not a package)."""
    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "benchmarks", f"{name}.py")
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def bar_period(shape, order="usl"):
    """(measured, exact) period of a fixed-free plane-strain elastic bar in its first mode
    v = v0 sin(pi x / 2L), fixed by the symmetry wall at x = 0: T = 4 L / c with
    c = sqrt(E / ((1 - nu^2) rho)); measured from the zero crossings of the mean velocity."""
    E, nu, rho, L, thick = 2e7, 0.3, 1500.0, 0.2, 0.01
    mat = Material(model="elastic", youngs_modulus=E, poisson_ratio=nu, density=rho)
    h = L / 40
    p = block(0.0, 0.05, L, thick, h / 2, rho)
    p.v[:, 0] = 0.01 * np.sin(np.pi * p.x[:, 0] / (2 * L))
    sim = simulation(p, shape=shape, material=mat, h=h, length=0.3, height=0.12, gravity=0.0,
                     dt=0.2 * h / mat.p_wave_speed, flip=1.0, step_order=order,
                     half_width=h / 4 if shape in ("gimp", "cpdi") else None)   # spacing h / 2
    period = 4 * L / math.sqrt(E / ((1 - nu ** 2) * rho))
    t, v = sampled(sim, lambda: np.sum(p.mass * p.v[:, 0]) / p.mass.sum(), 3.2 * period,
                   period / 400)
    return zero_crossing_period(t, v), period


def sampled(sim, quantity, t_stop, every):
    """(t, y): ``quantity()`` now and after every ``every`` seconds of simulated time (a
    whole number of steps, at least one) until ``sim.t`` reaches ``t_stop``."""
    chunk = max(sim.steps_until(sim.t + every), 1)
    t, y = [sim.t], [quantity()]
    while sim.t < t_stop:
        sim.advance(chunk)
        t.append(sim.t)
        y.append(quantity())
    return np.array(t), np.array(y)


def zero_crossing_period(t, y, at_least=5):
    """The period of an oscillation about 0 sampled as y(t): twice the mean spacing of its
    zero crossings, each placed by linear interpolation between the two samples around the
    sign change; at least ``at_least`` crossings (else AssertionError)."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    k = np.flatnonzero((y[:-1] > 0) != (y[1:] > 0))
    crossings = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    assert len(crossings) >= at_least, crossings
    return 2 * np.mean(np.diff(crossings))


def launch_pulse(p, rho, c, nu, x0=0.15, width=0.05, amplitude=0.01):
    """A right-going compression pulse in a plane-strain bar (v = -s / (rho c), no lateral
    strain): a Gaussian of ``width`` at ``x0`` in the particles ``p``, in place."""
    pulse = np.exp(-0.5 * ((p.x[:, 0] - x0) / width) ** 2)
    p.v[:, 0] = amplitude * pulse
    p.stress[:, 0] = -rho * c * amplitude * pulse
    p.stress[:, 1] = 0.0
    p.stress[:, 3] = nu * p.stress[:, 0]


def pulse_speed(p, sim, distance, c):
    """The speed of the centroid of sigma_xx^2 while the pulse travels ``distance`` at the
    speed ``c`` (``sim`` advanced in place)."""
    def centroid():
        e = p.stress[:, 0] ** 2
        return np.sum(e * p.x[:, 0]) / np.sum(e)

    c0, t0 = centroid(), sim.t
    sim.advance(sim.steps_until(t0 + distance / c))
    return (centroid() - c0) / (sim.t - t0)


def assert_shape_selectable(tmp_path, shape):
    """``solver.shape = shape`` from a case file and ``--shape shape`` on `collapse run` reach
    the solver: run.json's case, and the grid's half-width, half the particle spacing."""
    import json

    from comparisons.cli import main
    from mpm import case_from_dict, prepare
    case = tmp_path / "case.toml"
    case.write_text(f'[solver]\nshape = "{shape}"\nt_end = 0.01\n[output]\nsnapshots = 0\n')
    prepared = prepare(case_from_dict({"solver": {"shape": shape}}))
    assert prepared.simulation.grid.shape == shape
    assert math.isclose(prepared.simulation.grid.half_width, prepared.spacing / 2, rel_tol=1e-15)
    for args, name in ((["--case", str(case)], "a"), (["--shape", shape, "--t-end", "0.01"], "b")):
        assert main(["run", *args, "--cells-per-width", "8", "--aspect", "0.5",
                     "--out", str(tmp_path / name)]) == 0
        record = json.loads((tmp_path / name / "run.json").read_text())
        assert record["case"]["solver"]["shape"] == shape


def assert_free_fall(sim, p, y0, g, n=200):
    """After ``n`` steps of a stress-free block falling under gravity ``g`` away from every
    wall: v = -g t and y = y0 - g dt^2 n (n + 1) / 2 (the symplectic Euler sum) to 1e-12, and
    the stress below 1e-9 Pa (J moves by round-off)."""
    from numpy.testing import assert_allclose
    sim.advance(n)
    dt = sim.dt
    assert_allclose(p.v[:, 1], -g * dt * n, rtol=0, atol=1e-12)
    assert_allclose(p.v[:, 0], 0.0, rtol=0, atol=1e-12)
    assert_allclose(p.x[:, 1], y0 - g * dt ** 2 * n * (n + 1) / 2, rtol=0, atol=1e-12)
    assert np.abs(p.stress).max() < 1e-9


def sigint_default():
    """``preexec_fn`` of a subprocess a test signals: SIGINT back to its default in the child.
    A job started in the background of a non-interactive shell (`make test &`, some CI
    runners) inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler,
    so a SIGINT the test sends would never arrive."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def stress_update_against_twin(s, seed, n=4000):
    """``_core.stress_update`` and its numpy twin on the same random stresses, velocity
    gradients, hoop rates and densities near the critical density (settings ``s``): returns
    (C result, twin result, input stress, L, hoop, rho)."""
    from mpm import _core
    from mpm import _reference as ref
    rng = np.random.default_rng(seed)
    stress = rng.normal(scale=2e3, size=(n, 4)) - 3e3 * np.array([1, 1, 0, 1])
    L = rng.normal(scale=5.0, size=(n, 4))
    hoop = rng.normal(scale=1.0, size=n) * (rng.random(n) < 0.3)
    rho = 1485 + 30 * rng.random(n) - 10
    expect = ref.stress_update(stress, L, hoop, rho, s)
    got = stress.copy()
    _core.stress_update(got, L, hoop, rho, s)
    return got, expect, stress, L, hoop, rho


CPDI_FIELDS = ("x", "v", "stress", "mass", "vol0", "J", "C", "F")


def cpdi_twin_errors(c_sim, twin, order, steps=8):
    """Run ``steps`` CPDI steps of the C loop ``c_sim`` and of the numpy twin
    (mpm/_reference.py ``cpdi_step``) from ``twin``'s state, both in step order ``order``;
    return each particle field's largest difference over its largest value."""
    from mpm import _reference as ref
    from mpm.solver import ORDER_CODES
    for s in (c_sim, twin):
        s.settings["step_order"] = ORDER_CODES[order]
    pt, settings, t = twin.particles.as_tuple(), twin.settings, 0.0
    c_sim.advance(steps)
    for _ in range(steps):
        pt = ref.cpdi_step(pt, settings, t)
        t += twin.dt
    return {field: float(np.abs(getattr(c_sim.particles, field) - pt[k]).max())
            / max(float(np.abs(pt[k]).max()), 1e-300) for k, field in enumerate(CPDI_FIELDS)}
