"""Case I (seed Section 2.3, Fig. 2a-b): phi = 0.01, v_a,crit = 0.22 ... 0.59 cm/s.

    cohfipy sweep models/case1.py --jobs 2
"""
import dataclasses

import cohfipy as cf

scene = dataclasses.replace(cf.load_model("riser.py").scene, name="case1", solids_fraction=0.01)

sweep = cf.Sweep(
    name="case1",
    grid={"cohesion.v_a_crit": [0.22e-2, 0.34e-2, 0.45e-2, 0.59e-2]},
    x="cohesion.v_a_crit",
    figures=[
        cf.Figure("fig2a", y="agglomerate_fraction", title="Case I: agglomerate fraction (Fig. 2a)"),
        cf.Figure("fig2b", y="entrainment_rate", title="Case I: entrainment rate (Fig. 2b)"),
        cf.Figure("case1_theta", y="theta", title="Case I: granular temperature"),
    ],
)
