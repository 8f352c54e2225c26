"""Complex-step safety of the closures and of cohfipy.differentiable.

The stability analysis differentiates the closures by the complex step, f'(x) = Im f(x + i h)/h
with h = 1e-30, exact to round-off only if no operation drops the imaginary part. Here, for every
registered closure of every kind (plus the example Beetstra plugin loaded from its file, and the
public closure helpers that cohfipy.physics calls directly), and for each of its array arguments:

* the complex-step derivative of every output (every field of a dataclass, every member of a
  tuple) equals an independent central finite difference at states typical of the paper's riser
  (phi 0.0025-0.04, slip 0.01-0.4 m/s, theta 1e-6-1e-3 m^2/s^2, v_a_crit 0.22-0.59 cm/s,
  e 0.8-0.97), chosen away from branch points (Koch-Hill's phi = 0.01 and Re = Re_t, the
  shifted-Maxwellian series switch at a = 1e-2); vectorised and one state at a time (the scalar
  path of Koch-Hill bypasses its lru_cache for complex phi);
* real input gives a real result; complex input gives a complex result whose real part is the
  real evaluation bit for bit.

Separately: at phi = 0.01 exactly the complex step of Koch-Hill is the derivative of the dilute
branch, i.e. the one-sided (phi - h) difference; and the helpers against hand values.

Finite differences (the tolerance reasoning): 5-point central stencil
f' ~ (f(x-2s) - 8 f(x-s) + 8 f(x+s) - f(x+2s)) / (12 s) with s = 1e-4 |x|. Its truncation error
is s^4 f^(5)/30; the closures vary on scales >= |x|/k with k <= 30 here (the steepest is
S_break = exp(-v_b^2/(2.6 theta)) = exp(-30) at v_a = 0.59 cm/s, theta = 1e-6, where
d ln S/d ln theta = 30), so it is <= (30 s/|x|)^4/30 |f'| ~ 3e-12 |f'|. Its round-off is
~ (18/12) eps |f| / s = 3.3e-12 |f|/|x|, times the cancellation inside f (<= 10 at these states).
The complex step itself is exact to ~1e-15. So |CS - FD| <= 1e-8 (|CS| + |f|/|x|) leaves a margin
of >~ 300, while a dropped imaginary part (CS = 0), a wrong branch or a derivative through the
wrong formula fails by O(1).
"""
import inspect
import itertools
import math

import numpy as np
import pytest

from cohfipy import closures as registry
from cohfipy import differentiable as dx
from cohfipy.closures import cohesion, drag, exchange, kinetic, radial, solids_drag

H = dx.COMPLEX_STEP
FD_STEP = 1e-4     # relative step of the finite differences
FD_RTOL = 1e-8     # see the module docstring

D1 = 64e-6                  # singlet diameter [m] (seed Table 3)
D2 = 2 ** (1 / 3) * D1      # doublet volume-equivalent diameter [m]
D12 = 1.2155 * D1           # singlet-doublet collision diameter [m] (seed Table 2)
RHO_S, RHO_G, MU_G = 2500.0, 0.97, 1.8335e-5
M1 = RHO_S * math.pi * D1**3 / 6
M2 = 2 * M1

from conftest import BEETSTRA_FILE  # noqa: E402,F401
from conftest import closure_outputs  # noqa: E402
from conftest import example_beetstra as _example_beetstra  # noqa: E402


def g0_cs(phi):
    return (1 - phi / 2) / (1 - phi) ** 3


def dg0_cs(phi):
    return (2.5 - phi) / (1 - phi) ** 4


# ------------------------------------------------------------------ states per kind (riser values)

PHIS = (0.0025, 0.005, 0.02, 0.04)          # both sides of Koch-Hill's phi = 0.01, not at it
SLIPS = (0.01, 0.1, 0.4)                    # Re = 0.016-0.85: both sides of Re_t = 0.35-0.71, >= 8 % off
THETAS = (1e-6, 1e-5, 1e-4, 1e-3)
V_AS = (0.22e-2, 0.34e-2, 0.59e-2)          # seed Case I range of v_a,crit [m/s]
ES = (0.8, 0.9, 0.97)


