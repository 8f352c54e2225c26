"""Manufactured solutions for each balance of the field solver, with the observed order of accuracy.

Each balance's own assembly (cohfipy.fields.population/momentum/energy/gas) is given smooth
periodic coefficients and the source that makes a chosen smooth field its exact steady solution;
the discrete solution's error is measured on four grids and its order fitted with np.polyfit:
first order for the terms with upwind convection (population, energy, momentum), second order for
the pressure-correction Poisson equation and the diffusion and stress terms alone. The population
and momentum balances conserve what they move (particle volume, mixture momentum), so their steady
problems are singular: they take one time step of dt = 1 ms from the exact solution, with the
manufactured source; the energy balance (with its sink) is solved steady.
"""
from types import SimpleNamespace

import numpy as np

from cohfipy.fields import energy, gas, momentum, population
from cohfipy.fields.context import Context
from cohfipy.fields.grid import Grid
from cohfipy.fields.operators import Stencil
from cohfipy.params import Box

H, W = 1.4375e-2, 0.3234375e-2
GRIDS = (16, 32, 64, 128)
BIG_DT = 1e30        # steady state: V/dt terms ~ 1e-30 of the rest
STEP = 1e-3          # one step from the exact solution, for the balances that conserve what they move


def column(n):
    return Grid.of(Box(size=(W, H, W), cells=(1, n, 1)), "1d")


def plane(n):
    return Grid.of(Box(size=(W, W, W), cells=(n, n, 1)), "2d")


def order(errors, sizes=GRIDS):
    return -np.polyfit(np.log(sizes), np.log(errors), 1)[0]


def y_of(g):
    return g.centers[g.vertical] if g.dim > 1 else g.centers[0]


def faces_y(g):
    """Coordinates of the + faces of the vertical axis."""
    return y_of(g) + 0.5 * g.spacing[g.vertical if g.dim > 1 else 0]


K = 2 * np.pi / H
M_1 = 3.4315e-10    # singlet mass [kg] (64 um glass)


def fake_context(g, *, n_1, n_2, k_agg, k_brk, dt=BIG_DT):
    state = SimpleNamespace(n_1=n_1, n_2=n_2)
    return Context(g, None, state, SimpleNamespace(n_1=n_1, n_2=n_2), dt, 0.0, None, None, None, k_agg, k_brk, 0.0)


def test_population_manufactured_solution_first_order():
    """d(n_1 U_1)/dy = -2 k_agg n_1 + 2 k_brk n_2 + S_1, d(n_2 U_2)/dy = k_agg n_1 - k_brk n_2 + S_2."""
    errors = []
    for n in GRIDS:
        g = column(n)
        y, yf = y_of(g), faces_y(g)
        n1 = 1e10 * (1 + 0.3 * np.sin(K * y))
        n2 = 2e9 * (1 + 0.4 * np.cos(K * y))
        u1 = lambda z: 0.25 + 0.1 * np.cos(K * z)      # noqa: E731 - face velocities, never changing sign
        u2 = lambda z: 0.15 + 0.05 * np.sin(K * z)     # noqa: E731
        k_agg, k_brk = 3.0 + np.sin(K * y), 2.0 + 0.5 * np.cos(K * y)
        # exact derivatives of n u at the cells
        d1 = 1e10 * (0.3 * K * np.cos(K * y) * u1(y) + (1 + 0.3 * np.sin(K * y)) * (-0.1 * K * np.sin(K * y)))
        d2 = 2e9 * (-0.4 * K * np.sin(K * y) * u2(y) + (1 + 0.4 * np.cos(K * y)) * (0.05 * K * np.cos(K * y)))
        s1 = d1 + 2 * k_agg * n1 - 2 * k_brk * n2
        s2 = d2 - k_agg * n1 + k_brk * n2
        ctx = fake_context(g, n_1=n1, n_2=n2, k_agg=k_agg, k_brk=k_brk, dt=STEP)
        flux = [[u1(yf)], [u2(yf)], [0 * yf]]
        blk = population.assemble(ctx, flux)
        blk.fields[0].source(s1)
        blk.fields[1].source(s2)
        x = np.linalg.solve(blk.matrix().toarray(), blk.rhs()).reshape(-1, 2)
        errors.append(max(np.max(np.abs(x[:, 0] - n1)) / 1e10, np.max(np.abs(x[:, 1] - n2)) / 2e9))
    assert 0.9 < order(errors) < 1.2, errors


