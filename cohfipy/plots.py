"""Matplotlib figures: sweep curves like the paper's Figs. 2-4, and run time series."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# label and display factor of each quantity (the paper plots v_a,crit in cm/s)
LABELS = {
    "cohesion.v_a_crit": ("critical velocity of agglomeration $v_{a,crit}$ [cm/s]", 100.0),
    "solids_fraction": (r"solid volume fraction $\varepsilon_s$ [-]", 1.0),
    "cohesion.hamaker": ("Hamaker constant A [1e-20 J]", 1e20),
    "agglomerate_fraction": ("fraction of particles in agglomerates [-]", 1.0),
    "entrainment_rate": (r"entrainment rate $J_s$ [kg m$^{-2}$ s$^{-1}$]", 1.0),
    "theta": (r"granular temperature $T_s/m_1$ [m$^2$/s$^2$]", 1.0),
    "slip_singlet": ("singlet slip velocity [m/s]", 1.0),
    "slip_doublet": ("doublet slip velocity [m/s]", 1.0),
    "e_eff": (r"$\langle e_{eff} \rangle$ [-]", 1.0),
}


def _label(key):
    return LABELS.get(key, (key, 1.0))


def _matches(row, where):
    return all(abs(float(row[k]) - float(v)) <= 1e-12 * max(1.0, abs(float(v))) if isinstance(v, (int, float))
               else row[k] == v for k, v in where.items())


def sweep_figure(rows, figure, x, path, *, series_key=None):
    """Draw ``figure.y`` against ``x`` for the rows matching ``figure.where``; one curve per value
    of ``series_key`` (another grid key), if given. Returns the path written."""
    rows = [r for r in rows if _matches(r, figure.where)]
    xl, xf = _label(x)
    yl, yf = _label(figure.y)
    fig, ax = plt.subplots(figsize=(5.0, 3.8), dpi=110)
    groups = {}
    for r in rows:
        groups.setdefault(r.get(series_key) if series_key else None, []).append(r)
    for key, grp in sorted(groups.items(), key=lambda kv: (kv[0] is None, kv[0])):
        grp = sorted(grp, key=lambda r: r[x])
        label = None if key is None else f"{_label(series_key)[0].split(' [')[0]} = {key * _label(series_key)[1]:g}"
        ax.plot([r[x] * xf for r in grp], [r[figure.y] * yf for r in grp], "o-", label=label)
        unsteady = [r for r in grp if not r.get("steady", True)]
        if unsteady:
            ax.plot([r[x] * xf for r in unsteady], [r[figure.y] * yf for r in unsteady], "rx", ms=9,
                    label="not steady")
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    ax.set_title(figure.title or figure.name, fontsize=9)
    if any(lbl for lbl in ax.get_legend_handles_labels()[1]):
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def time_series_figure(time, series, path, *, keys=("agglomerate_fraction", "theta", "entrainment_rate",
                                                     "slip_singlet", "slip_doublet")):
    """The run's history: one panel per quantity (theta on a log axis)."""
    keys = [k for k in keys if k in series]
    fig, axes = plt.subplots(len(keys), 1, figsize=(5.5, 1.7 * len(keys)), dpi=110, sharex=True)
    axes = [axes] if len(keys) == 1 else axes
    for ax, key in zip(axes, keys):
        ax.plot(time, series[key])
        ax.set_ylabel(_label(key)[0].split(" [")[0], fontsize=8)
        if key == "theta":
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