def _drag_states():
    for (phi, slip), (d, share) in itertools.product(itertools.product(PHIS, SLIPS), ((D1, 0.95), (D2, 0.05))):
        yield dict(phi=phi, phi_i=share * phi, slip=slip, d_i=d, rho_g=RHO_G, mu_g=MU_G)


def _radial_states():
    for phi in (0.0025, 0.01, 0.04):
        yield dict(phi_1=0.9 * phi, phi_2=0.1 * phi, d_1=D1, d_2=D2)


def _kinetic_states():
    for phi, theta, e in itertools.product((0.0025, 0.01, 0.04), (1e-6, 1e-4, 1e-3), ES):
        yield dict(phi=phi, theta=theta, d=D1, rho_s=RHO_S, e=e, g0=g0_cs(phi), dg0_dphi=dg0_cs(phi))


def _numbers(phi):
    return RHO_S * 0.9 * phi / M1, RHO_S * 0.1 * phi / M2


def _solids_drag_states():
    for i, (phi, theta, slip) in enumerate(itertools.product((0.0025, 0.01, 0.04), (1e-6, 1e-4, 1e-3),
                                                             (0.01, 0.11, 0.4))):
        n_1, n_2 = _numbers(phi)
        yield dict(n_1=n_1, n_2=n_2, m_1=M1, m_2=M2, sigma_12=D12, g0_12=g0_cs(phi), e=ES[i % 3],
                   theta=theta, slip=slip)
    # a = slip/sqrt(1.5 theta) = 2.4e-3: the shifted Maxwellian's series branch (a < 1e-2); the
    # states above have a >= 0.26 (closed form)
    n_1, n_2 = _numbers(0.01)
    yield dict(n_1=n_1, n_2=n_2, m_1=M1, m_2=M2, sigma_12=D12, g0_12=g0_cs(0.01), e=0.9, theta=1e-4, slip=3e-5)


def _cohesion_states():
    for i, (theta, v_a) in enumerate(itertools.product(THETAS, V_AS)):
        yield dict(theta=theta, v_a_crit=v_a, v_b_crit=1.502 * v_a, e_int=(0.9, 0.97)[i % 2])


def _exchange_states():
    for b1, b2, theta in itertools.product((50.0, 400.0, 2000.0), (5.0, 40.0), (1e-6, 1e-4, 1e-3)):
        yield dict(beta_1=b1, beta_2=b2, theta=theta)


STATES = {"drag": list(_drag_states()), "radial": list(_radial_states()), "kinetic": list(_kinetic_states()),
          "solids_drag": list(_solids_drag_states()), "cohesion": list(_cohesion_states()),
          "exchange": list(_exchange_states())}