def test_pressure_correction_poisson_second_order():
    """div(D grad p) = f on a periodic plane: the pressure-correction operator (FiPy's
    DiffusionTerm with face coefficient D) converges at second order; mean removed."""
    errors = []
    for n in GRIDS:
        g = plane(n)
        x, y = g.centers
        k = 2 * np.pi / W
        p = np.sin(k * x) * np.cos(2 * k * y)
        D = lambda xx, yy: 1.0 + 0.5 * np.sin(k * xx + k * yy)   # noqa: E731
        # div(D grad p) analytically
        px, py = k * np.cos(k * x) * np.cos(2 * k * y), -2 * k * np.sin(k * x) * np.sin(2 * k * y)
        pxx, pyy = -k * k * p, -4 * k * k * p
        Dx = Dy = 0.5 * k * np.cos(k * x + k * y)
        f = D(x, y) * (pxx + pyy) + Dx * px + Dy * py
        faces = [D(x + 0.5 * g.spacing[0], y), D(x, y + 0.5 * g.spacing[1])]
        st = Stencil(g).diffusion(faces)
        st.rhs = -f * g.volume
        from cohfipy.fields.solvers import LinearSolver

        sol, _ = LinearSolver("pressure correction", "cg-rs", rtol=1e-12, singular=True).solve(st.matrix(), st.rhs)
        errors.append(np.max(np.abs(sol - (p - p.mean()))))
    assert 1.9 < order(errors) < 2.1, errors


def test_rhie_chow_face_velocities_do_not_checkerboard():
    """A checkerboard pressure has a zero central cell gradient (invisible to the cells), but the
    Rhie-Chow face velocity sees it: U_f = mean(u) - d (dp/dn|_f - mean(dp/dx)) moves against it."""
    g = column(8)
    p = np.array([1.0, -1.0] * 4)
    ctx = SimpleNamespace(grid=g)
    u = [[np.zeros(g.n)] for _ in range(3)]
    d = [np.ones(g.n)] * 3
    faces = gas.face_velocities(ctx, u, d, p)
    assert np.allclose(g.cell_gradient(p, 0), 0.0)
    np.testing.assert_allclose(faces[0][0], -(p[g.plus[0]] - p) / g.spacing[0])


def _momentum_context(g, *, u_exact, alpha, beta, k21, r_agg, r_brk, mu_s, lam_s, mu_g, flux):
    """A Context for momentum.assemble with prescribed closures (steady: transient negligible)."""
    n = g.n
    kin = SimpleNamespace(mu_s=mu_s, lambda_s=lam_s, pressure=np.zeros(n))
    loc = SimpleNamespace(kinetic=kin, beta_1=beta[0], beta_2=beta[1], k_21=k21, r_agg=r_agg, r_brk=r_brk)
    physics = SimpleNamespace(rho_s=2500.0, rho_g=0.97, mu_g=mu_g, m_1=M_1, has_gas=False)
    state = SimpleNamespace(p=np.zeros(n), u=u_exact, flux=flux)
    old = SimpleNamespace(u=u_exact)
    return Context(g, physics, state, old, STEP, 0.0, SimpleNamespace(local=loc, user_force=(0.0, 0.0, 0.0)), alpha,
                   alpha, None, None, 0.0)


def test_momentum_three_phases_manufactured_solution_first_order():
    """The coupled momentum system of the vertical component (upwind advection, viscous terms on
    u_1 shared by the sizes, gas viscosity, drag beta_i, K21 and the mass-transfer coupling),
    with prescribed closures and a manufactured source: first order (upwind)."""
    errors = []
    for n in GRIDS:
        g = column(n)
        y, yf = y_of(g), faces_y(g)
        ones = np.ones(n)
        alpha = (0.009 * (1 + 0.2 * np.sin(K * y)), 0.001 * (1 + 0.3 * np.cos(K * y)), None)
        alpha = (alpha[0], alpha[1], 1 - alpha[0] - alpha[1])
        ue = [0.05 * np.sin(K * y), -0.2 + 0.04 * np.cos(K * y), 0.26 + 0.03 * np.sin(2 * K * y)]
        flux = [[0.05 * np.sin(K * yf)], [-0.2 + 0.04 * np.cos(K * yf)], [0.26 + 0.03 * np.sin(2 * K * yf)]]
        beta = (700.0 * ones, 40.0 * ones)
        k21, ragg, rbrk = 5.0 * ones, 2e10 * ones, 1e10 * ones
        mu_s, lam_s, mu_g = 1e-5 * (1 + 0.2 * np.cos(K * y)), 2e-6 * ones, 1.8e-5
        ctx = _momentum_context(g, u_exact=[[c] for c in ue], alpha=alpha, beta=beta, k21=k21, r_agg=ragg,
                                r_brk=rbrk, mu_s=mu_s, lam_s=lam_s, mu_g=mu_g, flux=flux)
        blk = momentum.assemble(ctx, 0, flux)
        # the manufactured source: minus the exact operator applied to the exact solution, computed
        # on a 16x finer grid of the same functions (a numerical but independent, converged reference)
        fine = column(16 * n)
        yfine = y_of(fine)
        src = _exact_momentum_residual(yfine, K, beta, k21, ragg, rbrk, mu_g)
        coarse = [s.reshape(n, 16).mean(axis=1) for s in src]   # cell averages of the fine source
        for k in range(3):
            blk.fields[k].source(coarse[k])
        x = np.linalg.solve(blk.matrix().toarray(), blk.rhs()).reshape(-1, 3)
        errors.append(max(np.max(np.abs(x[:, k] - ue[k])) for k in range(3)))
    assert 0.85 < order(errors) < 1.25, errors


