"""The admissible Fourier modes of the periodic box, per family, and what the fastest one does.

The box W x H x L admits k = 2 pi (i/W, j/H, l/L). Families: vertical (0, j, 0), horizontal
(i, 0, 0) and oblique (i, j, 0) with i, j >= 1. Modes are taken in the x-y plane: the uniform state
is isotropic about the vertical, so (i, j, l) is the mode of horizontal wavenumber
2 pi sqrt((i/W)^2 + (l/L)^2) turned about y (exactly so in the continuum; on the grid to within its
anisotropy); (-i, j) and (i, -j) are mirror images or complex conjugates of (i, j). Only modes the
field grid holds are admissible: |i| < NX/2, |j| < NY/2 (the grid's checkerboard at k dx = pi is
Rhie-Chow's to damp, not a wave).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .linear import NAMES, N1, N2, P, TH, Linearization

FAMILIES = ("vertical", "horizontal", "oblique")
BASES = ("grid", "continuum")


def indices(cells, family: str) -> np.ndarray:
    """Integer mode numbers (i, j, 0) of one family for a grid of ``cells`` (NX, NY, NZ)."""
    imax, jmax = (cells[0] - 1) // 2, (cells[1] - 1) // 2
    if family == "vertical":
        out = [(0, j, 0) for j in range(1, jmax + 1)]
    elif family == "horizontal":
        out = [(i, 0, 0) for i in range(1, imax + 1)]
    elif family == "oblique":
        out = [(i, j, 0) for i in range(1, imax + 1) for j in range(1, jmax + 1)]
    else:
        raise ValueError(family)
    return np.array(out, dtype=int).reshape(-1, 3)


def wavevectors(box, index) -> np.ndarray:
    """k = 2 pi (i/W, j/H, l/L) [m^-1] for integer mode numbers ``index`` (m, 3)."""
    return 2.0 * np.pi * np.asarray(index, dtype=float) / np.asarray(box.size, dtype=float)


def spacing(box) -> tuple:
    """The field grid's cell sizes (dx, dy, dz) [m]."""
    return tuple(float(s) / c for s, c in zip(box.size, box.cells))


@dataclass(frozen=True)
class Mode:
    """One admissible Fourier mode and its fastest root."""

    family: str
    index: tuple           # (i, j, l) [-]
    wavevector: tuple      # [m^-1]
    growth_rate: float     # Re s [s^-1]
    frequency: float       # Im s [rad s^-1]
    phase_speed: float     # -Im s/|k| along k, in the frame of zero mixture momentum [m s^-1]
    phase_speed_lab: float  # the same in the lab frame [m s^-1]
    eigenvector: dict = field(default_factory=dict)   # name -> (amplitude, phase [deg])

    def to_dict(self) -> dict:
        return {"family": self.family, "index": list(self.index), "wavevector": list(self.wavevector),
                "wavelength": 2 * np.pi / float(np.linalg.norm(self.wavevector)),
                "growth_rate": self.growth_rate, "frequency": self.frequency,
                "phase_speed": self.phase_speed, "phase_speed_lab": self.phase_speed_lab,
                "eigenvector": {k: {"amplitude": a, "phase_deg": ph} for k, (a, ph) in self.eigenvector.items()}}


def describe_vector(lin: Linearization, vec) -> dict:
    """An eigenvector as amplitudes and phases per field, normalised to a solid-fraction amplitude
    of 1 (phase 0 at phi'): n_i' as phi_i' [-], velocities [m s^-1], theta' [m^2 s^-2], p' [Pa].
    A mode that does not move phi (a shear wave) is normalised by its largest velocity instead."""
    v1 = lin.physics.v_1
    phi_1, phi_2 = vec[N1] * v1, 2.0 * vec[N2] * v1
    ref = phi_1 + phi_2
    speeds = vec[2:11]
    if abs(ref) < 1e-6 * float(np.max(np.abs(speeds))) * lin.base.phi / max(abs(lin.base.u[2] - lin.base.u[0]), 1e-3):
        ref = speeds[int(np.argmax(np.abs(speeds)))]
    values = {"phi_1": phi_1, "phi_2": phi_2}
    for i, name in enumerate(NAMES[2:11]):
        values[name] = vec[2 + i]
    values["theta"] = vec[TH]
    values["p"] = vec[P]
    return {k: (float(abs(v / ref)), float(np.degrees(np.angle(v / ref)))) for k, v in values.items()
            if k not in ("u_1z", "u_2z", "u_gz")}


