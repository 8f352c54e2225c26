"""Declarative model scripts: a Python file that defines ``scene`` (and, for sweeps, ``sweep``).

A model script is ordinary Python; it is executed with ``__file__`` set, and relative paths given
to :func:`load_model` inside it resolve against the script's own folder, so one model can build on
another (``base = cf.load_model("riser.py").scene``).
"""
from __future__ import annotations

import itertools
import os
import runpy
from dataclasses import dataclass, field
from typing import Optional

from . import scripts
from .errors import InputError
from .params import Scene, check_name, conflicting, replace_dotted



@dataclass(frozen=True)
class Figure:
    """One figure of a sweep: ``y`` against the sweep's ``x`` for the rows matching ``where``."""

    name: str                 #: file stem, e.g. "fig2a"
    y: str                    #: a result key, e.g. "agglomerate_fraction"
    where: dict = field(default_factory=dict)   #: {dotted key: value} filter
    title: str = ""

    def __post_init__(self):
        from .report import QUANTITIES

        check_name("figure.name", self.name)
        if self.y not in QUANTITIES:
            raise InputError(f"figure {self.name}.y", self.y, f"must be a reported quantity: {', '.join(QUANTITIES)}")
        if not isinstance(self.where, dict):
            raise InputError(f"figure {self.name}.where", self.where, "must be a dict {grid key: value}")

    def matches(self, row: dict) -> bool:
        """Whether a sweep row (or point) has the values of ``where`` (numbers to 1e-12 relative)."""
        return all(abs(float(row[k]) - float(v)) <= 1e-12 * max(1.0, abs(float(v))) if _is_number(v)
                   else row[k] == v for k, v in self.where.items())


def _is_number(value) -> bool:
    import numbers

    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class Sweep:
    """A parameter sweep: the cartesian product of ``grid`` applied to the model's scene."""

    grid: dict                #: {dotted key: [values]}
    x: str                    #: abscissa of the figures (a key of ``grid``)
    figures: tuple = ()       #: :class:`Figure` s to draw
    name: str = "sweep"

    def __post_init__(self):
        import numpy as np

        if (not isinstance(self.grid, dict) or not self.grid
                or any(not isinstance(v, (list, tuple, np.ndarray)) or np.ndim(v) != 1 or len(v) == 0
                       for v in self.grid.values())):
            raise InputError("sweep.grid", self.grid, "must map each dotted key to a non-empty list (or 1-D array)")
        # plain Python values: numpy arrays and numpy scalars become lists of floats, ints, strings
        object.__setattr__(self, "grid", {k: (v.tolist() if isinstance(v, np.ndarray)
                                              else [x.item() if isinstance(x, np.generic) else x for x in v])
                                          for k, v in self.grid.items()})
        pair = conflicting(self.grid)
        if pair:
            raise InputError("sweep.grid", sorted(pair), "both name one setting: sweep one of the two")
        if self.x not in self.grid:
            raise InputError("sweep.x", self.x, f"must be one of the grid keys {list(self.grid)}")
        check_name("sweep.name", self.name)
        object.__setattr__(self, "figures", tuple(self.figures))
        for fig in self.figures:
            if not isinstance(fig, Figure):
                raise InputError("sweep.figures", fig, "must be cohfipy.Figure(...) items")
            for key in fig.where:
                if key not in self.grid:
                    raise InputError(f"figure {fig.name}.where", key, f"must be a grid key: {', '.join(self.grid)}")
        if len({f.name for f in self.figures}) != len(self.figures):
            raise InputError("sweep.figures", [f.name for f in self.figures], "figure names must differ")

    def check_settings(self, keys) -> None:
        """Refuse ``--set`` keys that the grid sweeps, or that conflict with a grid key."""
        for key in keys:
            if key in self.grid:
                raise InputError("--set", key, f"is swept by '{self.name}' (grid {self.grid[key]}); "
                                               "change the grid in the model script instead")
        pair = conflicting(keys, self.grid)
        if pair:
            raise InputError("--set", pair[0], f"conflicts with the grid key {pair[1]} of sweep '{self.name}': "
                                               "both name one setting; give one of the two")

    def check(self, base: Scene, kind: str = "homogeneous") -> None:
        """Validate every point's scene, and that each figure's ``y`` is a quantity that the runs
        of the points it draws report (the rows it is drawn from), before any work."""
        from .homogeneous import row_keys

        for point, scene in self.scenes(base):
            keys = row_keys(scene) | set(point)
            for fig in self.figures:
                if fig.matches(point) and fig.y not in keys:
                    raise InputError(f"figure {fig.name}.y", fig.y,
                                     f"is not a result of this sweep's runs (point {point} reports: "
                                     f"{', '.join(sorted(k for k in keys if '.' not in k))})")

    def points(self) -> list[dict]:
        """Every combination, as {dotted key: value}, in grid order."""
        keys = list(self.grid)
        return [dict(zip(keys, combo)) for combo in itertools.product(*(self.grid[k] for k in keys))]

    def scenes(self, base: Scene) -> list[tuple[dict, Scene]]:
        """(point, scene) for every point; every scene is validated before any is run."""
        out = []
        for point in self.points():
            scene = base
            for key, value in point.items():
                scene = replace_dotted(scene, key, value)
            out.append((point, scene))
        return out


