"""Terms a model script adds to the balances (examples/riser_user_terms.py uses them).

Each is a function of the local state f(phi_1, phi_2, theta) [-, -, m^2 s^-2] returning the term
per unit volume, written with numpy operations only, so that it also takes the complex numbers
the stability analysis differentiates with.
"""
RHO_S = 2500.0          # the particles' density [kg m^-3] (the riser's glass beads)
DAMPING_RATE = 20.0     # [s^-1]
PULL = 0.5              # [m s^-2]


def damping(phi_1, phi_2, theta):
    """An extra loss of granular energy, (3/2) rho_s phi theta x DAMPING_RATE [W m^-3]: the
    fluctuations decay at DAMPING_RATE on top of the collisional cooling (a sink, >= 0)."""
    return 1.5 * RHO_S * (phi_1 + phi_2) * theta * DAMPING_RATE


def pull_down_singlets(phi_1, phi_2, theta):
    """A downward force on the singlets, rho_s phi_1 PULL [N m^-3], which the gas takes up again
    (:func:`push_up_gas`): an exchange between the phases, like an extra drag, so the mixture
    momentum is kept and the periodic riser still has a steady state (a net force on the box
    would accelerate it for ever, nothing in a periodic box holding it)."""
    return -RHO_S * phi_1 * PULL + 0.0 * theta


def push_up_gas(phi_1, phi_2, theta):
    """The gas's reaction to :func:`pull_down_singlets` [N m^-3]."""
    return RHO_S * phi_1 * PULL + 0.0 * theta


def constant_lift(phi_1, phi_2, theta):
    """A constant upward force on the gas, 1 N m^-3, not taken up by anything: the mixture
    momentum grows by 1 N s m^-3 a second (tests/test_user_terms.py)."""
    return 1.0 + 0.0 * (phi_1 + theta)


def constant_heating(phi_1, phi_2, theta):
    """A constant gain of granular energy, 1e-3 W m^-3 (a source, >= 0)."""
    return 1e-3 + 0.0 * (phi_1 + theta)


def lift_doublets(phi_1, phi_2, theta):
    """An upward force on the doublets, rho_s phi_2 PULL [N m^-3] (none where there are none)."""
    return RHO_S * phi_2 * PULL + 0.0 * theta
