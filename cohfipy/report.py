"""What every scene reports, and in which unit: one home for the reported quantities (docs/model.md §7).

The homogeneous scene, the fields and the stability analysis all report through these functions:
the agglomerate fraction, the lab-frame shift and the entrainment rate, and the steady/unsteady
summary of a run with its averaging window. ``QUANTITIES`` gives each reported key its label and
SI unit, for the table, the CSV headers, the JSON units block and the figure axes alike.
"""
from __future__ import annotations

import numpy as np

#: key -> (label, SI unit); "-" is dimensionless
QUANTITIES = {
    "time": ("time", "s"),
    "agglomerate_fraction": ("agglomerate fraction 2n2/(n1+2n2)", "-"),
    "entrainment_rate": ("entrainment rate J_s", "kg m^-2 s^-1"),
    "theta": ("granular temperature T_s/m1", "m^2 s^-2"),
    "slip_singlet": ("slip u_g - u_1", "m s^-1"),
    "slip_doublet": ("slip u_g - u_2", "m s^-1"),
    "e_eff": ("<e_eff>", "-"),
    "s_agg": ("S_agg", "-"),
    "s_brk": ("S_break", "-"),
    "v_a_crit": ("v_a,crit", "m s^-1"),
    "v_b_crit": ("v_b,crit", "m s^-1"),
    "hamaker": ("Hamaker constant A", "J"),
    "solids_fraction": ("solid volume fraction", "-"),
    "end_time": ("end time", "s"),
    "n_1": ("singlet number density n_1", "m^-3"),
    "n_2": ("doublet number density n_2", "m^-3"),
    "u_1": ("singlet velocity u_1,y (lab)", "m s^-1"),
    "u_2": ("doublet velocity u_2,y (lab)", "m s^-1"),
    "u_g": ("gas velocity u_g,y (lab)", "m s^-1"),
    "k_21": ("singlet-doublet drag K_21", "kg m^-3 s^-1"),
    "beta_1": ("singlet gas drag beta_1", "kg m^-3 s^-1"),
    "beta_2": ("doublet gas drag beta_2", "kg m^-3 s^-1"),
    "mixture_momentum": ("mixture momentum (zero-momentum frame)", "kg m^-2 s^-1"),
    "particle_volume": ("particle volume (n_1 + 2 n_2)/n_ref", "-"),
    "energy_gain": ("granular energy production", "W m^-3"),
    "energy_loss": ("granular energy dissipation", "W m^-3"),
    "growth_rate": ("growth rate of the fastest admissible mode", "s^-1"),
    "wavevector": ("wavevector k of the fastest admissible mode", "m^-1"),
    "phase_speed": ("phase speed of the fastest admissible mode", "m s^-1"),
    "frequency": ("angular frequency Im s", "rad s^-1"),
    # the inputs that results report beside them (sweep grids, cohfipy vcrit)
    "particles.d": ("particle diameter d_1", "m"),
    "particles.rho": ("particle density rho_s", "kg m^-3"),
    "particles.E": ("Young's modulus E", "Pa"),
    "particles.nu": ("Poisson ratio nu", "-"),
    "particles.e_int": ("intrinsic restitution e_int", "-"),
    "cohesion.roughness": ("roughness lengths", "m"),
    "v_b_ratio": ("v_b,crit / v_a,crit", "-"),
    "d_min": ("van der Waals cut-off D_min", "m"),
    "vdw_work": ("van der Waals work W", "J"),
    "vdw_force_cap": ("van der Waals force cap F(D_min)", "N"),
    "rtol": ("relative tolerance", "-"),
}

#: the quantities whose steadiness decides ``steady`` and which an unsteady run averages
STEADY_KEYS = ("agglomerate_fraction", "entrainment_rate", "theta", "slip_singlet", "slip_doublet")
#: the end-of-run window, as a fraction of the run, over which ``steady`` is decided
STEADY_WINDOW = 0.25
#: a size class whose share of the primary particles stays below this over the window is absent: its
#: slip cannot move J_s or any reported mixture quantity by more than this relative amount, so its
#: velocity (a passive relaxation towards the gas with nothing in it) is not judged
ABSENT_SHARE = 1e-6
#: a quantity that stays within this factor of its numerical floor (theta at numerics.theta_floor) is
#: not a state of the flow but the floor: its relative change there is the integrator's noise
AT_FLOOR = 10.0
#: which size class's share each slip needs: the singlets' is 1 - f_agg, the doublets' f_agg
_SLIP_SHARE = {"slip_singlet": lambda f: 1.0 - f, "slip_doublet": lambda f: f}


def unit(key: str) -> str:
    """The SI unit of a reported key ("" if the key is not a known quantity)."""
    return QUANTITIES.get(key, ("", ""))[1]


