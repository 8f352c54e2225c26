"""Case II (seed Section 2.3, Figs. 3a-d, 4a): v_a,crit = 0.34 and 0.59 cm/s, phi = 0.0025 ... 0.04.

    cohfipy sweep models/case2.py --jobs 2
"""
import dataclasses

import cohfipy as cf

scene = dataclasses.replace(cf.load_model("riser.py").scene, name="case2")

V_HIGH, V_LOW = 0.59e-2, 0.34e-2
sweep = cf.Sweep(
    name="case2",
    grid={"cohesion.v_a_crit": [V_LOW, V_HIGH],
          "solids_fraction": [0.00225, 0.0025, 0.005, 0.01, 0.02, 0.03, 0.04]},
    x="solids_fraction",
    figures=[
        cf.Figure("fig3a", y="agglomerate_fraction", where={"cohesion.v_a_crit": V_HIGH},
                  title="Case II, v_a,crit = 0.59 cm/s: agglomerate fraction (Fig. 3a)"),
        cf.Figure("fig3b", y="entrainment_rate", where={"cohesion.v_a_crit": V_HIGH},
                  title="Case II, v_a,crit = 0.59 cm/s: entrainment rate (Fig. 3b)"),
        cf.Figure("fig3c", y="agglomerate_fraction", where={"cohesion.v_a_crit": V_LOW},
                  title="Case II, v_a,crit = 0.34 cm/s: agglomerate fraction (Fig. 3c)"),
        cf.Figure("fig3d", y="entrainment_rate", where={"cohesion.v_a_crit": V_LOW},
                  title="Case II, v_a,crit = 0.34 cm/s: entrainment rate (Fig. 3d)"),
        cf.Figure("fig4a", y="theta", where={"cohesion.v_a_crit": V_LOW},
                  title="Case II, v_a,crit = 0.34 cm/s: granular temperature (Fig. 4a)"),
        cf.Figure("case2_agglomerate_fraction", y="agglomerate_fraction",
                  title="Case II: agglomerate fraction, both cohesion levels"),
    ],
)
