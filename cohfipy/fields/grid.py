"""The fully periodic box as a structured grid: cells, faces, neighbours, and FiPy's mesh of it.

A scene's ``box`` (W, H, L along x, y, z; y vertical) becomes a grid of the resolved axes:
1-D is the vertical column (y only: NY cells, height H), 2-D the x-y plane (NX x NY), 3-D all
three. Cells are numbered as FiPy numbers them (first resolved axis fastest). Every resolved axis
is periodic, so each cell has one face on its + side along each axis (face ``i`` of axis ``a``
lies between cell ``i`` and cell ``plus[a][i]``): N faces per axis, no boundary. Cell volumes are
the physical volume of the box divided by the cell count, so box totals are physical totals in
any dimension. Quantities on faces are arrays of length N per axis; velocities and fluxes across
a face are positive along +axis.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import InputError

SCENE_AXES = {"1d": (1,), "2d": (0, 1), "3d": (0, 1, 2)}   # physical axes (x=0, y=1, z=2) resolved
AXIS_NAMES = "xyz"


@dataclass(frozen=True)
class Grid:
    """A structured, fully periodic grid of ``cells`` along the resolved ``axes`` of a box."""

    kind: str                 # "1d" | "2d" | "3d"
    box_size: tuple           # (W, H, L) [m]
    cells: tuple              # cells along each resolved axis (first axis fastest)
    axes: tuple               # physical axes resolved (0 = x, 1 = y, 2 = z)

    @classmethod
    def of(cls, box, kind: str) -> "Grid":
        """The grid a scene of ``kind`` solves on, from ``box.size`` and ``box.cells``."""
        if kind not in SCENE_AXES:
            raise InputError("--scene", kind, f"must be one of {', '.join(SCENE_AXES)} for a field scene")
        axes = SCENE_AXES[kind]
        return cls(kind, tuple(float(s) for s in box.size), tuple(int(box.cells[a]) for a in axes), axes)

    # ------------------------------------------------------------------ geometry (cached: asked for in every term)
    @cached_property
    def dim(self) -> int:
        return len(self.axes)

    @cached_property
    def n(self) -> int:
        """Number of cells N."""
        return int(np.prod(self.cells))

    @cached_property
    def spacing(self) -> tuple:
        """Cell size along each resolved axis [m]."""
        return tuple(self.box_size[a] / c for a, c in zip(self.axes, self.cells))

    @cached_property
    def volume(self) -> float:
        """Cell volume [m^3]: the box volume over the cell count (the unresolved sizes included)."""
        return float(np.prod(self.box_size)) / self.n

    def area(self, a: int) -> float:
        """Area of the faces normal to resolved axis ``a`` [m^2]."""
        return self.areas[a]

    @cached_property
    def areas(self) -> tuple:
        """Areas of the faces normal to each resolved axis [m^2]."""
        return tuple(self.volume / h for h in self.spacing)

    @cached_property
    def index(self) -> np.ndarray:
        """Cell ids arranged as an array of shape ``cells[::-1]`` (last axis fastest in numpy)."""
        return np.arange(self.n).reshape(self.cells[::-1])

    @cached_property
    def plus(self) -> tuple:
        """For each resolved axis, the id of each cell's neighbour on its + side (periodic)."""
        out = []
        for a in range(self.dim):
            np_axis = self.dim - 1 - a
            out.append(np.roll(self.index, -1, axis=np_axis).ravel())
        return tuple(out)

    @cached_property
    def minus(self) -> tuple:
        """For each resolved axis, the id of each cell's neighbour on its - side (periodic)."""
        out = []
        for a in range(self.dim):
            np_axis = self.dim - 1 - a
            out.append(np.roll(self.index, 1, axis=np_axis).ravel())
        return tuple(out)

    @cached_property
    def centers(self) -> np.ndarray:
        """Cell centres, shape (dim, N) [m], along the resolved axes."""
        ijk = np.unravel_index(np.arange(self.n), self.cells[::-1])[::-1]
        return np.array([(np.asarray(i) + 0.5) * h for i, h in zip(ijk, self.spacing)])

    @cached_property
    def vertical(self) -> int:
        """Index of the vertical (y) axis among the resolved axes."""
        return self.axes.index(1)

    # ------------------------------------------------------------------ discrete calculus
    def face_average(self, q, a):
        """Arithmetic mean of a cell field on the faces of axis ``a`` (uniform grid: the linear
        interpolation FiPy's ``arithmeticFaceValue`` uses)."""
        return 0.5 * (q + q[self.plus[a]])

    def face_harmonic(self, q, a):
        """Harmonic mean 2 q_P q_N / (q_P + q_N) of a non-negative cell field on the faces of axis
        ``a`` (FiPy's ``harmonicFaceValue``): 0 where either cell's value is 0, so a coefficient
        that jumps by decades across a face takes the smaller side's value (Patankar 1980, s4.2.3)."""
        q_plus = q[self.plus[a]]
        total = q + q_plus
        inside = np.real(total) > 0.0
        return np.where(inside, 2.0 * q * q_plus / np.where(inside, total, 1.0), 0.0)

    def face_gradient(self, q, a):
        """d q / d x_a on the faces of axis ``a`` [q m^-1] (two-point, exact across the seam)."""
        return (q[self.plus[a]] - q) / self.spacing[a]

    def cell_gradient(self, q, a):
        """d q / d x_a at the cells, central (the mean of the two face gradients) [q m^-1]."""
        return (q[self.plus[a]] - q[self.minus[a]]) / (2.0 * self.spacing[a])

    def divergence(self, face_values):
        """Per-volume divergence of a face field: sum over axes of (U_f(+) - U_f(-))/h [U m^-1];
        ``face_values`` holds the normal component on the faces of each resolved axis."""
        out = 0.0
        for a, f in enumerate(face_values):
            out = out + (f - f[self.minus[a]]) / self.spacing[a]
        return out

    def upwind(self, q, velocity, a):
        """The upwind cell value on the faces of axis ``a`` for the face velocity ``velocity``."""
        return np.where(velocity >= 0.0, q, q[self.plus[a]])

    def face_value(self, q, velocity, a, scheme="upwind"):
        """The convected face value of a cell field: upwind of ``velocity`` or (``central``) the
        face average (numerics.convection)."""
        return self.upwind(q, velocity, a) if scheme == "upwind" else self.face_average(q, a)

    # ------------------------------------------------------------------ FiPy
    def fipy_mesh(self):
        """FiPy's periodic grid of this box (PeriodicGrid1D/2D/3D, imported on first use)."""
        from . import _fipy

        fp = _fipy.fipy()
        h, c = self.spacing, self.cells
        if self.dim == 1:
            return fp.PeriodicGrid1D(nx=c[0], dx=h[0])
        if self.dim == 2:
            return fp.PeriodicGrid2D(nx=c[0], ny=c[1], dx=h[0], dy=h[1])
        return fp.PeriodicGrid3D(nx=c[0], ny=c[1], nz=c[2], dx=h[0], dy=h[1], dz=h[2])

    def fipy_face_map(self, mesh):
        """For each FiPy face: (axis, our face id), or (-1, -1) for FiPy's leftover exterior faces
        of a periodic grid (which carry nothing); found from the face centres, so per-axis face
        arrays become FiPy FaceVariables."""
        normals = np.asarray(mesh.faceNormals)
        centers = np.asarray(mesh.faceCenters)
        exterior = np.asarray(mesh.exteriorFaces)
        axis = np.argmax(np.abs(normals), axis=0)
        h, c = self.spacing, self.cells
        ijk = []
        for b in range(self.dim):
            along = np.rint(centers[b] / h[b] - 1.0) % c[b]     # faces normal to b: cell on their - side
            across = np.floor(centers[b] / h[b]) % c[b]         # other faces: the cell they lie on
            ijk.append(np.where(axis == b, along, across).astype(int))
        flat = np.zeros(axis.size, dtype=int)
        stride = 1
        for b in range(self.dim):
            flat += ijk[b] * stride
            stride *= c[b]
        out_axis = np.where(exterior, -1, axis)
        out_face = np.where(exterior, -1, flat)
        return out_axis, out_face

    def to_fipy_faces(self, mesh, per_axis, *, normal=False):
        """FiPy face values from per-axis face arrays. ``normal=True``: a rank-1 FaceVariable value
        (shape (dim, faces)) whose normal component is the given value."""
        f_axis, f_id = self.fipy_face_map(mesh)
        values = np.zeros(f_axis.size)
        for a in range(self.dim):
            sel = f_axis == a
            values[sel] = np.asarray(per_axis[a])[f_id[sel]]
        if not normal:
            return values
        vec = np.zeros((self.dim, f_axis.size))
        for a in range(self.dim):
            sel = f_axis == a
            vec[a, sel] = values[sel]
        return vec


__all__ = ["Grid", "SCENE_AXES", "AXIS_NAMES"]
