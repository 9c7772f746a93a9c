"""Batched forward kinematics and Jacobians in plain numpy, structure-of-arrays.

The state of N configurations is kept with N as the last, contiguous axis:
R (L, 3, 3, N), p (L, 3, N), sin q and cos q (dof, N); sin and cos come from one
transcendental call for all joints (sincos below). The only Python loops are over
links (tree order) and over the few structurally non-zero entries of each link's
constant matrices, never over the N configurations. For link j with parent i
(see layout.py):

    R_j[:, k] = Σ_m R_i[:, m] · (C0[m,k] + sin q_j C1[m,k] − cos q_j C2[m,k])
    p_j       = p_i + Σ_m R_i[:, m] · (b_j[m] + slide_j[m] q_j)

The sums run only over the (m, k) where C0, C1 or C2 is non-zero, which the
layout knows in advance: for a joint about a coordinate axis that is 5 of the
27 products of a 3×3 matrix product. Skipping an exact zero term changes no
result (x·0 = 0 for finite x); the order of the remaining additions differs
from the recursive reference only by rounding (tests: ≤ 1e-12).

Results are returned as (N, ...) views of those arrays: p (N, L, 3),
R (N, L, 3, 3), J (N, 6, dof) with zero columns off the frame's route.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .layout import PRISMATIC, REVOLUTE, Layout

ONE, SIN, COS, MIXED = range(4)  # what multiplies R_i[:, m] in a term


def _terms(c0: float, c1: float, c2: float) -> tuple[int, float]:
    """A product term c0 + c1 s − c2 c as (basis, coefficient) when it is one basis times a number."""
    nonzero = [(basis, coef) for basis, coef in ((ONE, c0), (SIN, c1), (COS, -c2)) if coef != 0.0]
    return nonzero[0] if len(nonzero) == 1 else (MIXED, 1.0)


@lru_cache(maxsize=64)
def plan(layout: Layout) -> tuple:
    """Per link j ≥ 1: (parent, column, joint type, terms of each column k of R_j as
    [(m, basis, coef, (c0, c1, c2)), ...], non-zero (m, b_j[m]), non-zero (m, slide_j[m])).

    Built once per layout (the layout is immutable and hashed by identity).
    """
    links = [None]
    for j in range(1, layout.n_links):
        columns = []
        for k in range(3):
            terms = []
            for m in range(3):
                c = (layout.C0[j, m, k], layout.C1[j, m, k], layout.C2[j, m, k])
                if any(v != 0.0 for v in c):
                    terms.append((m, *_terms(*c), c))
            columns.append((k, terms))
        offset = [(m, layout.b[j, m]) for m in range(3) if layout.b[j, m] != 0.0]
        slide = [(m, layout.slide[j, m]) for m in range(3) if layout.slide[j, m] != 0.0]
        links.append((int(layout.parent[j]), int(layout.column[j]), int(layout.joint[j]),
                      columns, offset, slide))
    return tuple(links)


def _add_product(out: np.ndarray, first: bool, factor: np.ndarray, coef: float, basis: np.ndarray | None) -> None:
    """out (+)= coef · factor ⊙ basis, without a multiplication where coef = ±1 or basis = 1."""
    product = factor if basis is None else factor * basis
    if coef not in (1.0, -1.0):
        product = coef * product
    if first:
        np.copyto(out, product if coef != -1.0 else -product)
    elif coef == -1.0:
        out -= product
    else:
        out += product


def sincos(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sin q and cos q from one call (np.tan), by the half-angle formulas

        t = tan(q/2),   sin q = 2t / (1 + t²),   cos q = (1 − t²) / (1 + t²)

    About twice as fast as np.sin and np.cos (glibc's scalar sin and cos are
    the largest single cost of the batched FK); within 3e-16 of them, also near
    q = ±π where t is large (t² never overflows: |t| ≤ 2e16 for a float q).
    """
    t = np.tan(0.5 * q)
    t2 = t * t
    d = 1.0 / (1.0 + t2)
    return 2.0 * t * d, (1.0 - t2) * d