def _cases():
    """(label, function, states, keywords): every registered closure, the example plugin and the
    public helpers Physics calls directly (their complex step enters the stability Jacobian too)."""
    cases = {}
    for kind in registry.KINDS:
        for name in registry.available(kind):
            cases[f"{kind}.{name}"] = (registry.get(kind, name), STATES[kind], {})
    cases.setdefault("drag.beetstra", (_example_beetstra(), STATES["drag"], {}))
    kin_states = STATES["kinetic"]
    coh_states = STATES["cohesion"]
    cases.update({
        "radial.carnahan_starling_g0": (radial.carnahan_starling_g0, [dict(phi=p) for p in PHIS], {}),
        "radial.carnahan_starling_derivative": (radial.carnahan_starling_derivative, [dict(phi=p) for p in PHIS], {}),
        "kinetic.cooling_rate": (kinetic.cooling_rate,
                                 [{k: s[k] for k in ("phi", "theta", "d", "e", "g0")} for s in kin_states], {}),
        "kinetic.cooling_rate(sonine=False)": (kinetic.cooling_rate,
                                               [{k: s[k] for k in ("phi", "theta", "d", "e", "g0")}
                                                for s in kin_states], {"sonine": False}),
        "kinetic.garzo_dufty_1999(log)": (registry.get("kinetic", "garzo_dufty_1999"), kin_states,
                                          {"chi_derivative": "log"}),
        "cohesion.s_agg": (cohesion.s_agg, [{k: s[k] for k in ("theta", "v_a_crit")} for s in coh_states], {}),
        "cohesion.s_brk": (cohesion.s_brk, [{k: s[k] for k in ("theta", "v_b_crit")} for s in coh_states], {}),
        "cohesion.e_eff_mean": (cohesion.e_eff_mean,
                                [{k: s[k] for k in ("theta", "v_a_crit", "e_int")} for s in coh_states], {}),
        "cohesion.mean_relative_speed": (cohesion.mean_relative_speed,
                                         [dict(var_ij=v, theta=t) for v in (2.0, 1.3) for t in THETAS], {}),
        "solids_drag.shifted_maxwellian_h": (solids_drag.shifted_maxwellian_h,
                                             [dict(a=a) for a in (2.4e-3, 0.26, 1.0, 2.84, 28.4)], {}),
        "solids_drag.iddir_arastoopour_general": (
            solids_drag.iddir_arastoopour_general,
            [dict(n_1=s["n_1"], n_2=s["n_2"], m_1=M1, m_2=M2, sigma_12=D12, g0_12=s["g0_12"], e=s["e"],
                  T_1=M1 * s["theta"], T_2=0.6 * M1 * s["theta"]) for s in STATES["solids_drag"][::4]], {}),
        "exchange.koch_sangani_slip_source": (
            exchange.koch_sangani_slip_source,
            [dict(phi_i=0.9 * p, slip_i=u, d_i=D1, g0=g0_cs(p), mu_g=MU_G, rho_s=RHO_S, theta=t)
             for p, u, t in itertools.product(PHIS, SLIPS, (1e-6, 1e-4))], {}),
        # kin_phi: the phi of the Garzo-Dufty set it modifies (a dataclass argument with complex fields)
        "kinetic.gas_modified_transport": (
            lambda kin_phi, phi, theta, d, rho_s, g0, beta: kinetic.gas_modified_transport(
                kinetic.garzo_dufty_1999(kin_phi, theta, D1, RHO_S, 0.9, radial.carnahan_starling_g0(kin_phi),
                                         radial.carnahan_starling_derivative(kin_phi)),
                phi, theta, d, rho_s, g0, beta),
            [dict(kin_phi=p, phi=p, theta=t, d=D1, rho_s=RHO_S, g0=g0_cs(p), beta=b)
             for p, t, b in itertools.product((0.0025, 0.01, 0.04), (1e-6, 1e-4), (50.0, 400.0))], {}),
    })
    for kind in cohesion.COLLISION_RATES:
        cases[f"cohesion.collision_rates({kind})"] = (
            cohesion.collision_rates,
            [dict(n_1=_numbers(p)[0], n_2=_numbers(p)[1], d_1=D1, d_12=D12, g0_11=g0_cs(p), g0_12=g0_cs(p), theta=t)
             for p, t in itertools.product(PHIS, THETAS)], {"kind": kind})
    return cases


CASES = _cases()
ARGUMENT_CASES = [(label, arg) for label, (_, states, _) in sorted(CASES.items()) for arg in states[0]]


def _stack(states):
    """The states as one vectorised call: each argument an array over the states."""
    return {k: np.array([s[k] for s in states]) for k in states[0]}


def _call(function, arguments, keywords, arg=None, value=None):
    args = dict(arguments)
    if arg is not None:
        args[arg] = value
    return closure_outputs(function(**args, **keywords))


def _finite_difference(function, arguments, keywords, arg):
    x = arguments[arg]
    s = FD_STEP * np.abs(x)
    f = [_call(function, arguments, keywords, arg, x + k * s) for k in (-2, -1, 1, 2)]
    return [(a - 8 * b + 8 * c - d) / (12 * s) for a, b, c, d in zip(*f)]


def _check_derivative(function, arguments, keywords, arg, label):
    x = arguments[arg]
    cs = [np.imag(out) / H for out in _call(function, arguments, keywords, arg, np.asarray(x, dtype=float) + 1j * H)]
    fd = _finite_difference(function, arguments, keywords, arg)
    values = _call(function, arguments, keywords)
    assert len(cs) == len(fd) == len(values)
    scales = []
    for i, (c, f, v) in enumerate(zip(cs, fd, values)):
        scale = np.abs(c) + np.abs(v) / np.abs(x)
        np.testing.assert_array_less(np.abs(c - f), FD_RTOL * scale + 1e-300,
                                     err_msg=f"{label}: d(output {i})/d{arg}")
        scales.append(scale)
    return cs, scales


