"""The paper's unbounded riser (seed Table 3, Section 2.3): the main job of cohfipy.

64 um glass beads, air, fully periodic box of 0.3234 x 1.4375 x 0.3234 cm, uniform solids at rest,
all singlets, theta0 = 1e-6 m^2/s^2, run 2 s. v_a,crit = 0.34 cm/s (seed Case II), phi = 0.01.

    cohfipy run models/riser.py
    cohfipy run models/riser.py --set cohesion.v_a_crit=0.0059 --set solids_fraction=0.02 --json -
"""
import cohfipy as cf

scene = cf.Scene(
    name="riser",
    particles=cf.Particles(d=64e-6, rho=2500.0, e_int=0.97, E=10e6, nu=0.3),
    gas=cf.Gas(rho=0.97, mu=1.8335e-5, velocity=0.515),
    cohesion=cf.Cohesion(v_a_crit=0.34e-2, v_b_ratio=1.502, d12_ratio=1.2155),
    box=cf.Box(size=(0.3234375e-2, 1.4375e-2, 0.3234375e-2), cells=(25, 112, 25)),
    solids_fraction=0.01,
    theta0=1e-6,
    end_time=2.0,
    closures=dict(drag="koch_hill_benyahia", radial="carnahan_starling", kinetic="garzo_dufty_1999",
                  solids_drag="iddir_arastoopour", cohesion="kellogg_2017"),
    options=cf.Options(energy_exchange="gidaspow", collision_rates="events"),
)