def _exact_momentum_residual(y, k, beta, k21, ragg, rbrk, mu_g):
    """A(u_exact) - forces, analytically, for the prescribed fields of the momentum test (per volume)."""
    s = np.sin(k * y)
    c = np.cos(k * y)
    a1, a2 = 0.009 * (1 + 0.2 * s), 0.001 * (1 + 0.3 * c)
    ag = 1 - a1 - a2
    da1, da2 = 0.009 * 0.2 * k * c, -0.001 * 0.3 * k * s
    dag = -da1 - da2
    u1, u2, ug = 0.05 * s, -0.2 + 0.04 * c, 0.26 + 0.03 * np.sin(2 * k * y)
    du1, du2, dug = 0.05 * k * c, -0.04 * k * s, 0.06 * k * np.cos(2 * k * y)
    d2u1, d2ug = -0.05 * k * k * s, -0.12 * k * k * np.sin(2 * k * y)
    rho_s, rho_g = 2500.0, 0.97
    # conservative advection d(rho a u u)/dy
    adv = [rho_s * (da1 * u1 * u1 + 2 * a1 * u1 * du1), rho_s * (da2 * u2 * u2 + 2 * a2 * u2 * du2),
           rho_g * (dag * ug * ug + 2 * ag * ug * dug)]
    phi, dphi = a1 + a2, da1 + da2
    mu = 1e-5 * (1 + 0.2 * c)
    dmu = -1e-5 * 0.2 * k * s
    lam = 2e-6
    # solids stress on u_1, 1-D: tau_yy = (2 mu + lam) du1/dy, shared by (a_i/phi)
    def share_div(a, da):
        w, dw = a / phi, (da * phi - a * dphi) / phi**2
        coeff, dcoeff = w * (2 * mu + lam), dw * (2 * mu + lam) + w * 2 * dmu
        return dcoeff * du1 + coeff * d2u1
    visc = [share_div(a1, da1), share_div(a2, da2),
            (4.0 / 3.0) * mu_g * (dag * dug + ag * d2ug)]
    b1, b2 = beta[0][0], beta[1][0]
    k21, ragg, rbrk = k21[0], ragg[0], rbrk[0]
    m = 2.0 * M_1
    coupling = [b1 * (ug - u1) + k21 * (u2 - u1) - m * ragg * u1 + m * rbrk * u2,
                b2 * (ug - u2) - k21 * (u2 - u1) + m * ragg * u1 - m * rbrk * u2,
                -b1 * (ug - u1) - b2 * (ug - u2)]
    gravity = [rho_s * a1 * 9.81, rho_s * a2 * 9.81, rho_g * ag * 9.81]   # -alpha (G - rho g), G = 0 here
    return [adv[i] - visc[i] - coupling[i] + gravity[i] for i in range(3)]