@pytest.mark.parametrize("label, arg", ARGUMENT_CASES)
def test_complex_step_equals_finite_difference(label, arg):
    function, states, keywords = CASES[label]
    vector, _ = _check_derivative(function, _stack(states), keywords, arg, label)
    # one state at a time (scalar arguments; Koch-Hill's scalar path with a complex phi)
    for j, state in enumerate(states):
        scalar, scales = _check_derivative(function, state, keywords, arg, f"{label} state {j}")
        for v, s, scale in zip(vector, scalar, scales):
            assert np.ndim(s) == 0
            # the same derivative vectorised or not, to round-off: numpy's vectorised exp/pow may
            # differ from the scalar ones by an ulp, and where f' << f/x (the shifted Maxwellian at
            # a = 327, f'/(f/x) ~ 2/a^2) the derivative inherits eps |f|/|x|, hence the scale
            assert abs(np.broadcast_to(v, (len(states),))[j] - s) <= 1e-12 * scale + 1e-300, (label, arg, j)


@pytest.mark.parametrize("label, arg", ARGUMENT_CASES)
def test_real_in_real_out_and_complex_real_part_is_the_real_evaluation(label, arg):
    function, states, keywords = CASES[label]
    for arguments in [_stack(states)] + states[:3]:
        real = _call(function, arguments, keywords)
        for out in real:
            assert not np.iscomplexobj(out), (label, out)
        x = arguments[arg]
        perturbed = x + 1j * H if np.ndim(x) else complex(x) + 1j * H   # Python complex for scalars
        comp = _call(function, arguments, keywords, arg, perturbed)
        for r, c in zip(real, comp):
            assert np.iscomplexobj(c), (label, arg)
            assert np.shape(c) == np.shape(r)
            np.testing.assert_array_equal(np.real(c), r, err_msg=f"{label}: real part, complex {arg}")


def test_cases_cover_every_registered_closure_and_argument():
    for kind in registry.KINDS:
        for name in registry.available(kind):
            function, states, _ = CASES[f"{kind}.{name}"]
            positional = [p.name for p in inspect.signature(function).parameters.values()
                          if p.default is inspect.Parameter.empty]
            assert list(states[0]) == positional   # every array argument is differentiated
    assert "drag.beetstra" in CASES


# ------------------------------------------------------------------ Koch-Hill at phi = 0.01

def _khb(phi, slip=0.3):
    return drag.koch_hill_benyahia(phi, phi, slip, D1, RHO_G, MU_G)


@pytest.mark.parametrize("slip", [0.01, 0.3])
def test_koch_hill_complex_step_at_phi_001_is_the_dilute_side(slip):
    # the branch phi <= 0.01 is decided on Re(phi): the complex step at 0.01 differentiates the
    # dilute branch. Reference: one-sided second-order backward difference
    # (3 f(x) - 4 f(x - s) + f(x - 2 s))/(2 s), s = 1e-5 x: truncation s^2 f'''/3 ~ 1e-10 relative
    # (f varies on the scale of x), round-off 4 eps/1e-5 ~ 1e-10 relative: 1e-7 is safe.
    x = 0.01
    cs = dx.complex_step(lambda p: _khb(p, slip), x)
    s = 1e-5 * x
    backward = (3 * _khb(x, slip) - 4 * _khb(x - s, slip) + _khb(x - 2 * s, slip)) / (2 * s)
    assert cs == pytest.approx(backward, rel=1e-7)
    # ... and not the moderate branch's slope just above (F0 + F1 Re^2 there, not 1 + 3 Re/8)
    above = dx.complex_step(lambda p: _khb(p, slip), x * (1 + 1e-9))
    assert abs(above / cs - 1) > 0.05
    # vectorised and scalar paths agree
    vector = dx.complex_step(lambda p: drag.koch_hill_benyahia(p, p, slip, D1, RHO_G, MU_G), np.array([x, 0.02]))
    assert vector[0] == pytest.approx(cs, rel=1e-12)


