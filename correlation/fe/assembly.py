"""A structure (nodes and elements) and its global sparse matrices, split by region.

:class:`Structure` holds what a model file describes once it is meshed: nodes, beams, lumped
masses, springs and dampers between DOFs or to ground, rigid links (master–slave) and fixed DOFs,
every element tagged with a *region*. :func:`assemble` turns it into an :class:`Assembly`: the
global matrices ``M_g``, ``K_g``, ``C_g`` as sums of per-region sparse parts, and the constraint
transformation ``T`` (``N × n``) with ``u = T q``, so that ``M = Tᵀ M_g T``, ``K = Tᵀ K_g T`` and a
reduced shape expands as ``φ = T ϕ`` (Lisitano et al. 2021, Eqs. 1 and 3).

Global DOF ``6 i + (d − 1)`` is direction ``d`` (UFF code 1 … 6) of the ``i``-th node in
``Structure.node_ids``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Iterable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from ema.dof import DOF
from ema.errors import InputError, ModelError

from .elements import Material, Section, beam_matrices, lumped_mass_matrix

__all__ = [
    "Beam",
    "LumpedMass",
    "Spring",
    "Damper",
    "RigidLink",
    "Structure",
    "Assembly",
    "assemble",
    "constraint_transform",
]


def _vector3(value, *, what: str, field_name: str) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != 3 or not np.all(np.isfinite(arr)):
        raise InputError(f"{what}: {field_name} must be 3 finite numbers; got {value!r}", field=field_name)
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class Beam:
    """A Timoshenko beam between two nodes (ids), oriented by a reference vector."""

    nodes: tuple[int, int]
    section: Section
    material: Material
    orientation: tuple[float, float, float]
    region: str
    name: str = ""

    def __post_init__(self) -> None:
        if len(self.nodes) != 2 or self.nodes[0] == self.nodes[1]:
            raise InputError(f"beam {self.name!r}: needs two distinct nodes; got {self.nodes}", field="nodes")
        object.__setattr__(self, "nodes", (int(self.nodes[0]), int(self.nodes[1])))
        object.__setattr__(self, "orientation", _vector3(self.orientation, what=f"beam {self.name!r}", field_name="orientation"))


@dataclass(frozen=True)
class LumpedMass:
    """A point mass (kg) with rotary inertia ``(Ixx, Iyy, Izz)`` (kg·m²) at a node."""

    node: int
    mass: float
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    region: str = "lumped"
    name: str = ""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mass) and self.mass >= 0):
            raise InputError(f"mass {self.name!r}: mass must be >= 0 kg; got {self.mass}", field="mass")
        inertia = _vector3(self.inertia, what=f"mass {self.name!r}", field_name="inertia")
        if min(inertia) < 0:
            raise InputError(f"mass {self.name!r}: inertia must be >= 0 kg·m²; got {inertia}", field="inertia")
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "mass", float(self.mass))


@dataclass(frozen=True)
class Spring:
    """A linear spring between two DOFs, or from one DOF to ground (``b = None``).

    ``value`` is N/m for translations and N·m/rad for rotations.
    """

    a: DOF
    b: DOF | None
    value: float
    region: str = "lumped"
    name: str = ""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.value) and self.value >= 0):
            raise InputError(f"{type(self).__name__.lower()} {self.name!r}: value must be >= 0; got {self.value}", field="value")
        object.__setattr__(self, "value", float(self.value))
        for key in ("a", "b"):
            dof = getattr(self, key)
            if dof is not None and not isinstance(dof, DOF):
                object.__setattr__(self, key, DOF.parse(dof) if isinstance(dof, str) else DOF(*dof))
        if self.a.direction == 0 or (self.b is not None and self.b.direction == 0):
            raise InputError(f"{type(self).__name__.lower()} {self.name!r}: DOFs need a direction 1…6", field="dofs")


@dataclass(frozen=True)
class Damper(Spring):
    """A viscous damper between two DOFs or to ground; ``value`` in N·s/m (or N·m·s/rad)."""


@dataclass(frozen=True)
class RigidLink:
    """Rigid joint: every slave node follows the master node's roto-translation."""

    master: int
    slaves: tuple[int, ...]
    region: str = "rigid"
    name: str = ""

    def __post_init__(self) -> None:
        slaves = tuple(int(s) for s in self.slaves)
        if self.master in slaves:
            raise InputError(f"rigid link {self.name!r}: master {self.master} is also a slave", field="slaves")
        object.__setattr__(self, "slaves", slaves)
        object.__setattr__(self, "master", int(self.master))


