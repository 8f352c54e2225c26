"""Terms a model script adds to a balance (cohfipy.Term): refused when ill formed, before any work;
then acting in every scene with the balance, as a hand computation, the other back end and the
dispersion relation say."""
import dataclasses
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import cohfipy as cf
from cohfipy.physics import Physics

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TERMS = os.path.join(ROOT, "examples", "user_terms.py")


def term(balance, kind, name):
    return cf.Term(balance, kind, f"{TERMS}:{name}")


# ---------------------------------------------------------------------------- refused, in one line

BAD = {
    "wrong_shape": "return np.ones(2)",
    "negative_sink": "return -1.0 * (phi_1 + theta)",
    "complex_for_real": "return (phi_1 + 0j) * (1 + 1j)",
    "raises": "raise ValueError('no such state')",
    # math drops the imaginary part the complex step carries: its derivative would be zero
    "not_complex_safe": "import math\n    return np.array([math.sqrt(float(np.real(t))) for t in theta])",
    "not_finite": "return np.inf * (1 + theta)",
    "too_few_arguments": None,
}


@pytest.fixture(scope="module")
def bad_plugin(tmp_path_factory):
    path = tmp_path_factory.mktemp("plugin") / "bad.py"
    body = ["import numpy as np", ""]
    for name, code in BAD.items():
        if code is None:
            body += [f"def {name}(phi_1, theta):", "    return phi_1", ""]
        else:
            body += [f"def {name}(phi_1, phi_2, theta):", f"    {code}", ""]
    path.write_text("\n".join(body))
    return str(path)


@pytest.mark.parametrize("name, says", [
    ("wrong_shape", "shape"), ("negative_sink", ">= 0"), ("complex_for_real", "complex values for real input"),
    ("raises", "raised ValueError: no such state"), ("not_complex_safe", "complex"),
    ("not_finite", "not finite"), ("too_few_arguments", "must take (phi_1, phi_2, theta)")])
def test_an_ill_formed_term_is_refused_when_the_scene_is_built(bad_plugin, name, says):
    with pytest.raises(cf.InputError) as info:
        cf.Scene(terms=[cf.Term("granular_energy", "sink", f"{bad_plugin}:{name}")])
    assert info.value.parameter == "terms[0].function" and says in str(info.value)


@pytest.mark.parametrize("fields, parameter", [
    (("granular_energy", "force", "x.py:f"), "terms[0].kind"),
    (("momentum.solids", "force", "x.py:f"), "terms[0].balance"),
    (("granular_energy", "sink", "no_colon"), "terms[0].function"),
    (("granular_energy", "sink", "no/such/file.py:f"), "terms[0].function")])
def test_a_malformed_term_names_its_field(fields, parameter):
    with pytest.raises(cf.InputError) as info:
        cf.Scene(terms=[cf.Term(*fields)])
    assert info.value.parameter == parameter


def test_the_second_term_is_named_as_such():
    with pytest.raises(cf.InputError, match="terms\\[1\\]"):
        cf.Scene(terms=[term("granular_energy", "sink", "damping"), "not a term"])


@pytest.mark.parametrize("fields, parameter, says", [
    ((["granular_energy"], "sink", "x.py:f"), "terms[0].balance", "must be one of"),
    (("granular_energy", {"a": 1}, "x.py:f"), "terms[0].kind", "must be one of")])
def test_a_term_field_of_the_wrong_type_is_refused(fields, parameter, says):
    with pytest.raises(cf.InputError, match=says) as info:
        cf.Scene(terms=[cf.Term(*fields)])
    assert info.value.parameter == parameter


def test_a_gas_force_in_a_scene_without_gas_and_terms_from_set_are_refused():
    with pytest.raises(cf.InputError, match="no gas") as info:
        cf.Scene(gas=None, terms=[term("momentum.gas", "force", "constant_lift")])
    assert info.value.parameter == "terms[0].balance"
    with pytest.raises(cf.InputError, match="model script") as info:
        cf.apply_settings(cf.Scene(), {"terms": 1})
    assert info.value.parameter == "terms"


