"""The state of a field scene: cell and face arrays, time, and what is derived from them.

Phases are indexed 0 = singlets, 1 = doublets, 2 = gas. Velocities are stored per phase and per
resolved component (``u[k][c]``, length N), in the solved frame (zero mixture momentum, docs/model.md
s3); ``flux[k][a]`` is phase k's normal velocity on the faces of axis a [m s^-1] (the Rhie-Chow
face velocity that carries its volume fraction). ``p`` is the periodic part of the gas pressure
[Pa] (total P_g = p - G y), its box mean fixed to 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import Grid

PHASES = ("singlet", "doublet", "gas")
VELOCITY_NAMES = ("u_1", "u_2", "u_g")
#: the phase indices of every per-phase list (u[k], flux[k], alpha[k]), and the solid ones
SINGLETS, DOUBLETS, GAS = 0, 1, 2
SOLIDS = (SINGLETS, DOUBLETS)


@dataclass
class FieldState:
    """Everything a time step needs and a checkpoint keeps (SI units)."""

    grid: Grid
    t: float                     # simulated time [s]
    step: int                    # time steps taken
    dt: float                    # the next time step [s]
    n_1: np.ndarray              # singlet number density [m^-3]
    n_2: np.ndarray              # doublet number density [m^-3]
    u: list                      # u[k][c]: phase k's velocity component c [m s^-1]
    theta: np.ndarray            # granular temperature [m^2 s^-2]
    p: np.ndarray                # periodic gas pressure [Pa]
    flux: list                   # flux[k][a]: phase k's face velocity on axis-a faces [m s^-1]

    @classmethod
    def uniform(cls, grid: Grid, *, n_1, theta, dt, perturbation=0.0, seed=0) -> "FieldState":
        """The paper's initial state: uniform singlets, no doublets, everything at rest;
        ``perturbation``: n_1 times (1 + perturbation x zero-mean unit noise), so the box's solid
        fraction stays exactly as given."""
        n, d = grid.n, grid.dim
        zeros = [[np.zeros(n) for _ in range(d)] for _ in PHASES]
        singlets = np.full(n, float(n_1))
        if perturbation > 0.0:
            noise = np.random.default_rng(seed).standard_normal(n)
            singlets = singlets * (1.0 + perturbation * (noise - noise.mean()))
        return cls(grid, 0.0, 0, float(dt), singlets, np.zeros(n),
                   zeros, np.full(n, float(theta)), np.zeros(n),
                   [[np.zeros(n) for _ in range(d)] for _ in PHASES])

    @classmethod
    def steady(cls, grid: Grid, base, *, dt, perturbation=0.0, seed=0) -> "FieldState":
        """The uniform steady state ``base`` (a cohfipy.stability.BaseState: the homogeneous
        scene's end state in the zero-momentum frame) on every cell, n_1 seeded as in
        :meth:`uniform`."""
        st = cls.uniform(grid, n_1=base.n_1, theta=base.theta, dt=dt, perturbation=perturbation, seed=seed)
        st.n_2 = np.full(grid.n, float(base.n_2))
        for k in range(len(PHASES)):
            st.u[k][grid.vertical] = np.full(grid.n, float(base.u[k]))
            st.flux[k][grid.vertical] = np.full(grid.n, float(base.u[k]))
        return st

    def add_mode(self, k, vector) -> "FieldState":
        """Add the Fourier mode Re(vector exp(i k.x)) in place: ``k`` (k_x, k_y, k_z) [m^-1],
        ``vector`` the 13 complex amplitudes of cohfipy.stability.NAMES (n_1, n_2 [m^-3], the
        velocities of singlets, doublets and gas [m s^-1], theta [m^2 s^-2], p [Pa]); face
        velocities take the mode at the face centres. Returns self."""
        g = self.grid
        axes = g.axes                                   # the box axes the grid resolves
        kk = np.array([k[a] for a in axes], dtype=float)
        at = lambda pos: np.exp(1j * (kk @ pos))        # noqa: E731
        centres = g.centers
        wave = lambda i, pos: np.real(vector[i] * at(pos))   # noqa: E731
        self.n_1 = self.n_1 + wave(0, centres)
        self.n_2 = self.n_2 + wave(1, centres)
        for phase in range(len(PHASES)):
            for c, axis in enumerate(axes):
                shift = np.zeros((len(axes), 1))
                shift[c] = 0.5 * g.spacing[c]
                self.u[phase][c] = self.u[phase][c] + wave(2 + 3 * phase + axis, centres)
                self.flux[phase][c] = self.flux[phase][c] + wave(2 + 3 * phase + axis, centres + shift)
        self.theta = self.theta + wave(11, centres)
        self.p = self.p + wave(12, centres)
        return self

    def copy(self) -> "FieldState":
        return FieldState(self.grid, self.t, self.step, self.dt, self.n_1.copy(), self.n_2.copy(),
                          [[c.copy() for c in uk] for uk in self.u], self.theta.copy(), self.p.copy(),
                          [[f.copy() for f in fk] for fk in self.flux])

    # ------------------------------------------------------------------ derived fields
    def fractions(self, v_1: float):
        """(phi_1, phi_2, eps_g) per cell for singlet volume v_1 [m^3]."""
        phi_1, phi_2 = self.n_1 * v_1, 2.0 * self.n_2 * v_1
        return phi_1, phi_2, 1.0 - phi_1 - phi_2

    def arrays(self) -> dict:
        """The state as named arrays (checkpoints); velocities as (phase, component, N)."""
        return dict(t=np.array(self.t), step=np.array(self.step), dt=np.array(self.dt), n_1=self.n_1,
                    n_2=self.n_2, u=np.array(self.u), theta=self.theta, p=self.p, flux=np.array(self.flux))

    @classmethod
    def from_arrays(cls, grid: Grid, data) -> "FieldState":
        u, flux = np.asarray(data["u"], dtype=float), np.asarray(data["flux"], dtype=float)
        shape = (len(PHASES), grid.dim, grid.n)
        if u.shape != shape or flux.shape != shape or np.shape(data["n_1"]) != (grid.n,):
            raise ValueError(f"arrays of shape {u.shape} do not fit a grid of {grid.cells} cells")
        return cls(grid, float(data["t"]), int(data["step"]), float(data["dt"]),
                   np.array(data["n_1"], dtype=float), np.array(data["n_2"], dtype=float),
                   [[np.array(c) for c in uk] for uk in u], np.array(data["theta"], dtype=float),
                   np.array(data["p"], dtype=float), [[np.array(f) for f in fk] for fk in flux])


__all__ = ["FieldState", "PHASES", "VELOCITY_NAMES", "SINGLETS", "DOUBLETS", "GAS", "SOLIDS"]
