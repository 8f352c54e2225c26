"""Homogeneous cooling of a cohesive granular gas (no gas phase; Kellogg et al. 2017's test scene).

Starts hot (theta0 = 1e-3 m^2/s^2) so the success factors evolve as the gas cools: aggregation
takes over once sqrt(theta) falls towards v_a,crit. With v_a,crit = 0 it is Haff's law,
theta(t) = theta0 / (1 + zeta0(theta0) t / 2)^2 (tests/test_homogeneous.py).

    cohfipy run models/cooling.py
"""
import cohfipy as cf

scene = cf.Scene(
    name="cooling",
    particles=cf.Particles(d=64e-6, rho=2500.0, e_int=0.97),
    gas=None,
    cohesion=cf.Cohesion(v_a_crit=0.34e-2),
    solids_fraction=0.1,
    theta0=1e-3,
    end_time=2.0,
)
