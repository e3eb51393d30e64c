"""Small builders shared by the MPM tests."""
from __future__ import annotations

import importlib.util
import os
import sys

import numpy as np

from mpm import Particles, Simulation, make_grid
from mpm.config import Material


def random_cloud(rng, n, grid, margin=2.0):
    """n particles at random inside the grid's interior, with random v, stress, J."""
    lo = np.array([margin * grid.h, margin * grid.h])
    hi = np.array([grid.length - margin * grid.h, grid.height - margin * grid.h])
    x = lo + (hi - lo) * rng.random((n, 2))
    vol0 = grid.h ** 2 / 4 * (0.5 + rng.random(n))
    return Particles(x=x, v=rng.normal(size=(n, 2)), stress=rng.normal(scale=1e3, size=(n, 4)),
                     mass=1500 * vol0, vol0=vol0, J=1 + 0.01 * rng.normal(size=n))


def simulation(particles, *, shape="quadratic", geometry="plane", h=0.01, length=0.3,
               height=0.2, material=None, dt=None, **kw):
    """A Simulation on a fresh grid (default material: the mu(I) defaults)."""
    grid = make_grid(shape, geometry, h, length, height)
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