def soa_buffers(layout: Layout, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Empty p (L, 3, n) and R (L, 3, 3, n) with the root's pose set."""
    p = np.empty((layout.n_links, 3, n))
    R = np.empty((layout.n_links, 3, 3, n))
    p[0] = 0.0
    R[0] = np.eye(3)[:, :, None]
    return p, R


def _reuse(out, shape: tuple, order: tuple) -> np.ndarray | None:
    """The structure-of-arrays base of an array returned earlier (a transposed view), if it fits."""
    if out is None:
        return None
    base = np.asarray(out).transpose(order)
    if base.shape != shape or not base.flags.c_contiguous or base.dtype != np.float64:
        raise ValueError(f"out: expected an array returned by an earlier call with the same N, got {np.shape(out)}")
    return base


def propagate(layout: Layout, Q: np.ndarray, links=None, out=None) -> tuple[np.ndarray, np.ndarray]:
    """p (L, 3, N) and R (L, 3, 3, N) of the given links (default: all) by the chain rule.

    `links` must be closed under parents (e.g. Layout.chain); other entries are left
    unset. Q is (N, dof), already checked. out: (p, R) from soa_buffers, reused.
    """
    links = range(1, layout.n_links) if links is None else links
    p, R = soa_buffers(layout, Q.shape[0]) if out is None else out
    QT = np.ascontiguousarray(Q.T)
    S, C = np.empty_like(QT), np.empty_like(QT)
    used = np.unique([layout.column[j] for j in links if layout.joint[j] == REVOLUTE])
    if len(used):
        S[used], C[used] = sincos(QT[used])
    steps = plan(layout)
    for j in links:
        parent, col, kind, columns, offset, slide = steps[j]
        Ri, Rj = R[parent], R[j]
        basis = {ONE: None}
        if kind == REVOLUTE:
            basis.update({SIN: S[col], COS: C[col]})
        for k, terms in columns:
            for n_term, (m, kind_of_term, coef, (c0, c1, c2)) in enumerate(terms):
                if kind_of_term == MIXED:
                    factor = c0 + c1 * S[col] - c2 * C[col]
                    _add_product(Rj[:, k], n_term == 0, Ri[:, m], 1.0, factor)
                else:
                    _add_product(Rj[:, k], n_term == 0, Ri[:, m], coef, basis[kind_of_term])
            if not terms:
                Rj[:, k] = 0.0
        np.copyto(p[j], p[parent])
        for m, value in offset:
            p[j] += value * Ri[:, m]
        if kind == PRISMATIC:
            for m, value in slide:
                p[j] += Ri[:, m] * (value * QT[col])
    return p, R


def fk_batch(layout: Layout, Q, out=None) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, L, 3) and rotations (N, L, 3, 3) of every link for each row of Q.

    out: the (p, R) of an earlier call with the same N, overwritten (no allocation).
    """
    Q = layout.check_batch(Q)
    n, L = Q.shape[0], layout.n_links
    if out is not None:
        out = (_reuse(out[0], (L, 3, n), (1, 2, 0)), _reuse(out[1], (L, 3, 3, n), (1, 2, 3, 0)))
    p, R = propagate(layout, Q, out=out)
    return p.transpose(2, 0, 1), R.transpose(3, 0, 1, 2)


def world_axes(layout: Layout, R: np.ndarray, j: int) -> np.ndarray:
    """a_j^w = R_j a_j as (3, N) from the structure-of-arrays R."""
    a = layout.axis[j]
    return sum(R[j][:, m] * a[m] for m in range(3) if a[m] != 0.0)


def jacobian_batch(layout: Layout, Q, link: str, out=None, work=None) -> np.ndarray:
    """Geometric Jacobians (N, 6, dof) of link; columns of joints off its route are zero.

    Column of joint j (world axis a = R_j a_j, about the link origin p):
        revolute:  [a × (p − p_j); a]        prismatic: [a; 0]

    out: the J of an earlier call with the same N, overwritten; work: soa_buffers
    (layout, N) for the link poses. Both avoid allocating (and page-faulting) memory.
    """
    Q = layout.check_batch(Q)
    target = layout.link_index(link)
    p, R = propagate(layout, Q, layout.chain(link), out=work)
    if out is None:
        J = np.zeros((6, layout.dof, Q.shape[0]))
    else:
        J = _reuse(out, (6, layout.dof, Q.shape[0]), (1, 2, 0))
        J[:] = 0.0
    for j in layout.route(link):
        col = layout.column[j]
        a = world_axes(layout, R, j)
        if layout.joint[j] == PRISMATIC:
            J[:3, col] = a
            continue
        d = p[target] - p[j]
        J[0, col] = a[1] * d[2] - a[2] * d[1]
        J[1, col] = a[2] * d[0] - a[0] * d[2]
        J[2, col] = a[0] * d[1] - a[1] * d[0]
        J[3:, col] = a
    return J.transpose(2, 0, 1)


def poses(p: np.ndarray, R: np.ndarray, links) -> np.ndarray:
    """4×4 poses (N, len(links), 4, 4) from fk_batch's p and R."""
    links = np.asarray(links, dtype=np.int64)
    T = np.zeros((p.shape[0], len(links), 4, 4))
    T[..., :3, :3] = R[:, links]
    T[..., :3, 3] = p[:, links]
    T[..., 3, 3] = 1.0
    return T