def units_of(keys) -> dict:
    """{key: unit} for the known keys among ``keys`` (the JSON units block); a dotted parameter key
    such as ``cohesion.v_a_crit`` takes the unit of its last part when it has none of its own."""
    units = {k: unit(k) or unit(k.split(".")[-1]) for k in keys}
    return {k: u for k, u in units.items() if u}


def axis_label(key: str, scale_unit: str | None = None) -> str:
    """'label [unit]' for a figure axis (``scale_unit`` replaces the unit when values are rescaled)."""
    label, u = QUANTITIES.get(key, (key, ""))
    u = scale_unit if scale_unit is not None else u
    return f"{label} [{u}]" if u else label


def agglomerate_fraction(n_1, n_2):
    """f_agg = 2 n_2 / (n_1 + 2 n_2) [-]: the fraction of primary particles in doublets."""
    return 2.0 * n_2 / (n_1 + 2.0 * n_2)


def lab_frame_shift(u_g, eps_g, gas_velocity, kind):
    """The uniform velocity c [m s^-1] added to every phase so that the mean gas velocity is
    ``gas_velocity`` [m s^-1]: ``kind`` "interstitial" (u_g + c = U) or "superficial"
    (eps_g (u_g + c) = U). ``u_g`` [m s^-1] and ``eps_g`` [-] are the box means in the solved
    (zero-momentum) frame."""
    if kind == "interstitial":
        return gas_velocity - u_g
    if kind == "superficial":
        return gas_velocity / eps_g - u_g
    raise ValueError(f"gas velocity kind {kind!r}")


def entrainment_rate(rho_s, solids_flux):
    """J_s = rho_s <phi_1 u_1y + phi_2 u_2y> [kg m^-2 s^-1] from the lab-frame volumetric solids
    flux [m s^-1] (the box mean of phi_1 u_1y + phi_2 u_2y)."""
    return rho_s * solids_flux


def summarise(time, series: dict, *, steady_tolerance: float, averaging_window: float,
              floors: dict | None = None) -> dict:
    """The steady/unsteady summary of a run: every scene reports through this.

    ``steady``: the largest relative change (max - min)/|final| of the STEADY_KEYS over the last
    STEADY_WINDOW of the run is at most ``steady_tolerance``, judged only on quantities that exist:
    the slip of a size class whose share of the particles stays below ABSENT_SHARE, and a quantity that
    stays within AT_FLOOR of its entry in ``floors`` ({key: numerical floor}, e.g. theta's
    numerics.theta_floor [m^2 s^-2]), are listed in ``not_judged`` with the reason instead.
    ``mean``/``std``: each series' time average and standard deviation over the last
    ``averaging_window`` of the run (as the paper averages its DEM over the last second of two), from
    the samples (uniform in time). ``values``: what the run reports: the final values if steady, the
    window means if not.
    """
    t = np.asarray(time, dtype=float)
    t0, t1 = float(t[0]), float(t[-1])
    last = t >= t0 + (1.0 - STEADY_WINDOW) * (t1 - t0)
    floors = floors or {}
    f_agg = np.asarray(series["agglomerate_fraction"], dtype=float)[last] if "agglomerate_fraction" in series \
        else None
    changes, not_judged = {}, {}
    for key in STEADY_KEYS:
        if key not in series:
            continue
        q = np.asarray(series[key], dtype=float)[last]
        if key in _SLIP_SHARE and f_agg is not None and np.all(_SLIP_SHARE[key](f_agg) < ABSENT_SHARE):
            not_judged[key] = f"its size class holds under {ABSENT_SHARE:g} of the particles"
            continue
        if key in floors and np.all(np.abs(q) <= AT_FLOOR * floors[key]):
            not_judged[key] = f"at its numerical floor {floors[key]:g}"
            continue
        scale = max(abs(q[-1]), 1e-300)
        changes[key] = float((q.max() - q.min()) / scale)
    worst = max(changes.values()) if changes else 0.0
    steady = bool(np.isfinite(worst) and worst <= steady_tolerance)
    start = t1 - averaging_window * (t1 - t0)
    window = t >= start
    mean = {k: float(np.mean(np.asarray(v, dtype=float)[window])) for k, v in series.items()}
    std = {k: float(np.std(np.asarray(v, dtype=float)[window])) for k, v in series.items()}
    final = {k: float(np.asarray(v, dtype=float)[-1]) for k, v in series.items()}
    return dict(steady=steady, relative_change=changes, not_judged=not_judged,
                steady_window=[t0 + (1 - STEADY_WINDOW) * (t1 - t0), t1],
                average_window=[float(start), t1], mean=mean, std=std, final=final,
                values=final if steady else mean,
                reported_as="final values (steady)" if steady else
                f"means over t in [{start:.6g}, {t1:.6g}] s (not steady)")


__all__ = ["QUANTITIES", "STEADY_KEYS", "ABSENT_SHARE", "AT_FLOOR", "unit", "units_of", "axis_label",
           "agglomerate_fraction", "lab_frame_shift", "entrainment_rate", "summarise"]
