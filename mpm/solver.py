"""The simulation object: particle and grid state plus the settings of the C step loop.

Python validates and allocates; ``mpm._core.advance`` runs many steps per call without
returning to Python (docs/design.md, conventions). The grid buffers are allocated once here, never
inside the step.
"""
from __future__ import annotations

import math

import numpy as np

from . import _core
from .config import BASES, OBSTACLE_FRICTIONS, PRESSURES, STANDARD_GRAVITY, STEP_ORDERS, Material
from .grid import TRANSFER_CODES, GridSpec, codes
from .materials import material_settings, stable_dt
from .particles import Particles

BASE_CODES = codes("BASE", BASES)
PRESSURE_CODES = codes("PRESSURE", PRESSURES)
ORDER_CODES = codes("ORDER", STEP_ORDERS)
OBSTACLE_CODES = codes("OBSTACLE", OBSTACLE_FRICTIONS)


class SimulationError(RuntimeError):
    """The run cannot go on (a particle left the grid, a non-finite value appeared)."""


class Simulation:
    """Explicit MPM on a :class:`GridSpec` with :class:`Particles`.

    Parameters
    ----------
    grid, particles, material
        The mesh, the particle state (taken over and updated in place), the bulk material.
    dt : float
        Time step [s]; refused above the elastic limit h / c_p.
    transfer : str
        ``apic`` (affine particle-in-cell, Jiang et al. 2015) or ``flip`` (a FLIP/PIC blend).
    flip : float
        FLIP fraction of the velocity update under ``transfer="flip"`` (1 = FLIP, 0 = PIC).
    xpic_order : int
        0 (the blend of ``flip``), or the order m >= 1 of XPIC(m) (Hammerquist & Nairn 2017,
        mpm/src/xpic.c): the part of the particle velocity the grid cannot carry is removed
        every step, a mode the grid carries is damped by (1 - lambda)^m; 1 is PIC. Needs
        ``transfer="flip"`` and ``flip=1``.
    gravity : float
        Acceleration along -y [m/s^2].
    base, base_friction : str, float
        Condition of the base y = 0 (``no-slip``, ``coulomb`` with its friction, ``free-slip``).
    gate_x, gate_speed : float
        The gate wall at ``gate_x`` (``inf``: none), lifted from the base at ``gate_speed``
        m/s (``0``: it stays, closed down to the base).
    damping : float
        Viscous damping rate of the grid velocity [1/s]; 0 for every collapse run.
    local_damping : float
        Cundall's local non-viscous damping coefficient alpha in [0, 1): each nodal force
        component f becomes f - alpha |f| sign(v) (Cundall 1987). Set only while the column
        settles with the gate closed (:func:`mpm.run.settle`); 0 for the collapse.
    threads : int
        OpenMP threads of the step loop.
    sort_every : int
        Sort the particles by cell every that many steps inside the loop (0: never); the
        arrays are handed back in their original order after each :meth:`advance`.
    pressure : str
        ``particle`` (each particle's own pressure) or ``linear`` (after every stress update
        the pressure of the particles that carry stress is replaced by its mass-weighted
        linear least-squares fit over their grid cell, ``mpm/src/pressure.c``).
    step_order : str
        ``usl`` (update stress last), ``musl`` (modified USL: the gradient from the particle
        momentum mapped back to the grid) or ``usf`` (update stress first); the phases of
        each are listed in ``mpm/src/step.c`` and docs/numerics.md.
    obstacle_x, obstacle_top : float
        The rigid obstacle (``mpm/src/obstacle.c``): its face at x = ``obstacle_x`` (``inf``:
        none; a node line), its top at y = ``obstacle_top`` (``inf``: full height).
    obstacle_friction, obstacle_mu : str, float
        Its face: ``frictionless``, ``coulomb`` (coefficient ``obstacle_mu``) or ``no-slip``.
        After each :meth:`advance`, :attr:`obstacle_impulse` holds the impulse the obstacle
        took over it [N s per metre (plane) or per radian (axisym)]: normal (+x), tangential
        on the face (+y), vertical on the top (+y).
    """

    def __init__(self, grid: GridSpec, particles: Particles, material: Material, *, dt: float,
                 transfer: str = "flip", flip: float = 1.0, gravity: float = STANDARD_GRAVITY, base: str = "no-slip",
                 base_friction: float = 0.0, gate_x: float = math.inf, gate_speed: float = 0.0,
                 damping: float = 0.0, local_damping: float = 0.0, threads: int = 1, sort_every: int = 50,
                 pressure: str = "particle", step_order: str = "usl", obstacle_x: float = math.inf,
                 obstacle_top: float = math.inf, obstacle_friction: str = "frictionless",
                 obstacle_mu: float = 0.0, xpic_order: int = 0, xpic_every: int = 1,
                 particle_spacing: float = 0.0):
        limit = stable_dt(material, grid.h)
        if not dt > 0 or dt > limit:
            raise ValueError(f"solver.dt = {dt:.4g} s exceeds the stable limit h / c_p = {limit:.4g} s "
                             f"(h = {grid.h:g} m, c_p = {material.p_wave_speed:.4g} m/s)")
        if transfer not in TRANSFER_CODES:
            raise ValueError(f"transfer must be one of {', '.join(TRANSFER_CODES)} (got {transfer!r})")
        if grid.shape == "gimp" and transfer == "apic":
            raise ValueError("transfer: apic is not built for shape \"gimp\"; use \"flip\"")
        if grid.shape == "cpdi" and (transfer != "flip" or material.model == "nonlocal"):
            raise ValueError("shape: \"cpdi\" is built for transfer \"flip\" and a local model "
                             f"only (got {transfer!r}, {material.model!r})")
        if pressure not in PRESSURE_CODES:
            raise ValueError(f"pressure must be one of {', '.join(PRESSURE_CODES)} (got {pressure!r})")
        if step_order not in ORDER_CODES:
            raise ValueError(f"step_order must be one of {', '.join(ORDER_CODES)} "
                             f"(got {step_order!r})")
        if not 0.0 <= local_damping < 1.0:
            raise ValueError(f"local_damping must be in [0, 1) (got {local_damping!r})")
        if not isinstance(xpic_order, int) or isinstance(xpic_order, bool) or not 0 <= xpic_order <= 100:
            raise ValueError(f"xpic_order must be an integer from 0 (off) to 100 (got {xpic_order!r})")
        if not isinstance(xpic_every, int) or isinstance(xpic_every, bool) or xpic_every < 1:
            raise ValueError(f"xpic_every must be an integer >= 1 steps (got {xpic_every!r})")
        if xpic_order > 0 and (transfer != "flip" or flip != 1.0):
            raise ValueError(f"xpic_order replaces the FLIP/PIC blend: it needs transfer \"flip\" and "
                             f"flip = 1 (got {transfer!r}, flip = {flip!r})")
        if base not in BASE_CODES:
            raise ValueError(f"base must be one of {', '.join(BASE_CODES)} (got {base!r})")
        if obstacle_friction not in OBSTACLE_CODES:
            raise ValueError(f"obstacle_friction must be one of {', '.join(OBSTACLE_CODES)} "
                             f"(got {obstacle_friction!r})")
        self.grid, self.particles, self.material = grid, particles, material
        self.dt = float(dt)
        self.threads = int(threads)
        self.settings = {
            **grid.settings(), **material_settings(material, particle_spacing),
            "transfer": TRANSFER_CODES[transfer],
            "base": BASE_CODES[base], "base_mu": float(base_friction),
            "x_lo": 0.0, "x_hi": grid.length, "y_lo": 0.0, "y_hi": grid.height,
            "gate_x": float(gate_x), "gate_y0": -math.inf if gate_speed == 0 else 0.0,
            "gate_speed": float(gate_speed), "gravity": float(gravity), "damping": float(damping),
            "local_damping": float(local_damping),
            "dt": self.dt, "flip": float(flip), "threads": self.threads,
            "sort_every": int(sort_every), "pressure": PRESSURE_CODES[pressure],
            "step_order": ORDER_CODES[step_order], "xpic_order": int(xpic_order),
            "xpic_every": int(xpic_every),
        }
        if math.isfinite(obstacle_x):
            self.settings.update(obstacle_x=float(obstacle_x), obstacle_top=float(obstacle_top),
                                 obstacle_friction=OBSTACLE_CODES[obstacle_friction],
                                 obstacle_mu=float(obstacle_mu))
        self.obstacle_impulse = np.zeros(3)   # the obstacle's impulse over the last advance
        self.g_node = np.zeros((grid.n_nodes, _core.G_NF))
        self.g_work = np.zeros(max(self.threads - 1, 0) * grid.n_nodes * _core.G_NF)
        # the nonlocal model's granular fluidity g [1/s] per particle (mpm/src/fluidity.h): its
        # state, carried from step to step (the grid solve's warm start); the hysteretic
        # mu(I)'s state g = gdot / mu (0: at rest, -1: stress-free; constitutive.h 7.), every
        # particle at rest at the start; None for the others
        self.p_g = (np.zeros(particles.n)
                    if material.model == "nonlocal" or material.hysteretic else None)
        if material.packing_state:   # the dilatant mu(I)'s packing: the settled one at the start
            self.p_g = np.full(particles.n, material.settled_packing)
        self.t = 0.0
        self.steps = 0
        self.ke_max = 0.0       # the largest grid kinetic energy of the last advance
        self._check_inside()

    def _check_inside(self):
        x = self.particles.x
        if np.any(x[:, 0] < 0) or np.any(x[:, 0] > self.grid.length) or np.any(x[:, 1] < 0) \
                or np.any(x[:, 1] > self.grid.height):
            raise ValueError("particles must start inside the domain [0, length] x [0, height]")

    def advance(self, n_steps: int) -> None:
        """Run ``n_steps`` steps in C; raise :class:`SimulationError` naming the step.

        Sets :attr:`ke_max`, the largest grid kinetic energy 1/2 sum m_I |v_I|^2 over the
        steps run (0 when none is), for the rest detection of :mod:`mpm.rest`."""
        self.ke_max = 0.0
        self.obstacle_impulse = np.zeros(3)
        if n_steps <= 0:
            return
        settings = self.settings
        if "obstacle_x" in settings:     # the array the C loop adds the impulse to (not kept in
            settings = {**settings, "obstacle_impulse": self.obstacle_impulse}  # the settings)
        status, done, bad, self.ke_max = _core.advance(self.particles.as_tuple(), self.g_node, self.g_work,
                                          settings, self.t, int(n_steps), self.p_g)
        self.steps += done
        self.t += done * self.dt
        if status != _core.STATUS_OK:
            step = self.steps + 1
            what = ("left the grid" if status == _core.STATUS_LEFT_GRID
                    else "reached a non-finite value")
            x = self.particles.x[bad]
            raise SimulationError(
                f"particle {bad} {what} at step {step} (t = {self.t + self.dt:.6g} s, "
                f"x = ({x[0]:.4g}, {x[1]:.4g}) m); the time step or the material is unstable")

    def steps_until(self, t: float) -> int:
        """Whole steps from now to time ``t`` (rounded to the nearest step)."""
        return max(int(round((t - self.t) / self.dt)), 0)

    def kinetic_energy(self) -> float:
        """Total kinetic energy 1/2 sum m |v|^2 [J per m (plane) or per radian (axisym)]."""
        p = self.particles
        return 0.5 * float(np.sum(p.mass * np.einsum("ij,ij->i", p.v, p.v)))

    def total_mass(self) -> float:
        return float(np.sum(self.particles.mass))

    def release_gate(self) -> None:
        """Remove the gate (the next step runs without it)."""
        self.settings["gate_x"] = math.inf