def _ro(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Structure:
    """Nodes and elements of an FE model (SI units).

    Parameters
    ----------
    node_ids
        Node numbers ``(n_nodes,)``, unique, >= 0 (they label the DOFs as ``DOF(node, dir)``).
    coords
        Node coordinates ``(n_nodes, 3)`` (m).
    beams, masses, springs, dampers, rigid_links
        The elements.
    fixed
        DOFs fixed to ground (boundary conditions).
    points
        Named points: name → node id.
    groups
        Named groups of regions: name → region names (e.g. ``left_leg`` → its modules' regions).
    suspension
        The regions of the springs that are the test's suspension, not structure (a model file's
        configuration ``springs``, e.g. elastic bands): a mode whose strain energy is mostly there
        is a rigid-body mode (:func:`~correlation.fe.eigen.solve_modes`). Empty: none.
    """

    node_ids: np.ndarray
    coords: np.ndarray
    beams: tuple[Beam, ...] = ()
    masses: tuple[LumpedMass, ...] = ()
    springs: tuple[Spring, ...] = ()
    dampers: tuple[Damper, ...] = ()
    rigid_links: tuple[RigidLink, ...] = ()
    fixed: tuple[DOF, ...] = ()
    points: Mapping[str, int] = field(default_factory=dict)
    groups: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    suspension: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        ids = np.asarray(self.node_ids, dtype=np.int64).reshape(-1)
        coords = np.asarray(self.coords, dtype=float)
        if coords.shape != (ids.size, 3):
            raise InputError(f"coords has shape {coords.shape}; expected ({ids.size}, 3)", field="coords")
        if not np.all(np.isfinite(coords)):
            raise InputError("node coordinates hold NaN or Inf", field="coords")
        if np.unique(ids).size != ids.size:
            values, counts = np.unique(ids, return_counts=True)
            raise InputError(f"duplicate node id {int(values[counts > 1][0])}", field="node_ids")
        object.__setattr__(self, "node_ids", _ro(ids))
        object.__setattr__(self, "coords", _ro(coords))
        for name in ("beams", "masses", "springs", "dampers", "rigid_links", "fixed", "suspension"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "points", MappingProxyType(dict(self.points)))
        object.__setattr__(self, "groups", MappingProxyType({k: tuple(v) for k, v in self.groups.items()}))
        index = self.index
        for i, beam in enumerate(self.beams):
            for node in beam.nodes:
                if node not in index:
                    raise InputError(f"beam {beam.name or i!r} refers to missing node {node}", record=beam.name or i, field="nodes")
        for i, m in enumerate(self.masses):
            if m.node not in index:
                raise InputError(f"mass {m.name or i!r} refers to missing node {m.node}", record=m.name or i, field="node")
        for kind in (self.springs, self.dampers):
            for i, s in enumerate(kind):
                for dof in (s.a, s.b):
                    if dof is not None and dof.node not in index:
                        raise InputError(f"element {s.name or i!r} refers to missing node {dof.node}", record=s.name or i, field="dofs")
        for i, link in enumerate(self.rigid_links):
            for node in (link.master, *link.slaves):
                if node not in index:
                    raise InputError(f"rigid link {link.name or i!r} refers to missing node {node}", record=link.name or i, field="nodes")
        for dof in self.fixed:
            if dof.node not in index:
                raise InputError(f"fixed DOF {dof} refers to a missing node", field="fixed")
        for name, node in self.points.items():
            if node not in index:
                raise InputError(f"point {name!r} refers to missing node {node}", record=name, field="node")

    @property
    def index(self) -> dict[int, int]:
        """Node id → row in ``coords``."""
        cached = self.__dict__.get("_index")
        if cached is None:
            cached = {int(n): i for i, n in enumerate(self.node_ids)}
            object.__setattr__(self, "_index", cached)
        return cached

    @property
    def dofs(self) -> tuple[DOF, ...]:
        """The ``N = 6 n_nodes`` global DOFs, in global order."""
        return tuple(DOF(int(n), d) for n in self.node_ids for d in range(1, 7))

    def dof_index(self, dofs: Iterable[DOF]) -> np.ndarray:
        """Global indices of ``dofs`` (the sign of the direction is ignored)."""
        index = self.index
        out = []
        for dof in dofs:
            if dof.node not in index:
                raise InputError(f"no node {dof.node} in the model", field="dofs")
            if dof.axis == 0:
                raise InputError(f"DOF {dof} has no direction", field="dofs")
            out.append(6 * index[dof.node] + dof.axis - 1)
        return np.asarray(out, dtype=np.int64)

    @property
    def regions(self) -> tuple[str, ...]:
        """Every region an element is tagged with, sorted."""
        names = {b.region for b in self.beams} | {m.region for m in self.masses}
        names |= {s.region for s in self.springs} | {d.region for d in self.dampers}
        return tuple(sorted(names))

    def suspension_springs(self) -> tuple["Spring", ...]:
        """The springs of the :attr:`suspension` regions."""
        return tuple(s for s in self.springs if s.region in self.suspension)

    def region_nodes(self, region: str) -> np.ndarray:
        """Ids of the nodes touched by the elements of a region or group."""
        wanted = set(self.expand_region(region))
        nodes = {n for b in self.beams if b.region in wanted for n in b.nodes}
        nodes |= {m.node for m in self.masses if m.region in wanted}
        nodes |= {link.master for link in self.rigid_links if link.region in wanted}
        nodes |= {s for link in self.rigid_links if link.region in wanted for s in link.slaves}
        return np.array(sorted(nodes), dtype=np.int64)

    def expand_region(self, name: str) -> tuple[str, ...]:
        """The leaf regions of a region or group name (groups may contain groups)."""
        out: list[str] = []
        stack = [name]
        seen = set()
        while stack:
            item = stack.pop()
            if item in seen:
                continue
            seen.add(item)
            if item in self.groups:
                stack.extend(reversed(self.groups[item]))
            else:
                out.append(item)
        return tuple(out)

    def with_elements(
        self,
        *,
        masses: Sequence[LumpedMass] = (),
        springs: Sequence[Spring] = (),
        dampers: Sequence[Damper] = (),
        fixed: Sequence[DOF] = (),
    ) -> "Structure":
        """A copy with lumped elements and fixed DOFs added."""
        return replace(
            self,
            masses=self.masses + tuple(masses),
            springs=self.springs + tuple(springs),
            dampers=self.dampers + tuple(dampers),
            fixed=self.fixed + tuple(fixed),
        )

    def with_rigid_links(self, rigid_links: Sequence[RigidLink]) -> "Structure":
        """A copy with another set of rigid links (same nodes and elements)."""
        return replace(self, rigid_links=tuple(rigid_links))

    def total_mass(self) -> float:
        """Total mass (kg) of beams and lumped masses."""
        beam = sum(b.material.rho * b.section.A * self.beam_length(b) for b in self.beams)
        return float(beam + sum(m.mass for m in self.masses))

    def beam_length(self, beam: Beam) -> float:
        i, j = self.index[beam.nodes[0]], self.index[beam.nodes[1]]
        return float(np.linalg.norm(self.coords[j] - self.coords[i]))


def _scatter(
    blocks: np.ndarray, rows: np.ndarray, labels: Sequence[str], N: int
) -> dict[str, sp.csr_matrix]:
    """Sum element blocks ``(n, k, k)`` with global indices ``rows (n, k)`` into one matrix per label."""
    out: dict[str, sp.csr_matrix] = {}
    labels = np.asarray(labels, dtype=object)
    for label in sorted(set(labels.tolist())):
        sel = np.flatnonzero(labels == label)
        b = blocks[sel]
        r = rows[sel]
        k = r.shape[1]
        I = np.repeat(r, k, axis=1).reshape(-1)
        J = np.tile(r, (1, k)).reshape(-1)
        mat = sp.coo_matrix((b.reshape(-1), (I, J)), shape=(N, N)).tocsr()
        mat.sum_duplicates()
        out[label] = mat
    return out


def _two_dof_parts(elements: Sequence[Spring], structure: Structure, N: int) -> dict[str, sp.csr_matrix]:
    parts: dict[str, list] = {}
    for e in elements:
        ia = int(structure.dof_index([e.a])[0])
        sa = e.a.sign
        if e.b is None:
            rows, cols, vals = [ia], [ia], [e.value]
        else:
            ib = int(structure.dof_index([e.b])[0])
            sb = e.b.sign
            rows = [ia, ia, ib, ib]
            cols = [ia, ib, ia, ib]
            vals = [e.value, -e.value * sa * sb, -e.value * sa * sb, e.value]
        entry = parts.setdefault(e.region, [[], [], []])
        entry[0].extend(rows)
        entry[1].extend(cols)
        entry[2].extend(vals)
    return {k: sp.coo_matrix((v[2], (v[0], v[1])), shape=(N, N)).tocsr() for k, v in parts.items()}


def _add(a: dict[str, sp.csr_matrix], b: Mapping[str, sp.csr_matrix]) -> dict[str, sp.csr_matrix]:
    out = dict(a)
    for k, v in b.items():
        out[k] = out[k] + v if k in out else v
    return out


def constraint_transform(structure: Structure) -> tuple[sp.csr_matrix, tuple[DOF, ...]]:
    """The constraint transformation ``T`` (``N × n``) and the ``n`` independent DOFs.

    Rigid links make every slave node follow its master, ``u_s = u_m + θ_m × (x_s − x_m)``,
    ``θ_s = θ_m``; chains of links are followed to their root master. Fixed DOFs are removed.

    Raises
    ------
    ModelError
        A node slave of two masters, a cycle of links, or a fixed DOF on a slave node.
    """
    index = structure.index
    n_nodes = len(structure.node_ids)
    N = 6 * n_nodes
    master_of: dict[int, int] = {}
    for k, link in enumerate(structure.rigid_links):
        for s in link.slaves:
            if s in master_of and master_of[s] != link.master:
                raise ModelError(
                    f"node {s} is a slave of two masters ({master_of[s]} and {link.master})",
                    record=link.name or k,
                    field="slaves",
                )
            master_of[s] = link.master
    root: dict[int, int] = {}
    for s in master_of:
        chain = [s]
        node = s
        while node in master_of:
            node = master_of[node]
            if node in chain:
                raise ModelError(f"rigid links form a cycle through node {node}", field="rigid_links")
            chain.append(node)
        root[s] = node
    fixed = {(d.node, d.axis) for d in structure.fixed}
    for node, axis in fixed:
        if node in root:
            raise ModelError(f"fixed DOF {DOF(node, axis)} is on node {node}, a slave of a rigid link; fix the master instead", field="fixed")
    # Columns: the DOFs of independent nodes that are not fixed.
    col = -np.ones(N, dtype=np.int64)
    active = []
    for nid in structure.node_ids:
        nid = int(nid)
        if nid in root:
            continue
        for d in range(1, 7):
            if (nid, d) in fixed:
                continue
            col[6 * index[nid] + d - 1] = len(active)
            active.append(DOF(nid, d))
    rows, cols, vals = [], [], []
    gidx = np.flatnonzero(col >= 0)
    rows.extend(gidx.tolist())
    cols.extend(col[gidx].tolist())
    vals.extend([1.0] * gidx.size)
    coords = structure.coords
    for s, r in root.items():
        i_s, i_r = index[s], index[r]
        dx, dy, dz = coords[i_s] - coords[i_r]
        base_s, base_r = 6 * i_s, 6 * i_r
        # (slave dof offset, master dof offset, coefficient)
        terms = [
            (0, 0, 1.0), (0, 4, dz), (0, 5, -dy),
            (1, 1, 1.0), (1, 5, dx), (1, 3, -dz),
            (2, 2, 1.0), (2, 3, dy), (2, 4, -dx),
            (3, 3, 1.0), (4, 4, 1.0), (5, 5, 1.0),
        ]
        for a, b, c in terms:
            j = col[base_r + b]
            if j >= 0 and c != 0.0:
                rows.append(base_s + a)
                cols.append(int(j))
                vals.append(float(c))
    T = sp.coo_matrix((vals, (rows, cols)), shape=(N, len(active))).tocsr()
    return T, tuple(active)


def _frozen_parts(parts: Mapping[str, sp.csr_matrix]) -> Mapping[str, sp.csr_matrix]:
    return MappingProxyType(dict(parts))


@dataclass(frozen=True)
class Assembly:
    """Global matrices of a :class:`Structure` by region, and its constraint transformation.

    Attributes
    ----------
    structure
        The structure assembled.
    stiffness_parts, mass_parts, damping_parts
        Region → global sparse matrix ``(N, N)``: ``K_g = Σ_r K_r`` etc. (N/m, kg, N·s/m).
    transform
        ``T`` (``N × n``), with ``u = T q``.
    active
        The ``n`` independent DOFs (columns of ``T``).
    """

    structure: Structure
    stiffness_parts: Mapping[str, sp.csr_matrix]
    mass_parts: Mapping[str, sp.csr_matrix]
    damping_parts: Mapping[str, sp.csr_matrix]
    transform: sp.csr_matrix
    active: tuple[DOF, ...]

    @property
    def N(self) -> int:
        """Number of global DOFs."""
        return int(self.transform.shape[0])

    @property
    def n(self) -> int:
        """Number of independent DOFs after the master–slave and boundary reduction."""
        return int(self.transform.shape[1])

    @property
    def dofs(self) -> tuple[DOF, ...]:
        return self.structure.dofs

    def _sum(self, parts: Mapping[str, sp.csr_matrix], scale: Mapping[str, float] | None) -> sp.csr_matrix:
        scale = dict(scale or {})
        leaf_scale: dict[str, float] = {}
        for name, s in scale.items():
            leaves = self.structure.expand_region(name)
            if not any(leaf in parts or leaf in self.structure.regions for leaf in leaves):
                raise InputError(f"no region or group {name!r}; known: {', '.join(self.structure.regions)}", field="scale")
            for leaf in leaves:
                leaf_scale[leaf] = leaf_scale.get(leaf, 1.0) * float(s)
        total = sp.csr_matrix((self.N, self.N))
        for name, mat in parts.items():
            total = total + leaf_scale.get(name, 1.0) * mat
        return total.tocsr()

    def stiffness(self, scale: Mapping[str, float] | None = None) -> sp.csr_matrix:
        """Global stiffness ``K_g = Σ_r s_r K_r`` (regions or groups not in ``scale`` keep 1)."""
        return self._sum(self.stiffness_parts, scale)

    def mass(self, scale: Mapping[str, float] | None = None) -> sp.csr_matrix:
        """Global mass ``M_g = Σ_r s_r M_r``."""
        return self._sum(self.mass_parts, scale)

    def damping(self, scale: Mapping[str, float] | None = None) -> sp.csr_matrix:
        """Global viscous damping of the damper elements ``C_g = Σ_r s_r C_r``."""
        return self._sum(self.damping_parts, scale)

    def reduce(self, matrix: sp.spmatrix) -> sp.csr_matrix:
        """``Tᵀ A T`` for a global matrix ``A``."""
        T = self.transform
        return (T.T @ matrix @ T).tocsr()

    def with_structure(self, structure: Structure) -> "Assembly":
        """Re-assemble for a changed structure, reusing what did not change.

        Only the constraint transformation is rebuilt when the nodes, beams, lumped elements are the
        same (e.g. another number of locked spires); new lumped elements are added as new parts.
        """
        s0 = self.structure
        if not (np.array_equal(structure.node_ids, s0.node_ids) and np.array_equal(structure.coords, s0.coords)
                and structure.beams == s0.beams):
            return assemble(structure)
        old = (s0.masses, s0.springs, s0.dampers)
        new = (structure.masses, structure.springs, structure.dampers)
        if any(n[: len(o)] != o for o, n in zip(old, new)):
            return assemble(structure)
        N = self.N
        K, M, C = dict(self.stiffness_parts), dict(self.mass_parts), dict(self.damping_parts)
        M = _add(M, _mass_parts(structure.masses[len(s0.masses):], structure, N))
        K = _add(K, _two_dof_parts(structure.springs[len(s0.springs):], structure, N))
        C = _add(C, _two_dof_parts(structure.dampers[len(s0.dampers):], structure, N))
        if structure.rigid_links == s0.rigid_links and structure.fixed == s0.fixed:
            T, active = self.transform, self.active
        else:
            T, active = constraint_transform(structure)
        return Assembly(structure, _frozen_parts(K), _frozen_parts(M), _frozen_parts(C), T, active)

    def with_elements(self, **elements) -> "Assembly":
        """Shortcut for ``with_structure(structure.with_elements(...))``."""
        return self.with_structure(self.structure.with_elements(**elements))


def _mass_parts(masses: Sequence[LumpedMass], structure: Structure, N: int) -> dict[str, sp.csr_matrix]:
    if not masses:
        return {}
    blocks = np.stack([lumped_mass_matrix(m.mass, m.inertia) for m in masses])
    rows = np.stack([6 * structure.index[m.node] + np.arange(6) for m in masses])
    return _scatter(blocks, rows, [m.region for m in masses], N)


def assemble(structure: Structure) -> Assembly:
    """Global sparse matrices by region and the constraint transformation of a structure."""
    N = 6 * len(structure.node_ids)
    index = structure.index
    K: dict[str, sp.csr_matrix] = {}
    M: dict[str, sp.csr_matrix] = {}
    if structure.beams:
        beams = structure.beams
        i1 = np.array([index[b.nodes[0]] for b in beams])
        i2 = np.array([index[b.nodes[1]] for b in beams])
        p = structure.coords
        props = {
            "E": [b.material.E for b in beams],
            "G": [b.material.G for b in beams],
            "rho": [b.material.rho for b in beams],
            "A": [b.section.A for b in beams],
            "Iy": [b.section.Iy for b in beams],
            "Iz": [b.section.Iz for b in beams],
            "J": [b.section.J for b in beams],
            "ky": [b.section.ky for b in beams],
            "kz": [b.section.kz for b in beams],
        }
        try:
            Kb, Mb = beam_matrices(p[i1], p[i2], np.array([b.orientation for b in beams]), **{k: np.array(v) for k, v in props.items()})
        except InputError as err:
            if err.record is not None:
                beam = beams[int(err.record)]
                raise InputError(f"beam {beam.name!r} ({beam.nodes[0]}–{beam.nodes[1]}): {err.message}", record=beam.name or err.record, field=err.field) from err
            raise
        rows = np.hstack([6 * i1[:, None] + np.arange(6), 6 * i2[:, None] + np.arange(6)])
        labels = [b.region for b in beams]
        K = _scatter(Kb, rows, labels, N)
        M = _scatter(Mb, rows, labels, N)
    M = _add(M, _mass_parts(structure.masses, structure, N))
    K = _add(K, _two_dof_parts(structure.springs, structure, N))
    C = _two_dof_parts(structure.dampers, structure, N)
    T, active = constraint_transform(structure)
    return Assembly(structure, _frozen_parts(K), _frozen_parts(M), _frozen_parts(C), T, active)