def _where(exc: BaseException) -> str:
    """'ZeroDivisionError at models/x.py:12: division by zero': the innermost frame in user code
    (not in Python's library, installed packages or cohfipy itself)."""
    import sys
    import traceback

    library = tuple({os.path.realpath(p) for p in (sys.prefix, sys.base_prefix, os.path.dirname(os.__file__))})
    own = os.path.dirname(os.path.realpath(__file__))
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if not os.path.realpath(f.filename).startswith(library + (own,))]
    at = f" at {frames[-1].filename}:{frames[-1].lineno}" if frames else ""
    return f"{type(exc).__name__}{at}: {exc}"


@dataclass(frozen=True)
class ModelScript:
    path: str
    scene: Scene
    sweep: Optional[Sweep]
    namespace: dict


def load_model(path: str) -> ModelScript:
    """Execute a model script and return its ``scene`` (required) and ``sweep`` (optional).

    Parameters
    ----------
    path : str
        A Python file that defines ``scene`` (a :class:`cohfipy.Scene`) and may define ``sweep``
        (a :class:`cohfipy.Sweep`). A relative path given inside a model script (another script,
        a plugin ``"file.py:function"``) resolves against that script's folder first.

    Returns
    -------
    ModelScript
        ``.scene``, ``.sweep`` (or None), ``.path`` and the script's ``.namespace``.

    Raises
    ------
    cohfipy.InputError
        No such file, no ``scene`` in it, or anything the script raises, in one line saying
        where (the file and line).

    Examples
    --------
    >>> import os, cohfipy as cf
    >>> riser = os.path.join(os.path.dirname(cf.__file__), os.pardir, "models", "riser.py")
    >>> model = cf.load_model(riser)
    >>> model.scene.cohesion.v_a_crit, model.scene.box.cells
    (0.0034, (25, 112, 25))
    >>> cf.load_model("no/such/model.py")
    Traceback (most recent call last):
    ...
    cohfipy.errors.InputError: MODEL = 'no/such/model.py': no such model file (a Python script defining 'scene')
    """
    path = scripts.beside_script(path) or path
    if not os.path.isfile(path):
        raise InputError("MODEL", path, "no such model file (a Python script defining 'scene')")
    path = os.path.abspath(path)
    try:
        with scripts.loading(path):
            namespace = runpy.run_path(path, run_name="cohfipy_model")
    except KeyboardInterrupt:
        raise
    except InputError as exc:   # a bad value in the script: say where it is (innermost script only)
        import traceback

        lines = [f.lineno for f in traceback.extract_tb(exc.__traceback__) if f.filename == path]
        if lines and not getattr(exc, "located", False):
            exc = InputError(exc.parameter, exc.value, f"{exc.allowed} (at {path}:{lines[-1]})")
            exc.located = True
        raise exc from None
    except SyntaxError as exc:
        raise InputError("MODEL", path, f"SyntaxError at {exc.filename}:{exc.lineno}: {exc.msg}") from None
    except SystemExit as exc:
        raise InputError("MODEL", path, f"called exit({exc.code!r}) while being loaded") from None
    except BaseException as exc:   # noqa: BLE001 - the model script's own error: say where, in one line
        raise InputError("MODEL", path, f"raised {_where(exc)}") from None
    scene = namespace.get("scene")
    if not isinstance(scene, Scene):
        raise InputError("MODEL", path, "must define 'scene = cohfipy.Scene(...)'")
    sweep = namespace.get("sweep")
    if sweep is not None and not isinstance(sweep, Sweep):
        raise InputError("MODEL", path, "'sweep' must be a cohfipy.Sweep")
    return ModelScript(path, scene, sweep, namespace)
