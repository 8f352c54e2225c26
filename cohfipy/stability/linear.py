"""Linear stability of the uniform state: Fourier modes exp(i k.x + s t) of every balance.

About the homogeneous steady state (the 0-D scene's end state, in the zero-momentum frame) all
balances of docs/model.md s2 are linearised for a wavevector k: population, the momenta of the three
phases (three components each), the granular energy with conduction, and the gas with the volume
constraint. Unknowns x = (n_1', n_2', u_1', u_2', u_g', theta', p'), 13 in all. The constraint has
no time derivative, so each k gives a generalised eigenproblem A x = s B x.

Every closure derivative comes from :class:`cohfipy.physics.Physics` by the complex step (the
local sources, the solids pressure): no formula is typed twice. Gradient terms use the base
state's transport coefficients (their derivatives multiply zero base gradients).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..differentiable import COMPLEX_STEP
from ..physics import Physics

NAMES = ("n_1", "n_2", "u_1x", "u_1y", "u_1z", "u_2x", "u_2y", "u_2z", "u_gx", "u_gy", "u_gz", "theta", "p")
N1, N2, U1, U2, UG, TH, P = 0, 1, 2, 5, 8, 11, 12


@dataclass(frozen=True)
class BaseState:
    """The uniform state linearised about (SI; velocities in the zero-momentum frame, along y)."""

    n_1: float
    n_2: float
    u: tuple            # vertical velocities of singlets, doublets, gas [m s^-1]
    theta: float
    G: float
    phi: float
    frame: float = 0.0  # the lab-frame velocity of this frame (add it to get lab velocities) [m s^-1]


def base_state(scene, result=None) -> BaseState:
    """The homogeneous scene's end state, shifted to the frame of zero mixture momentum
    (``result``: the scene's homogeneous run, if it has been run already)."""
    from .. import homogeneous

    res = homogeneous.run(scene) if result is None else result
    s = res.series
    phys = Physics(scene)
    n_1, n_2, theta = s["n_1"][-1], s["n_2"][-1], s["theta"][-1]
    lab = (s["u_1"][-1], s["u_2"][-1], s["u_g"][-1])
    mass = (phys.rho_s * n_1 * phys.v_1, phys.rho_s * 2 * n_2 * phys.v_1,
            phys.rho_g * (1 - scene.solids_fraction))
    c = sum(m * u for m, u in zip(mass, lab)) / sum(mass)
    return BaseState(float(n_1), float(n_2), tuple(float(u - c) for u in lab), float(theta),
                     float(phys.mean_pressure_gradient(scene.solids_fraction)), scene.solids_fraction, float(c))


class Symbols:
    """What each derivative becomes for Fourier modes exp(i k.x), for one or many wavevectors.

    Continuum (``spacing=None``): grad = i k [m^-1], laplacian = |k|^2 (the symbol of -div grad)
    [m^-2], conv[p] = i k.u_p (convection by the base velocity of phase p) [s^-1], grad_div = k k^T
    (the symbol of -grad div) [m^-2]. On the field scenes' periodic grid (cell sizes ``spacing``),
    with theta_a = k_a dx_a: central cell gradients and face averages give grad_a = i sin(theta_a)/dx_a,
    the two-point Laplacian 4 sin^2(theta_a/2)/dx_a^2, and first-order upwind convection adds to the
    central symbol its numerical diffusion 2 |u_a| sin^2(theta_a/2)/dx_a (``scheme="central"``:
    none). Left out: the Rhie-Chow
    pressure smoothing, O(dt k^4 dx^2) (it only matters at the grid's checkerboard, theta_a = pi,
    which is therefore not an admissible mode), and the time discretisation (implicit Euler's growth
    ln|1/(1 - s dt)|/dt = s + O(s^2 dt)).

    ``k``: shape (3,) or (m, 3). ``velocities``: the base velocity vectors of the three phases.
    """

    N = 16   # grad (3), laplacian, conv (3), grad_div (9)

    def __init__(self, k, velocities, spacing=None, scheme="upwind"):
        k = np.asarray(k, dtype=float)
        u = np.asarray(velocities, dtype=float)          # (3 phases, 3 components)
        if spacing is None:
            self.grad = 1j * k
            self.laplacian = np.sum(k * k, axis=-1)
            diffusive = np.zeros_like(k)
        else:
            h = np.asarray(spacing, dtype=float)
            theta = k * h
            self.grad = 1j * np.sin(theta) / h
            half = np.sin(0.5 * theta) ** 2
            self.laplacian = np.sum(4.0 * half / h ** 2, axis=-1)
            diffusive = 2.0 * half / h if scheme == "upwind" else np.zeros_like(k)
        self.conv = self.grad @ u.T + diffusive @ np.abs(u).T
        self.grad_div = -self.grad[..., :, None] * self.grad[..., None, :]

    def vector(self) -> np.ndarray:
        """The N symbols in a row (or one row per wavevector)."""
        lead = self.grad.shape[:-1]
        return np.concatenate([self.grad, self.laplacian[..., None] * np.ones(lead + (1,)), self.conv,
                               self.grad_div.reshape(lead + (9,))], axis=-1)

    @classmethod
    def unit(cls, m: int) -> "Symbols":
        """Every symbol zero but the m-th, which is one (to take the balances apart term by term)."""
        out = cls.__new__(cls)
        v = np.zeros(cls.N, dtype=complex)
        if m >= 0:
            v[m] = 1.0
        out.grad, out.laplacian, out.conv, out.grad_div = v[:3], v[3], v[4:7], v[7:].reshape(3, 3)
        return out


class Linearization:
    """The linearised balances of one scene about its uniform steady state.

    ``freeze_theta``: hold theta' = 0 (the classic two-fluid analysis with a frozen granular
    temperature). ``freeze_population``: the aggregation and breakage rates do not respond to the
    perturbation (their derivatives are dropped from the population balances; the momentum the
    transfer carries still responds): together with ``freeze_theta`` the classic two-fluid model.
    A species absent from the base state (no doublets in a non-cohesive scene) has
    no perturbation: its unknowns are dropped.
    """

    def __init__(self, scene, base: BaseState | None = None, *, freeze_theta: bool = False,
                 freeze_population: bool = False):
        self.scene = scene
        self.scheme = scene.numerics.convection   # the field scenes' convection, for the grid symbols
        self.physics = Physics(scene)
        self.base = base_state(scene) if base is None else base
        drop = set()
        if self.base.n_2 == 0.0:
            drop |= {N2, U2, U2 + 1, U2 + 2}
        if freeze_theta:
            drop.add(TH)
        if scene.gas is None:   # a granular gas: no gas phase, no volume constraint, no pressure
            drop |= {UG, UG + 1, UG + 2, P}
        self.active = np.array([i for i in range(13) if i not in drop])
        self.state = np.array([self.base.n_1, self.base.n_2, 0.0, self.base.u[0], 0.0, 0.0, self.base.u[1], 0.0,
                               0.0, self.base.u[2], 0.0, self.base.theta])
        self.local, self.jacobian = self._local_jacobian()
        if freeze_population:
            self.jacobian[[N1, N2], :] = 0.0   # aggregation and breakage do not respond to the mode
        loc = self.physics.local(self.base.n_1, self.base.n_2, self.base.theta, abs(self.base.u[2] - self.base.u[0]),
                                 abs(self.base.u[2] - self.base.u[1]), abs(self.base.u[0] - self.base.u[1]),
                                 phi=self.base.phi, transport=True)
        self.kinetic = loc.kinetic
        self.pressure_gradient = self._pressure_derivatives()

    # ------------------------------------------------------------------ closures, by complex step
    def _local(self, x):
        """Local terms at the state x (12 entries): dn_1/dt, dn_2/dt, the velocity-form forces per
        volume of each phase (momentum source minus u_k times its mass source), the energy source."""
        ph = self.physics
        u1, u2, ug = x[2:5], x[5:8], x[8:11]
        phi = self.base.phi + (x[0] - self.base.n_1) * ph.v_1 + 2 * (x[1] - self.base.n_2) * ph.v_1
        src = ph.sources(x[0], x[1], u1, u2, ug, x[11], self.base.G, phi=phi, transport=False)
        mass_1, mass_2 = ph.m_1 * src.n_1, ph.m_2 * src.n_2
        f1 = [src.mom_1[c] - u1[c] * mass_1 for c in range(3)]
        f2 = [src.mom_2[c] - u2[c] * mass_2 for c in range(3)]
        return np.array([src.n_1, src.n_2, *f1, *f2, *src.mom_g, src.energy], dtype=complex)

    def _local_jacobian(self):
        x0 = self.state.astype(complex)
        f0 = np.real(self._local(x0))
        jac = np.zeros((12, 12))
        for j in range(12):
            h = COMPLEX_STEP * max(abs(self.state[j]), 1.0)
            x = x0.copy()
            x[j] += 1j * h
            jac[:, j] = np.imag(self._local(x)) / h
        return f0, jac

    def _pressure_derivatives(self):
        """d P_s / d (n_1, n_2, theta) [Pa per unit] of the kinetic closure, by complex step."""
        ph, b = self.physics, self.base
        out = []
        for j, value in enumerate((b.n_1, b.n_2, b.theta)):
            args = [complex(b.n_1), complex(b.n_2), complex(b.theta)]
            h = COMPLEX_STEP * max(abs(value), 1.0)
            args[j] += 1j * h
            phi = b.phi + (args[0] - b.n_1) * ph.v_1 + 2 * (args[1] - b.n_2) * ph.v_1
            loc = ph.local(args[0], args[1], args[2], abs(b.u[2] - b.u[0]), abs(b.u[2] - b.u[1]),
                           abs(b.u[0] - b.u[1]), phi=phi, transport=True)
            out.append(float(np.imag(loc.kinetic.pressure) / h))
        return np.array(out)

    # ------------------------------------------------------------------ one wavevector
    @property
    def velocities(self) -> np.ndarray:
        """The base velocity vectors of singlets, doublets and gas [m s^-1] (vertical: y)."""
        return np.array([[0.0, u, 0.0] for u in self.base.u])

    def matrices(self, k, spacing=None) -> tuple:
        """(A, B) of A x = s B x for the wavevector k = (k_x, k_y, k_z) [m^-1].

        ``spacing`` (dx, dy, dz) [m]: the balances as the field scenes discretise them on that
        grid instead of the continuum (see :class:`Symbols`)."""
        return self._assemble(Symbols(k, self.velocities, spacing, self.scheme))

    def _assemble(self, sym) -> tuple:
        """(A, B) for one set of symbols; every entry of A is linear in them."""
        ph, b, kin = self.physics, self.base, self.kinetic
        v1 = ph.v_1
        alpha = (b.n_1 * v1, 2 * b.n_2 * v1, 1 - b.phi)
        rho = (ph.rho_s, ph.rho_s, ph.rho_g)
        ik, k2 = sym.grad, sym.laplacian
        A = np.zeros((13, 13), dtype=complex)
        B = np.zeros((13, 13), dtype=complex)
        A[:12, :12] = self.jacobian
        # d alpha_k / d (n_1, n_2)
        dalpha = np.array([[v1, 0.0], [0.0, 2 * v1], [-v1, -2 * v1]])
        # population: s n_i' = -i k.(n_i u_i' + u_i n_i') + local
        for i, (row, n0, u_idx) in enumerate(((N1, b.n_1, U1), (N2, b.n_2, U2))):
            B[row, row] = 1.0
            A[row, row] -= sym.conv[i]
            A[row, u_idx:u_idx + 3] -= n0 * ik
        # momentum (velocity form): rho alpha s u' = -rho alpha (i k.u0) u' - alpha i k p' + stresses + local
        for kk, start in enumerate((U1, U2, UG)):
            for c in range(3):
                row = start + c
                B[row, row] = rho[kk] * alpha[kk]
                A[row, row] -= rho[kk] * alpha[kk] * sym.conv[kk]
                A[row, P] -= alpha[kk] * ik[c]
            if kk < 2:
                share = alpha[kk] / b.phi
                for c in range(3):
                    row = start + c
                    # solids pressure: -(alpha/phi) i k_c P_s'
                    A[row, N1] -= share * ik[c] * self.pressure_gradient[0]
                    A[row, N2] -= share * ik[c] * self.pressure_gradient[1]
                    A[row, TH] -= share * ik[c] * self.pressure_gradient[2]
                    # div((alpha/phi) tau_s(u_1)): -mu k^2 u_1c' - (mu + lambda) k_c (k.u_1')
                    A[row, U1 + c] -= share * kin.mu_s * k2
                    A[row, U1:U1 + 3] -= share * (kin.mu_s + kin.lambda_s) * sym.grad_div[c]
            else:
                visc = alpha[2] * ph.mu_g
                for c in range(3):
                    row = start + c
                    A[row, UG + c] -= visc * k2
                    A[row, UG:UG + 3] -= visc / 3.0 * sym.grad_div[c]
        # granular energy: (3/2) rho_s [s (phi theta)' + i k.(phi theta u_1)'] = ...
        c15 = 1.5 * ph.rho_s
        dphi = np.array([v1, 2 * v1])
        B[TH, TH] = c15 * b.phi
        B[TH, N1:N2 + 1] += c15 * b.theta * dphi
        A[TH, TH] -= c15 * b.phi * sym.conv[0]
        A[TH, N1:N2 + 1] -= c15 * b.theta * sym.conv[0] * dphi
        A[TH, U1:U1 + 3] -= c15 * b.phi * b.theta * ik
        A[TH, U1:U1 + 3] -= kin.pressure * ik + c15 * b.phi * b.theta * kin.zeta_U * ik   # P_s div u, zeta_U
        A[TH, TH] -= kin.kappa_theta * k2
        A[TH, N1:N2 + 1] -= kin.mu_n * k2 * np.array([1.0, 2.0])                          # n_eq = n_1 + 2 n_2
        # the volume constraint: i k . sum_k (alpha_k u_k' + u_k alpha_k') = 0
        for kk, start in enumerate((U1, U2, UG)):
            A[P, start:start + 3] += alpha[kk] * ik
            A[P, N1:N2 + 1] += sym.conv[kk] * dalpha[kk]
        return A, B

    def scales(self) -> np.ndarray:
        """The size of each unknown (number densities, velocities, theta, pressure) that makes the
        scaled problem O(1): its entries span 1e-14 ... 1e5 in SI, too much for the QZ algorithm."""
        ph, b = self.physics, self.base
        n_ref = b.phi / ph.v_1
        speed = max(abs(b.u[2] - b.u[0]), 1e-3)
        pressure = ph.rho_s * b.phi * 9.81 * 1e-3
        return np.array([n_ref, n_ref] + [speed] * 9 + [b.theta, pressure])

    def eigen(self, k, spacing=None) -> tuple:
        """(eigenvalues s [s^-1], eigenvectors as columns, in SI, all 13 unknowns; dropped ones 0)
        of the finite modes at k, in the continuum or on a grid of cell sizes ``spacing`` [m]."""
        A, B = self.matrices(k, spacing)
        act = self.active
        A, B = A[np.ix_(act, act)], B[np.ix_(act, act)]
        d = self.scales()[act]
        A, B = A * d[None, :], B * d[None, :]
        rows = np.maximum(np.max(np.abs(B), axis=1), np.max(np.abs(A), axis=1) * 1e-3)
        if P in act:
            p_row = int(np.where(act == P)[0][0])
            rows[p_row] = np.max(np.abs(A[p_row]))
        A, B = A / rows[:, None], B / rows[:, None]
        s, vec = scipy.linalg.eig(A, B)
        finite = np.isfinite(s) & (np.abs(s) < 1e12)
        s, vec = s[finite], vec[:, finite] * d[:, None]
        full = np.zeros((13, vec.shape[1]), dtype=complex)
        full[act] = vec
        order = np.argsort(-s.real)
        return s[order], full[:, order]

    def _pieces(self) -> tuple:
        """A = A_0 + sum_m symbol_m A_m and the constant B, taken apart once per base state."""
        if getattr(self, "_cached_pieces", None) is None:
            a_0, b = self._assemble(Symbols.unit(-1))
            parts = np.array([self._assemble(Symbols.unit(m))[0] - a_0 for m in range(Symbols.N)])
            act = self.active
            self._cached_pieces = (a_0[np.ix_(act, act)], parts[:, act][:, :, act], b[np.ix_(act, act)])
        return self._cached_pieces

    def spectra(self, ks, spacing=None, *, vectors=False, shift=-0.7371):
        """Eigenvalues [s^-1] of many wavevectors at once (``ks``: (m, 3) [m^-1]), one row each,
        largest real part first, padded with NaN; with ``vectors`` also the eigenvectors (SI,
        (m, 13, modes)). Batched: the eigenvalues mu of (A - shift B)^-1 B are 1/(s - shift), and
        B's null space (the constraint) gives mu = 0, s infinite, dropped. Velocity components
        normal to every k and to gravity decouple exactly (the base flow is vertical, the slip's
        magnitude is stationary in them) and are solved as their own block. Agrees with
        :meth:`eigen` (the QZ algorithm, one k at a time, all unknowns together) to round-off."""
        ks = np.atleast_2d(np.asarray(ks, dtype=float))
        a_0, parts, b = self._pieces()
        sym = Symbols(ks, self.velocities, spacing, self.scheme).vector()
        a = a_0[None] + np.einsum("km,mij->kij", sym, parts)
        d = self.scales()[self.active]
        a, bb = a * d, np.broadcast_to(b * d, a.shape)
        blocks = []
        rest = np.ones(len(self.active), dtype=bool)
        for axis in (0, 2):
            if np.all(ks[:, axis] == 0.0):
                comp = np.isin(self.active, [U1 + axis, U2 + axis, UG + axis])
                blocks.append(comp)
                rest &= ~comp
        blocks.append(rest)
        values, vecs = [], []
        for mask in blocks:
            members = self.active[mask]
            sb, vb = _batched_eig(a[:, mask][:, :, mask], bb[:, mask][:, :, mask], shift, vectors,
                                  pressure_row=int(np.where(members == P)[0][0]) if P in members else None)
            values.append(sb)
            if vectors:
                full = np.zeros((len(ks), len(self.active), sb.shape[1]), dtype=complex)
                full[:, mask] = vb
                vecs.append(full)
        s = np.concatenate(values, axis=1)
        bad = np.isnan(s)
        order = np.argsort(np.where(bad, np.inf, -s.real), axis=1)
        s = np.take_along_axis(s, order, axis=1)
        if not vectors:
            return s
        vec = np.take_along_axis(np.concatenate(vecs, axis=2), order[:, None, :], axis=2) * d[None, :, None]
        full = np.zeros((len(ks), 13, vec.shape[2]), dtype=complex)
        full[:, self.active] = vec
        return s, full

    def growth_rate(self, k, spacing=None) -> complex:
        """The eigenvalue of largest real part at k [s^-1]."""
        s, _ = self.eigen(k, spacing)
        return s[0]


def _batched_eig(a, b, shift, vectors, pressure_row=None):
    """Finite eigenvalues of a x = s b x for a stack of matrices (NaN where infinite), rows
    scaled to O(1) first (the pressure row, b = 0, by a alone)."""
    rows = np.maximum(np.max(np.abs(b), axis=2), 1e-3 * np.max(np.abs(a), axis=2))
    if pressure_row is not None:
        rows[:, pressure_row] = np.max(np.abs(a[:, pressure_row]), axis=1)
    a, b = a / rows[:, :, None], b / rows[:, :, None]
    m = np.linalg.solve(a - shift * b, b)
    if vectors:
        mu, vec = np.linalg.eig(m)
    else:
        mu, vec = np.linalg.eigvals(m), None
    with np.errstate(divide="ignore", invalid="ignore"):
        s = shift + 1.0 / mu
    bad = (np.abs(mu) <= 1e-13 * np.max(np.abs(mu), axis=1, keepdims=True)) | ~(np.abs(s) < 1e12)
    return np.where(bad, np.nan, s), vec


__all__ = ["BaseState", "base_state", "Linearization", "NAMES", "Symbols"]