def test_koch_hill_cache_is_used_for_real_scalar_phi_and_bypassed_for_complex():
    cache = drag._koch_hill_coefficients_scalar
    phi = 0.0123456789
    _khb(phi)
    before = cache.cache_info()
    _khb(phi)
    after = cache.cache_info()
    assert after.hits == before.hits + 1 and after.misses == before.misses   # real scalar: cached
    inner = inspect.unwrap(drag.koch_hill_benyahia)    # the law inside its exact_real_part wrapper
    value = inner(phi + 1j * H, phi, 0.3, D1, RHO_G, MU_G)
    assert cache.cache_info() == after                 # complex phi: past the cache (key float(phi))
    assert np.imag(value) != 0
    # the public law evaluates the real part again at Re(phi): one more (real, cached) look-up
    assert np.real(_khb(phi + 1j * H)) == _khb(phi)
    assert cache.cache_info().misses == after.misses


# ------------------------------------------------------------------ helpers of cohfipy.differentiable

def test_real_and_is_complex():
    assert dx.real(3.0 - 2.0j) == 3.0 and dx.real(np.array([1 + 1j, -2 + 0j])).tolist() == [1.0, -2.0]
    assert dx.real([1 + 2j]).tolist() == [1.0]          # no .real attribute: np.real
    assert dx.real(2.5) == 2.5 and dx.real(np.float64(2.5)) == 2.5
    real_values = (1.0, 2, np.float64(1.0), np.array([1.0, 2.0]), [1.0], "events", None, (1.0, np.zeros(2)),
                   cohesion.CohesionFactors(1.0, np.zeros(2), 0.5))
    complex_values = (1j, np.complex128(1.0), np.array([1.0 + 0j]), [1.0, 1j], (1.0, np.array([1j])),
                      cohesion.CohesionFactors(1.0, np.zeros(2, dtype=complex), 0.5))
    assert not dx.is_complex(*real_values)
    for v in complex_values:
        assert dx.is_complex(v) and dx.is_complex(1.0, v)


def test_cabs_hand_values_and_derivative():
    x = np.array([-3.0, -0.5, 0.25, 7.0])
    assert dx.cabs(x).tolist() == [3.0, 0.5, 0.25, 7.0] and dx.cabs(-2.0) == 2.0
    assert not np.iscomplexobj(dx.cabs(x))
    # d|x|/dx = sign(x); the finite difference of |x| away from 0 is exactly that
    np.testing.assert_array_equal(dx.complex_step(dx.cabs, x), [-1.0, -1.0, 1.0, 1.0])
    s = 1e-6
    np.testing.assert_allclose((np.abs(x + s) - np.abs(x - s)) / (2 * s), [-1, -1, 1, 1], rtol=1e-9)
    z = dx.cabs(-3.0 + 2e-30j)
    assert z == 3.0 - 2e-30j   # |.| keeps the step with the sign of Re x
    # np.abs would have dropped it: |x + i h| = |x| + O(h^2)
    assert np.imag(np.abs(np.complex128(-3.0 + 2e-30j))) == 0.0


def test_magnitude_hand_values_and_gradient():
    # |(3, 4, 12)| = 13; d|v|/dv_k = v_k/|v| = (3, 4, 12)/13
    v = [3.0, 4.0, 12.0]
    assert dx.magnitude(v) == 13.0
    assert dx.magnitude([np.array([3.0, 5.0]), np.array([4.0, 12.0])]).tolist() == [5.0, 13.0]
    for k in range(3):
        def along(t, k=k):
            return dx.magnitude([t if j == k else c for j, c in enumerate(v)])
        cs = dx.complex_step(along, v[k])
        s = 1e-5
        fd = (along(v[k] + s) - along(v[k] - s)) / (2 * s)   # truncation s^2 |v|''' ~ 1e-11
        assert cs == pytest.approx(v[k] / 13.0, rel=1e-15)
        assert fd == pytest.approx(v[k] / 13.0, rel=1e-9)
    # a negative component: the norm still grows with |v_k|: d|v|/dv_1 = -4/13 at v_1 = -4
    assert dx.complex_step(lambda t: dx.magnitude([3.0, t, 12.0]), -4.0) == pytest.approx(-4 / 13, rel=1e-15)