@dataclass
class FamilyScan:
    """Every admissible mode of one family: indices, wavevectors, fastest roots."""

    family: str
    index: np.ndarray
    k: np.ndarray
    s: np.ndarray          # the fastest root per mode [s^-1]

    def fastest(self) -> int | None:
        return None if len(self.s) == 0 else int(np.nanargmax(self.s.real))


def scan(lin: Linearization, box, family: str, basis: str) -> FamilyScan:
    """The fastest root of every admissible mode of ``family`` on ``basis`` ("grid" or "continuum")."""
    idx = indices(box.cells, family)
    k = wavevectors(box, idx)
    if len(k) == 0:
        return FamilyScan(family, idx, k, np.zeros(0, dtype=complex))
    s = lin.spectra(k, spacing(box) if basis == "grid" else None)[:, 0]
    return FamilyScan(family, idx, k, s)


def mode_at(lin: Linearization, box, family: str, index, basis: str) -> Mode:
    """The fastest root of one mode with its eigenvector."""
    k = wavevectors(box, np.atleast_2d(index))
    s, vec = lin.spectra(k, spacing(box) if basis == "grid" else None, vectors=True)
    root = s[0, 0]
    kn = float(np.linalg.norm(k[0]))
    speed = -root.imag / kn
    lab = speed + lin.base.frame * k[0, 1] / kn
    return Mode(family, tuple(int(v) for v in np.ravel(index)), tuple(float(v) for v in k[0]), float(root.real),
                float(root.imag), float(speed), float(lab), describe_vector(lin, vec[0, :, 0]))


def smallest_unstable(lin: Linearization, box, axis: int, basis: str, samples: int = 400) -> float | None:
    """The smallest box length along ``axis`` (0: width, 1: height) [m] that admits a growing mode
    of that axis' family, or None when no wavelength grows.

    On the grid (cell size h fixed) a box of N cells admits theta = k h = 2 pi j / N; the growth
    depends on theta only, so the answer is the smallest N whose admitted thetas reach the growing
    set. In the continuum a box of length X admits k = 2 pi j / X: X = 2 pi / (largest growing k),
    scanned up to the grid's shortest wave (what the box's field grid can hold)."""
    h = spacing(box)[axis]
    theta = np.linspace(np.pi / samples, np.pi * (1 - 1.0 / samples), samples)
    k = np.zeros((samples, 3))
    k[:, axis] = theta / h
    s = lin.spectra(k, spacing(box) if basis == "grid" else None)[:, 0].real
    grows = s > 0
    if not grows.any():
        return None
    if basis == "continuum":
        return float(2 * np.pi / k[grows, axis].max())
    for n in range(3, 100 * max(box.cells[axis], 2)):
        th = 2 * np.pi * np.arange(1, (n - 1) // 2 + 1) / n
        if len(th) and np.any(np.interp(th, theta, s) > 0):
            return n * h
    return None


def fastest(lin, box, basis) -> tuple:
    """(growth rate [s^-1], family, index) of the fastest admissible mode on ``basis``."""
    best = (-np.inf, None, None)
    for family in FAMILIES:
        sc = scan(lin, box, family, basis)
        i = sc.fastest()
        if i is not None and sc.s[i].real > best[0]:
            best = (float(sc.s[i].real), family, tuple(int(v) for v in sc.index[i]))
    return best


__all__ = ["FAMILIES", "BASES", "Mode", "FamilyScan", "indices", "wavevectors", "spacing", "scan", "mode_at",
           "smallest_unstable", "describe_vector", "fastest"]