def test_energy_manufactured_solution_first_order():
    """Granular energy: upwind advection of (3/2) rho_s phi theta by U_1, conduction with a
    varying kappa, and a theta-proportional sink, against a manufactured theta: first order."""
    errors = []
    for n in GRIDS:
        g = column(n)
        y, yf = y_of(g), faces_y(g)
        theta = 2e-5 * (1 + 0.3 * np.sin(K * y))
        phi = 0.01 * (1 + 0.2 * np.cos(K * y))
        u1f = 0.2 + 0.05 * np.cos(K * yf)
        kappa = 1e-4 * (1 + 0.5 * np.sin(K * y))
        loss_rate = 50.0 * (1 + 0.2 * np.sin(K * y))     # loss = rate (3/2) rho phi theta [W m^-3]
        st = Stencil(g)
        st.convection_upwind([1.5 * 2500.0 * g.upwind(phi, u1f, 0) * u1f * g.area(0)])
        st.diffusion([g.face_average(kappa, 0)])
        st.implicit_source(-loss_rate * 1.5 * 2500.0 * phi, theta)
        fine = column(16 * n)
        yy = y_of(fine)
        s, c = np.sin(K * yy), np.cos(K * yy)
        th, dth, d2th = 2e-5 * (1 + 0.3 * s), 2e-5 * 0.3 * K * c, -2e-5 * 0.3 * K * K * s
        ph, dph = 0.01 * (1 + 0.2 * c), -0.01 * 0.2 * K * s
        u, du = 0.2 + 0.05 * c, -0.05 * K * s
        ka, dka = 1e-4 * (1 + 0.5 * s), 1e-4 * 0.5 * K * c
        adv = 1.5 * 2500.0 * (dph * u * th + ph * du * th + ph * u * dth)
        cond = dka * dth + ka * d2th
        sink = 50.0 * (1 + 0.2 * s) * 1.5 * 2500.0 * ph * th
        source = (adv - cond + sink).reshape(n, 16).mean(axis=1)
        st.source(source)
        sol = np.linalg.solve(st.matrix().toarray(), st.rhs)
        errors.append(np.max(np.abs(sol - theta)) / 2e-5)
    assert 0.85 < order(errors) < 1.25, errors


def test_energy_production_is_the_dissipative_stress_work():
    """Shear heats: for u_1 = (U sin(k y), 0) in a plane, tau:grad u = mu (du_x/dy)^2 > 0 with
    stress_work = 'dissipative'; the printed sign ('seed-literal') would cool at the same rate."""
    g = plane(32)
    x, y = g.centers
    k = 2 * np.pi / W
    u = [0.01 * np.sin(k * y), 0 * y]
    kin = SimpleNamespace(mu_s=np.full(g.n, 2e-5), lambda_s=np.zeros(g.n), pressure=np.zeros(g.n))
    ctx = SimpleNamespace(grid=g, loc=SimpleNamespace(kinetic=kin), state=SimpleNamespace(u=[u]))
    _, heat, div = energy.production(ctx, stress_work="dissipative")
    _, cool, _ = energy.production(ctx, stress_work="seed-literal")
    exact = 2e-5 * (0.01 * k * np.cos(k * y)) ** 2
    # central gradients: (k h)^2/6 = 0.6 % per gradient at 32 cells, 1.3 % in their square
    np.testing.assert_allclose(heat, exact, rtol=2e-2, atol=1e-3 * exact.max())
    np.testing.assert_allclose(cool, -heat)
    assert np.all(np.abs(div) < 1e-12)


def test_the_pressure_work_heats_where_the_solids_are_compressed():
    """(3/2) D(rho phi theta)/Dt = -P_s div u_1 + ...: for u_1 = (-U sin(k x), 0) the flow converges
    where cos(k x) > 0 and the balance's local source there is -P_s div u_1 > 0, by hand. (The
    field scenes had this term with the opposite sign until 2026-12-18: a seeded 14-cell wave at
    phi = 0.04 then grew at 35.5 s^-1 against the grid analysis' 37.4; with it 36.9.)"""
    g = plane(32)
    x, y = g.centers
    k = 2 * np.pi / W
    theta = np.full(g.n, 1e-4)
    p_s = 0.3 * np.ones(g.n)                       # P_s [Pa]
    kin = SimpleNamespace(mu_s=np.zeros(g.n), lambda_s=np.zeros(g.n), pressure=p_s, zeta_U=np.zeros(g.n),
                          mu_n=np.zeros(g.n))
    zero = np.zeros(g.n)
    ctx = SimpleNamespace(grid=g, loc=SimpleNamespace(kinetic=kin),
                          state=SimpleNamespace(u=[[-0.01 * np.sin(k * x), 0 * y]], theta=theta),
                          physics=SimpleNamespace(rho_s=2500.0, theta_floor=1e-20, v_1=1e-13),
                          src=SimpleNamespace(energy_loss=zero, energy_gain=zero),
                          alpha=[np.full(g.n, 0.01), zero], face_coefficient=lambda c, a: 0.0 * g.face_average(c, a))
    rate, explicit = energy.sources(ctx)
    div_exact = -0.01 * k * np.cos(k * x)
    heating = rate * theta + explicit
    # central gradients: (k h)^2/6 = 0.6 % at 32 cells
    np.testing.assert_allclose(heating, -p_s * div_exact, rtol=2e-2, atol=1e-3 * np.max(np.abs(p_s * div_exact)))
    assert np.all(heating[np.cos(k * x) > 0.5] > 0)