def test_maximum_hand_values_and_derivative():
    x = np.array([1e-5, 0.5, 2.0])
    np.testing.assert_array_equal(dx.maximum(x, 1e-3), [1e-3, 0.5, 2.0])
    assert dx.maximum(0.2, 1e-3) == 0.2 and not np.iscomplexobj(dx.maximum(x, 1e-3))
    # derivative 0 where the floor wins, 1 where x does; same by finite differences
    np.testing.assert_array_equal(dx.complex_step(lambda t: dx.maximum(t, 1e-3), x), [0.0, 1.0, 1.0])
    s = 1e-7
    fd = (np.maximum(x + s, 1e-3) - np.maximum(x - s, 1e-3)) / (2 * s)
    np.testing.assert_allclose(fd, [0.0, 1.0, 1.0], atol=1e-8)
    # np.maximum would compare complex numbers lexicographically and keep the step of the floor side
    assert dx.maximum(np.array([2e-3 + 1e-30j]), 1e-3)[0] == 2e-3 + 1e-30j


def test_float_dtype_and_as_arrays():
    assert dx.float_dtype(1, 2.0, np.array([1], dtype=np.int32)) == np.float64
    assert dx.float_dtype(1.0, np.array([1j])) == np.complex128
    a, b = dx.as_arrays([1, 2], 3.0)
    assert a.dtype == b.dtype == np.float64 and b.shape == (2,)
    a, b = dx.as_arrays([1, 2], 3.0 + 1e-30j)
    assert a.dtype == b.dtype == np.complex128 and b[1] == 3.0 + 1e-30j


def test_complex_step_helper():
    x = np.array([0.3, 1.2])
    np.testing.assert_allclose(dx.complex_step(np.sin, x), np.cos(x), rtol=1e-15)
    assert dx.complex_step(lambda t: t**3, 2.0) == pytest.approx(12.0, rel=1e-15)


def test_exact_real_part_decorator():
    # numpy's complex division multiplies by a reciprocal: (x + i h)/y has a real part an ulp away
    # from x/y for about a quarter of all x, y; the decorator returns x/y exactly. That rounding is
    # numpy's internal algorithm (a build may divide exactly), so it is recorded, not asserted: the
    # decorator's checks below run either way, and the test skips at the end if no element differs.
    rng = np.random.default_rng(3)
    x, y = rng.random(1000), rng.random(1000) + 0.1
    rounds = bool(np.any(np.real((x + 1j * H) / y) != x / y))   # the rounding the decorator exists for

    @dx.exact_real_part
    def ratio(a, b, *, scale=1.0):
        """a/b."""
        return scale * a / b

    z = ratio(x + 1j * H, y)
    np.testing.assert_array_equal(np.real(z), x / y)
    np.testing.assert_allclose(np.imag(z) / H, 1 / y, rtol=1e-15)
    assert ratio(x, y) is not None and not np.iscomplexobj(ratio(x, y))
    assert ratio(2.0, 4.0) == 0.5 and type(ratio(2.0, 4.0)) is float   # real input: untouched
    assert ratio(1.0, 3.0, scale=2.0 + 1j * H) == pytest.approx(2 / 3)
    assert ratio.__doc__ == "a/b." and list(inspect.signature(ratio).parameters) == ["a", "b", "scale"]

    @dx.exact_real_part
    def pair(a, b):
        return cohesion.CohesionFactors(a / b, b / a, np.sqrt(a)), (a / 7.0, b)

    factors, (q, b) = pair(0.3 + 1j * H, 0.7)
    assert factors.s_agg.real == 0.3 / 0.7 and factors.s_brk.real == 0.7 / 0.3 and q.real == 0.3 / 7.0
    assert np.iscomplexobj(b) and b == 0.7                  # every member complex, step 0 where none
    assert factors.s_brk.imag / H == pytest.approx(-0.7 / 0.3**2, rel=1e-14)
    if not rounds:
        pytest.skip("this numpy divides (x + i h)/y with a real part exactly x/y, so the rounding the "
                    "decorator corrects is not exercised (its checks above passed)")