def test_swapped_arguments_and_a_plugin_writing_into_its_arguments(tmp_path):
    """(theta, phi_1, phi_2) is refused (a name of the signature in another place is a swap); a
    function that overwrites its arguments in place changes nothing outside it (it is given
    copies), so the next scene is still checked at the probe state."""
    from cohfipy import user_terms

    plugin = tmp_path / "odd.py"
    plugin.write_text("def swapped(theta, phi_1, phi_2):\n    return 0 * theta\n\n"
                      "def writes(phi_1, phi_2, theta):\n    theta *= 2.0\n    return 0 * theta\n")
    with pytest.raises(cf.InputError, match="argument 1"):
        cf.Scene(terms=[cf.Term("granular_energy", "sink", f"{plugin}:swapped")])
    probe = [p.copy() for p in user_terms.PROBE]
    cf.Scene(terms=[cf.Term("granular_energy", "sink", f"{plugin}:writes")])
    for before, after in zip(probe, user_terms.PROBE):
        np.testing.assert_array_equal(before, after)


def test_the_command_line_refuses_a_bad_term_in_one_line_with_exit_2(tmp_path, bad_plugin):
    model = tmp_path / "model.py"
    model.write_text(textwrap.dedent(f"""
        import cohfipy as cf
        scene = cf.Scene(terms=[cf.Term("granular_energy", "sink", "{bad_plugin}:negative_sink")])
    """))
    proc = subprocess.run([sys.executable, "-m", "cohfipy", "run", str(model), "--scene", "homogeneous"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "terms[0].function" in lines[0] and ">= 0" in lines[0]


# ---------------------------------------------------------------------------- the homogeneous scene

def test_a_constant_heating_holds_a_granular_gas_where_haffs_cooling_takes_it_away():
    """A gas-free, non-cohesive granular gas with a constant source S of granular energy settles
    where the collisional loss (3/2) rho_s phi theta zeta0(theta) equals S. For inelastic hard
    spheres zeta0 is proportional to sqrt(theta) (Haff), so the loss is A theta^(3/2), with A
    read off the cooling closure at one theta, and theta_ss = (S / A)^(2/3)."""
    s_heat = 1e-3                                   # examples/user_terms.py:constant_heating [W m^-3]
    scene = cf.Scene(gas=None, cohesion=cf.Cohesion(v_a_crit=0.0), solids_fraction=0.1, theta0=1e-6,
                     end_time=20.0, terms=[term("granular_energy", "source", "constant_heating")])
    phys = Physics(scene)
    n_1 = 0.1 / phys.v_1
    theta_ref = 1e-4
    zeta0 = phys.local(n_1, 0.0, theta_ref, 0.0, 0.0, 0.0, phi=0.1, transport=False).zeta0
    a = 1.5 * phys.rho_s * 0.1 * float(zeta0) / np.sqrt(theta_ref)
    expected = (s_heat / a) ** (2.0 / 3.0)
    result = cf.run(scene, "homogeneous")
    assert result.report["theta"] == pytest.approx(expected, rel=1e-3)
    plain = cf.run(dataclasses.replace(scene, terms=()), "homogeneous")
    assert plain.report["theta"] < 0.1 * expected   # without it, Haff's cooling goes on (as 1/t^2)


def test_a_force_nothing_takes_up_changes_the_mixture_momentum_at_its_rate():
    """A constant force of 1 N m^-3 on the gas (examples/user_terms.py:constant_lift), taken up by
    nothing in the periodic box, makes the mixture momentum grow at 1 kg m^-2 s^-2, exactly (it
    is a linear invariant of the homogeneous balances without it)."""
    scene = cf.Scene(end_time=0.5, terms=[term("momentum.gas", "force", "constant_lift")])
    result = cf.run(scene, "homogeneous")
    t = np.asarray(result.time)
    momentum = np.asarray(result.series["mixture_momentum"])
    np.testing.assert_allclose(momentum - momentum[0], 1.0 * (t - t[0]), rtol=1e-6, atol=1e-9)


def test_a_force_on_the_doublets_reaches_them():
    """rho_s phi_2 PULL upwards on the doublets (examples/user_terms.py:lift_doublets): the mixture
    momentum grows by its integral over the run, the trapezoid rule over the run's own phi_2."""
    scene = cf.Scene(end_time=0.5, terms=[term("momentum.doublets", "force", "lift_doublets")])
    result = cf.run(scene, "homogeneous")
    phys = Physics(scene)
    t = np.asarray(result.time)
    force = phys.rho_s * 2.0 * np.asarray(result.series["n_2"]) * phys.v_1 * 0.5   # PULL = 0.5 m s^-2
    expected = np.concatenate([[0.0], np.cumsum(0.5 * (force[1:] + force[:-1]) * np.diff(t))])
    momentum = np.asarray(result.series["mixture_momentum"])
    assert expected[-1] > 0.05                                      # the doublets formed, and were pushed
    np.testing.assert_allclose(momentum - momentum[0], expected, rtol=2e-3, atol=1e-4 * expected[-1])


# ---------------------------------------------------------------------------- the field scenes

def test_a_force_nothing_takes_up_changes_a_field_cells_mixture_momentum_at_its_rate():
    scene = cf.apply_settings(cf.Scene(terms=[term("momentum.gas", "force", "constant_lift")]),
                              {"box.cells": "1,1,1", "end_time": 0.05, "numerics.frames": 1})
    result = cf.run(scene, "1d")
    t = np.asarray(result.time)
    momentum = np.asarray(result.series["mixture_momentum"])
    np.testing.assert_allclose(momentum - momentum[0], 1.0 * (t - t[0]), rtol=1e-6, atol=1e-9)


def test_one_field_cell_with_terms_is_the_homogeneous_scene():
    """A single-cell 1-D field run with the example's terms (a damping sink, a pull on the
    singlets that the gas takes up) ends where the homogeneous scene with them does."""
    model = cf.load_model(os.path.join(ROOT, "examples", "riser_user_terms.py"))
    scene = cf.apply_settings(model.scene, {"box.cells": "1,1,1", "end_time": 0.3, "numerics.frames": 1})
    field = cf.run(scene, "1d").report
    homogeneous = cf.run(scene, "homogeneous").report
    plain = cf.run(dataclasses.replace(scene, terms=()), "homogeneous").report
    for key in ("agglomerate_fraction", "theta", "slip_singlet"):
        assert field[key] == pytest.approx(homogeneous[key], rel=2e-3), key
        assert abs(homogeneous[key] - plain[key]) > 10 * 2e-3 * abs(plain[key]), key   # the terms matter


# Both back ends take the terms: tests/test_fields_fipy.py runs every balance's FiPy-versus-fast
# comparison at a state with the example's terms too (its "upwind with terms" case).


# ---------------------------------------------------------------------------- the stability analysis

def test_a_damping_term_moves_the_linearisation_as_its_rate_says(tmp_path):
    """At one base state, a sink (3/2) rho_s phi theta D changes the energy row of the local
    Jacobian by its derivatives, -(3/2) rho_s phi D for theta and -(3/2) rho_s v_i theta D for
    n_i, and nothing else (the complex step differentiates the term like any closure). In the
    dispersion relation the theta equation then reads s = -D + (what it was), so with D = 1e5
    s^-1, far above every other rate of the riser, one eigenvalue sits at -D to within those
    rates."""
    from cohfipy.stability.linear import Linearization, base_state

    strong = tmp_path / "strong.py"
    strong.write_text("def damping(phi_1, phi_2, theta):\n    return 1.5 * 2500.0 * (phi_1 + phi_2) * theta * 1e5\n")
    scene = cf.load_model(os.path.join(ROOT, "models", "riser.py")).scene
    base = base_state(scene)
    plain = Linearization(scene, base)
    rho_s, v_1 = Physics(scene).rho_s, Physics(scene).v_1
    for spec, rate in ((f"{TERMS}:damping", 20.0), (f"{strong}:damping", 1e5)):
        damped = Linearization(dataclasses.replace(scene, terms=(cf.Term("granular_energy", "sink", spec),)), base)
        change = damped.jacobian - plain.jacobian
        # d/d(theta, n_1, n_2) of -(3/2) rho_s (n_1 v_1 + 2 n_2 v_1) theta D
        assert change[11, 11] == pytest.approx(-1.5 * rho_s * base.phi * rate, rel=1e-9)
        assert change[11, 0] == pytest.approx(-1.5 * rho_s * v_1 * base.theta * rate, rel=1e-6)
        assert change[11, 1] == pytest.approx(-1.5 * rho_s * 2 * v_1 * base.theta * rate, rel=1e-6)
        change[11, [0, 1, 11]] = 0.0
        # nothing else responds to a sink of theta (the same arithmetic: equal to round-off at most)
        np.testing.assert_allclose(change, 0.0, atol=1e-14 * np.max(np.abs(plain.jacobian)))
    k = np.array([0.0, 2 * np.pi / scene.box.size[1], 0.0])
    s_plain, s_strong = plain.eigen(k)[0], damped.eigen(k)[0]
    fastest_other = float(np.max(np.abs(s_plain)))
    assert fastest_other < 1e-2 * 1e5
    assert float(np.min(s_strong.real)) == pytest.approx(-1e5, abs=2 * fastest_other)
