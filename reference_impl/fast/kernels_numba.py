"""Compiled kernels (numba, optional): FK, Jacobians, closed-form and LM leg IK.

Import through reference_impl.fast.numba_kernels(), which turns a missing numba
into FastPathUnavailable("not installed: numba"). The kernels compute the same
formulas as fk_numpy.py (see layout.py), analytic_batch.py and lm_batch.py, one
configuration (or target) at a time in a compiled loop, with these choices (the
benchmark's fast-path targets measure what they buy; the figures are in results/):

* sin and cos of a block of 256 configurations first, by a branch-free polynomial
  loop that the compiler vectorises (sincos below): a call of libm's scalar sin or
  cos per joint costs as much as the rest of that joint's arithmetic.
* a revolute joint about a coordinate axis with R̄ = I (Layout.aligned) is
  R_j = R_i · exp(ê_k q): column k of R_i is kept and the other two mix,
      R_j[:, u] = c R_i[:, u] + s R_i[:, v],   R_j[:, v] = c R_i[:, v] − s R_i[:, u]
  ((k, u, v) cyclic, s = ±sin q with the axis sign): the product
  R_i (C0 + s C1 − c C2) without its structural zeros. Other joints use that
  product in full.
* the batched kernels ask the cache for each output row PREFETCH_AHEAD configurations
  before they write it (prefetch for write, no effect on any value): the output is
  far larger than the cache and is cold whenever anything else ran in between
  (Pinocchio's loop, in the paired timing), and without the prefetch each write miss
  stalls the arithmetic until its line arrives; a few rows ahead are enough to hide
  that latency (the distance is not critical).
* float64 throughout, fastmath off (no reassociation, no contraction into FMA),
  so results stay within rounding of the recursive reference (tests: ≤ 1e-12).
* the closed form and the rotation log are not rewritten: analytic_batch.leg_branch
  and lm_batch.rotation_log are compiled as they are (numpy runs them on arrays).

Compiled on first call and cached on disk (cache=True: numba keeps the machine
code in __pycache__ beside this file, or in its user-wide cache folder where the
package is read-only), so a process after the first loads instead of compiling;
the benchmark reports the first call's time (a compile or a cache load) on its own
row (compile_all) and never inside a timing. Nothing
here uses threads (no parallel=True): every kernel runs on one core.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic, overload, register_jitable

from .. import ik_limits
from . import analytic_batch, lm_batch
from .layout import PRISMATIC, REVOLUTE, Layout

JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")
INLINE = dict(JIT, inline="always")  # helpers: inlined into the kernels (a call per link costs more than the link)

# -- sin and cos ---------------------------------------------------------------------------
# Cody-Waite reduction by π/2 and the minimax kernels of fdlibm / musl (__sin, __cos,
# public domain), written without branches so the loop vectorises. Within 1.2e-16 of
# libm for |x| ≤ SINCOS_LIMIT; larger or non-finite inputs take math.sin/math.cos.
SINCOS_LIMIT = 1.0e5
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_HI = 1.57079632673412561417e+00  # first 33 bits of π/2: n·_PIO2_HI is exact
_PIO2_LO = 6.07710050650619224932e-11  # π/2 − _PIO2_HI
_ROUND = 6755399441055744.0  # 1.5·2⁵²: (x + _ROUND) − _ROUND rounds x to an integer
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(**INLINE)
def _sincos_reduced(x):
    """(sin x, cos x) for |x| ≤ SINCOS_LIMIT: x = nπ/2 + (y0 + y1), kernels on |y| ≤ π/4."""
    fn = (x * _INV_PIO2 + _ROUND) - _ROUND
    r = x - fn * _PIO2_HI
    w = fn * _PIO2_LO
    y0 = r - w
    y1 = (r - y0) - w
    z = y0 * y0
    zz = z * z
    v = z * y0
    rs = _S2 + z * (_S3 + z * _S4) + z * zz * (_S5 + z * _S6)
    s = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * _S1)
    rc = z * (_C1 + z * (_C2 + z * _C3)) + zz * zz * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    one_hz = 1.0 - hz
    c = one_hz + (((1.0 - one_hz) - hz) + (z * rc - y0 * y1))
    n = np.int64(fn)
    odd = (n & 1) == 1
    sin_x = c if odd else s
    cos_x = s if odd else c
    sin_x = -sin_x if (n & 2) else sin_x
    cos_x = -cos_x if ((n + 1) & 2) else cos_x
    return sin_x, cos_x


@njit(**JIT)
def sincos_into(x, s, c):
    """s[i], c[i] = sin x[i], cos x[i] for flat contiguous arrays (vectorised when all |x| ≤ limit)."""
    small = True
    for i in range(x.size):
        if not abs(x[i]) <= SINCOS_LIMIT:
            small = False
    if small:
        for i in range(x.size):
            s[i], c[i] = _sincos_reduced(x[i])
    else:
        for i in range(x.size):
            s[i], c[i] = math.sin(x[i]), math.cos(x[i])


@njit(**INLINE)
def sincos(x):
    """Scalar (sin x, cos x), the same numbers as sincos_into."""
    if abs(x) <= SINCOS_LIMIT:
        return _sincos_reduced(x)
    return math.sin(x), math.cos(x)


# -- prefetching the output rows -------------------------------------------------------------
PREFETCH_AHEAD = 4  # configurations between an output row's prefetch and its writes
_FLOATS_PER_LINE = 8  # float64 in a 64-byte cache line


@intrinsic
def _prefetch_for_write(typingctx, array, offset):
    """Hint the cache to fetch, for writing, the line holding array.flat[offset] of a
    C-contiguous array (llvm.prefetch with rw = 1, high locality): never faults, never
    changes a value."""
    if not (isinstance(array, types.Array) and array.layout == "C" and isinstance(offset, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        byte_pointer, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        prefetch = builder.module.declare_intrinsic(
            "llvm.prefetch", fnty=ir.FunctionType(ir.VoidType(), [byte_pointer, i32, i32, i32]))
        address = builder.bitcast(builder.gep(data, [args[1]]), byte_pointer)
        builder.call(prefetch, [address, ir.Constant(i32, 1), ir.Constant(i32, 3), ir.Constant(i32, 1)])

    return types.void(array, offset), codegen


@njit(**INLINE)
def prefetch_row(out, n):
    """Prefetch for write every line of out[n + PREFETCH_AHEAD] (first axis: configurations)."""
    m = n + PREFETCH_AHEAD
    if m < out.shape[0]:
        per_row = out.size // out.shape[0]
        for offset in range(m * per_row, (m + 1) * per_row, _FLOATS_PER_LINE):
            _prefetch_for_write(out, offset)


# -- the chain rule for one configuration ------------------------------------------------------
# A pose is kept as the top three rows of its 4×4 matrix, T = [R | p] (3×4). Row r of a
# child depends only on row r of its parent,
#
#     T_j[r] = T_i[r] · [[C0 + s C1 − c C2, b_j + slide_j q], [0, 1]],
#
# so the three rows are independent chains the processor overlaps.
# Helpers take whole batch arrays and row indices (row: of SC, m: of T, n: of J),
# never per-row views: a view or array argument per link costs reference counting (the
# parent array's count raised and lowered per link) that outweighs the link's arithmetic.
@njit(**INLINE)
def _local(C0, C1, C2, j, row, s, c):
    """Row `row` of C0 + s C1 − c C2 for link j, as three numbers."""
    return (C0[j, row, 0] + s * C1[j, row, 0] - c * C2[j, row, 0],
            C0[j, row, 1] + s * C1[j, row, 1] - c * C2[j, row, 1],
            C0[j, row, 2] + s * C1[j, row, 2] - c * C2[j, row, 2])


@njit(**INLINE)
def _row_step(t0, t1, t2, t3, b0, b1, b2, k, c, s, M0, M1, M2):
    """Row r of T_j from row r of T_i = (t0, t1, t2 | t3):

        p = t3 + t·b,   rotation = t · exp(ê_k q) (k ≥ 0, s = ±sin q, c = cos q) or t · M (k = −1)
    """
    p = t3 + t0 * b0 + t1 * b1 + t2 * b2
    if k == 0:
        return t0, c * t1 + s * t2, c * t2 - s * t1, p
    if k == 1:
        return c * t0 - s * t2, t1, c * t2 + s * t0, p
    if k == 2:
        return c * t0 + s * t1, c * t1 - s * t0, t2, p
    return (t0 * M0[0] + t1 * M1[0] + t2 * M2[0], t0 * M0[1] + t1 * M1[1] + t2 * M2[1],
            t0 * M0[2] + t1 * M1[2] + t2 * M2[2], p)


@njit(**INLINE)
def chain_poses(row, SC, m, T, links, parent, column, joint, aligned, sign, b, C0, C1, C2, slide):
    """Poses T[m, j] = [R_j | p_j] of the links (parents first) at the configuration q with
    SC[0, row] = sin q, SC[1, row] = cos q, SC[2, row] = q.

    The parent's pose is kept in registers while the links form a chain (its parent is
    the link just computed) and read back from T only at a branch.
    """
    for r in range(3):
        for col in range(4):
            T[m, 0, r, col] = 1.0 if r == col else 0.0
    previous = -1
    x0 = x1 = x2 = x3 = y0 = y1 = y2 = y3 = z0 = z1 = z2 = z3 = 0.0  # rows 0, 1, 2 of T_i
    for j in links:
        i, q_col = parent[j], column[j]
        if i != previous:
            x0, x1, x2, x3 = T[m, i, 0, 0], T[m, i, 0, 1], T[m, i, 0, 2], T[m, i, 0, 3]
            y0, y1, y2, y3 = T[m, i, 1, 0], T[m, i, 1, 1], T[m, i, 1, 2], T[m, i, 1, 3]
            z0, z1, z2, z3 = T[m, i, 2, 0], T[m, i, 2, 1], T[m, i, 2, 2], T[m, i, 2, 3]
        s, c, q = 0.0, 0.0, 0.0
        if q_col >= 0:
            s, c, q = SC[0, row, q_col], SC[1, row, q_col], SC[2, row, q_col]
        b0, b1, b2 = b[j, 0], b[j, 1], b[j, 2]
        if joint[j] == PRISMATIC:
            b0, b1, b2 = b0 + slide[j, 0] * q, b1 + slide[j, 1] * q, b2 + slide[j, 2] * q
        k = aligned[j]
        if k >= 0:  # about a coordinate axis with R̄ = I: column k stays, the other two mix
            s = sign[j] * s
            M0 = M1 = M2 = (0.0, 0.0, 0.0)
        elif joint[j] == REVOLUTE:  # the product with the local rotation M = C0 + s C1 − c C2
            M0, M1, M2 = _local(C0, C1, C2, j, 0, s, c), _local(C0, C1, C2, j, 1, s, c), _local(C0, C1, C2, j, 2, s, c)
        else:  # fixed or prismatic: M = C0 = R̄
            M0 = (C0[j, 0, 0], C0[j, 0, 1], C0[j, 0, 2])
            M1 = (C0[j, 1, 0], C0[j, 1, 1], C0[j, 1, 2])
            M2 = (C0[j, 2, 0], C0[j, 2, 1], C0[j, 2, 2])
        x0, x1, x2, x3 = _row_step(x0, x1, x2, x3, b0, b1, b2, k, c, s, M0, M1, M2)
        y0, y1, y2, y3 = _row_step(y0, y1, y2, y3, b0, b1, b2, k, c, s, M0, M1, M2)
        z0, z1, z2, z3 = _row_step(z0, z1, z2, z3, b0, b1, b2, k, c, s, M0, M1, M2)
        T[m, j, 0, 0], T[m, j, 0, 1], T[m, j, 0, 2], T[m, j, 0, 3] = x0, x1, x2, x3
        T[m, j, 1, 0], T[m, j, 1, 1], T[m, j, 1, 2], T[m, j, 1, 3] = y0, y1, y2, y3
        T[m, j, 2, 0], T[m, j, 2, 1], T[m, j, 2, 2], T[m, j, 2, 3] = z0, z1, z2, z3
        previous = j


@njit(**INLINE)
def jacobian_columns(n, J, m, T, target, route, column, joint, axis):
    """J[n, :, column[j]] = [a × (p − p_j); a] (revolute) or [a; 0] (prismatic), a = R_j a_j."""
    for j in route:
        col = column[j]
        a0 = T[m, j, 0, 0] * axis[j, 0] + T[m, j, 0, 1] * axis[j, 1] + T[m, j, 0, 2] * axis[j, 2]
        a1 = T[m, j, 1, 0] * axis[j, 0] + T[m, j, 1, 1] * axis[j, 1] + T[m, j, 1, 2] * axis[j, 2]
        a2 = T[m, j, 2, 0] * axis[j, 0] + T[m, j, 2, 1] * axis[j, 1] + T[m, j, 2, 2] * axis[j, 2]
        if joint[j] == PRISMATIC:
            J[n, 0, col], J[n, 1, col], J[n, 2, col] = a0, a1, a2
            J[n, 3, col], J[n, 4, col], J[n, 5, col] = 0.0, 0.0, 0.0
            continue
        d0 = T[m, target, 0, 3] - T[m, j, 0, 3]
        d1 = T[m, target, 1, 3] - T[m, j, 1, 3]
        d2 = T[m, target, 2, 3] - T[m, j, 2, 3]
        J[n, 0, col] = a1 * d2 - a2 * d1
        J[n, 1, col] = a2 * d0 - a0 * d2
        J[n, 2, col] = a0 * d1 - a1 * d0
        J[n, 3, col], J[n, 4, col], J[n, 5, col] = a0, a1, a2


# -- batched kernels ---------------------------------------------------------------------------
BLOCK = 256  # configurations per block: their sin and cos stay in cache (no N-sized scratch)


@njit(**INLINE)
def _block_sincos(Q, n0, n1, SC):
    """SC[:, :n1 − n0] = sin, cos and value of Q[n0:n1] (sin and cos by one vectorised loop)."""
    SC[2, : n1 - n0] = Q[n0:n1]
    sincos_into(SC[2, : n1 - n0].ravel(), SC[0, : n1 - n0].ravel(), SC[1, : n1 - n0].ravel())


@njit(**JIT)
def _fk_batch(Q, T, links, parent, column, joint, aligned, sign, b, C0, C1, C2, slide):
    SC = np.empty((3, BLOCK, Q.shape[1]))
    for n0 in range(0, Q.shape[0], BLOCK):
        n1 = min(Q.shape[0], n0 + BLOCK)
        _block_sincos(Q, n0, n1, SC)
        for n in range(n0, n1):
            prefetch_row(T, n)
            chain_poses(n - n0, SC, n, T, links, parent, column, joint, aligned, sign, b, C0, C1, C2, slide)


@njit(**JIT)
def _fk_batch_select(Q, T, chain, keep, parent, column, joint, aligned, sign, b, C0, C1, C2, slide):
    """T[n, f] = pose of link keep[f] (every link of chain computed, only those stored)."""
    SC = np.empty((3, BLOCK, Q.shape[1]))
    S = np.empty((1, parent.shape[0], 3, 4))  # the poses of one configuration at a time
    for n0 in range(0, Q.shape[0], BLOCK):
        n1 = min(Q.shape[0], n0 + BLOCK)
        _block_sincos(Q, n0, n1, SC)
        for n in range(n0, n1):
            prefetch_row(T, n)
            chain_poses(n - n0, SC, 0, S, chain, parent, column, joint, aligned, sign, b, C0, C1, C2, slide)
            for f in range(keep.shape[0]):
                for r in range(3):
                    for c in range(4):
                        T[n, f, r, c] = S[0, keep[f], r, c]


@njit(**JIT)
def _jacobian_batch(Q, J, chain, route, target, parent, column, joint, aligned, sign, b, C0, C1, C2, slide, axis):
    SC = np.empty((3, BLOCK, Q.shape[1]))
    T = np.empty((1, parent.shape[0], 3, 4))  # the poses of one configuration at a time
    for n0 in range(0, Q.shape[0], BLOCK):
        n1 = min(Q.shape[0], n0 + BLOCK)
        _block_sincos(Q, n0, n1, SC)
        for n in range(n0, n1):
            prefetch_row(J, n)
            chain_poses(n - n0, SC, 0, T, chain, parent, column, joint, aligned, sign, b, C0, C1, C2, slide)
            jacobian_columns(n, J, 0, T, target, route, column, joint, axis)


def model(layout: Layout) -> tuple:
    """The layout's arrays in the order the kernels take them."""
    return (layout.parent, layout.column, layout.joint, layout.aligned, layout.sign,
            layout.b, layout.C0, layout.C1, layout.C2, layout.slide)


def _checked_out(out, shape: tuple) -> np.ndarray:
    if out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out: expected a C-contiguous float64 array of shape {shape}, got {out.shape}")
    return out


def _poses_of(out, shape: tuple) -> np.ndarray:
    """The (N, L, 3, 4) pose array behind the (p, R) an earlier fk_batch returned."""
    p, R = out
    base = getattr(R, "base", None)
    if base is None or getattr(p, "base", None) is not base:
        raise ValueError("out: pass the (p, R) returned by an earlier fk_batch call")
    return _checked_out(base, shape)


def fk_batch(layout: Layout, Q, out=None, links=None) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, L, 3) and rotations (N, L, 3, 3) of every link for each row of Q.

    Both are views of one (N, L, 3, 4) array of poses [R | p]. out: the (p, R) of an
    earlier call with the same N (and links), overwritten (no allocation). links: names
    of the links to return (N, len(links), ...): the same computation, but only those
    poses are written out (far less memory traffic when few are needed).
    """
    Q = layout.check_batch(Q)
    keep = None if links is None else np.array([layout.link_index(name) for name in links], dtype=np.int64)
    shape = (Q.shape[0], layout.n_links if keep is None else len(keep), 3, 4)
    T = np.empty(shape) if out is None else _poses_of(out, shape)
    if keep is None:
        _fk_batch(Q, T, np.arange(1, layout.n_links), *model(layout))
    else:
        chain = np.unique(np.concatenate([layout.chain(name) for name in links] + [np.zeros(0, np.int64)]))
        _fk_batch_select(Q, T, chain, keep, *model(layout))
    return T[..., 3], T[..., :3]


def jacobian_batch(layout: Layout, Q, link: str, out=None) -> np.ndarray:
    """Geometric Jacobians (N, 6, dof) of link, zero columns off its route (as fk_numpy).

    out: the J of an earlier call for the same link and N, overwritten (its
    off-route columns are still zero: the kernel writes only the route's).
    """
    Q = layout.check_batch(Q)
    target = layout.link_index(link)
    shape = (Q.shape[0], 6, layout.dof)
    J = np.zeros(shape) if out is None else _checked_out(out, shape)
    _jacobian_batch(Q, J, layout.chain(link), layout.route(link), target, *model(layout), layout.axis)
    return J


# -- single configuration, from Python ------------------------------------------------------------
class SingleCall:
    """FK and one frame's Jacobian for one configuration, with the least call overhead.

    The kernels are compiled for this layout and frame with the layout's arrays as
    compile-time constants, so that a call passes just two arrays (a work buffer and
    q): the numba dispatcher's cost grows with every argument. Results land in
    buffers owned by this object and are overwritten by the next call (like
    Pinocchio's Data); copy them to keep them.

        one = SingleCall(layout, "l_leg_end")
        one.fk_into(q); one.p, one.R          # (L, 3), (L, 3, 3): every link
        one.jacobian_into(q); one.J           # (6, dof), zero columns off the route
        p, R = one.fk(q); J = one.jacobian(q)  # the same, returning the buffers

    fk_into / jacobian_into are functools.partial objects around the kernels (the
    cheapest call from Python); q must be a float64 vector of length dof (not checked).
    """

    def __init__(self, layout: Layout, link: str):
        L, dof = layout.n_links, layout.dof
        self.layout, self.link = layout, link
        self.fk_work = np.zeros(12 * L + 3 * dof)  # [T (L, 3, 4) | sin q | cos q | q]
        T = self.fk_work[: 12 * L].reshape(L, 3, 4)
        self.p, self.R = T[..., 3], T[..., :3]
        self.jacobian_work = np.zeros(6 * dof + 12 * L + 3 * dof)  # [J (6, dof) | T | sin | cos | q]
        self.J = self.jacobian_work[: 6 * dof].reshape(6, dof)
        fk_kernel, jacobian_kernel = _single_kernels(layout, link)
        self.fk_into = functools.partial(fk_kernel, self.fk_work)
        self.jacobian_into = functools.partial(jacobian_kernel, self.jacobian_work)

    def fk(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Poses of every link at q: the views (p, R) of this object's buffer."""
        self.fk_into(q)
        return self.p, self.R

    def jacobian(self, q) -> np.ndarray:
        """Jacobian (6, dof) of the link at q: this object's buffer J."""
        self.jacobian_into(q)
        return self.J


def _single_kernels(layout: Layout, link: str):
    """Two kernels specialised to (layout, link); the captured arrays become constants."""
    parent, column, joint, aligned, sign, b, C0, C1, C2, slide = model(layout)
    axis, links, chain, route = layout.axis, np.arange(1, layout.n_links), layout.chain(link), layout.route(link)
    all_columns, route_columns = layout.column[layout.column >= 0], layout.column[route]
    target, L, dof, n_J = layout.link_index(link), layout.n_links, layout.dof, 6 * layout.dof

    @njit(**INLINE)
    def sines(q, SC, columns):
        for col in columns:
            SC[2, 0, col] = q[col]
            SC[0, 0, col], SC[1, 0, col] = sincos(q[col])

    @njit(**JIT)
    def fk_one(work, q):
        T, SC = work[: 12 * L].reshape((1, L, 3, 4)), work[12 * L:].reshape((3, 1, dof))
        sines(q, SC, all_columns)
        chain_poses(0, SC, 0, T, links, parent, column, joint, aligned, sign, b, C0, C1, C2, slide)

    @njit(**JIT)
    def jacobian_one(work, q):
        J, T = work[:n_J].reshape((1, 6, dof)), work[n_J: n_J + 12 * L].reshape((1, L, 3, 4))
        SC = work[n_J + 12 * L:].reshape((3, 1, dof))
        sines(q, SC, route_columns)
        chain_poses(0, SC, 0, T, chain, parent, column, joint, aligned, sign, b, C0, C1, C2, slide)
        jacobian_columns(0, J, 0, T, target, route, column, joint, axis)

    return fk_one, jacobian_one


# -- closed-form leg IK -----------------------------------------------------------------------
# analytic_batch.leg_branch is compiled as it is; only its `select` (np.where on arrays)
# gets a scalar implementation here.
@overload(analytic_batch.select)
def _select_scalar(condition, a, b):
    def impl(condition, a, b):
        return a if condition else b
    return impl


register_jitable(analytic_batch._wrap)
_leg_branch = njit(**INLINE)(analytic_batch.leg_branch)


@njit(**JIT)
def _leg_ik_batch(g, T, q, branch, found, reachable):
    """analytic_batch.leg_ik_batch one target at a time: the same branches in the same
    order, stopping at the first reachable one within the limits."""
    for t in range(T.shape[0]):
        Tt = T[t]
        level_best = -1
        for b in range(8):
            angles, cos_knee = _leg_branch(g, Tt, (b & 4) != 0, (b & 2) != 0, (b & 1) != 0)
            finite = True
            limits = True
            for i in range(6):
                if not math.isfinite(angles[i]):
                    finite = False
                if not (g.lower[i] <= angles[i] <= g.upper[i]):
                    limits = False
            ok = finite and abs(cos_knee) <= 1.0 + analytic_batch.COS_SLACK
            level = 3 if (ok and limits) else (2 if ok else (1 if (limits and finite) else 0))
            if ok:
                reachable[t] = True
            if level > level_best:
                level_best = level
                branch[t] = b
                for i in range(6):
                    q[t, i] = angles[i]
            if level == 3:
                break
        found[t] = level_best


def leg_ik_batch(g: analytic_batch.LegConstants, targets) -> analytic_batch.FastLegIK:
    """analytic_batch.leg_ik_batch, compiled (the same results)."""
    T = np.ascontiguousarray(analytic_batch.as_targets(targets))
    n = len(T)
    q, branch = np.zeros((n, 6)), np.zeros(n, dtype=np.int64)
    found, reachable = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.bool_)
    _leg_ik_batch(g, T, q, branch, found, reachable)
    within = ((q >= np.array(g.lower)) & (q <= np.array(g.upper))).all(axis=1)
    return analytic_batch.FastLegIK(q, found == 3, reachable, within, branch)


# -- Levenberg-Marquardt -----------------------------------------------------------------------
_rotation_log = njit(**INLINE)(lm_batch.rotation_log)
_faded_bias = njit(**INLINE)(ik_limits.faded_bias)


@njit(**INLINE)
def _cholesky_solve(H, g, k):
    """Solve H x = g in place (g ← x) for the symmetric positive definite k × k H (H is overwritten)."""
    for col in range(k):
        d = H[col, col]
        for m in range(col):
            d -= H[col, m] * H[col, m]
        d = math.sqrt(d)
        H[col, col] = d
        for row in range(col + 1, k):
            v = H[row, col]
            for m in range(col):
                v -= H[row, m] * H[col, m]
            H[row, col] = v / d
    for row in range(k):  # L y = g
        v = g[row]
        for m in range(row):
            v -= H[row, m] * g[m]
        g[row] = v / H[row, row]
    for row in range(k - 1, -1, -1):  # Lᵀ x = y
        v = g[row]
        for m in range(row + 1, k):
            v -= H[m, row] * g[m]
        g[row] = v / H[row, row]


@njit(**INLINE)
def _pose_error(T, target, Tt, e, E):
    """e = [p_T − p; R log(Rᵀ R_T)] (ik.calc_vw_err) of link `target` of T[0] against Tt; ‖e‖.
    E: 3×3 scratch for Rᵀ R_T."""
    for r in range(3):
        for c in range(3):
            E[r, c] = T[0, target, 0, r] * Tt[0, c] + T[0, target, 1, r] * Tt[1, c] + T[0, target, 2, r] * Tt[2, c]
    w0, w1, w2 = _rotation_log(E[0, 0], E[0, 1], E[0, 2], E[1, 0], E[1, 1], E[1, 2], E[2, 0], E[2, 1], E[2, 2])
    norm = 0.0
    for r in range(3):
        e[r] = Tt[r, 3] - T[0, target, r, 3]
        e[3 + r] = T[0, target, r, 0] * w0 + T[0, target, r, 1] * w1 + T[0, target, r, 2] * w2
    for r in range(6):
        norm += e[r] * e[r]
    return math.sqrt(norm)


@njit(**INLINE)
def _iterate_error(SC, T, Tt, e, E, chain, route, target, parent, column, joint, aligned, sign, b, C0, C1, C2,
                   slide):
    """Forward kinematics of the iterate q = SC[2, 0] (sin and cos of the route refreshed), then
    e and ‖e‖ of link `target` against Tt (_pose_error)."""
    for j in route:
        SC[0, 0, column[j]], SC[1, 0, column[j]] = sincos(SC[2, 0, column[j]])
    chain_poses(0, SC, 0, T, chain, parent, column, joint, aligned, sign, b, C0, C1, C2, slide)
    return _pose_error(T, target, Tt, e, E)


@njit(**INLINE)
def _normal_equations(J, e, W, We, WJ, H, g, route, column):
    """H = Jᵀ W J and g = Jᵀ W e over the route columns of J[0]; returns E = eᵀ W e.
    We (6) and WJ (6, k): scratch."""
    k = route.shape[0]
    energy = 0.0
    for r in range(6):
        We[r] = 0.0
        for c in range(6):
            We[r] += W[r, c] * e[c]
        energy += e[r] * We[r]
        for m in range(k):
            WJ[r, m] = 0.0
            for c in range(6):
                WJ[r, m] += W[r, c] * J[0, c, column[route[m]]]
    for m in range(k):
        g[m] = 0.0
        for r in range(6):
            g[m] += J[0, r, column[route[m]]] * We[r]
        for l in range(k):
            h = 0.0
            for r in range(6):
                h += J[0, r, column[route[m]]] * WJ[r, l]
            H[m, l] = h
    return energy


@njit(**JIT)
def _lm_batch(targets, Q, converged, iterations, error_norm, W_E, w_bar, tol, max_iter, interior, mu0, mu_min,
              bias_fade, rot0, rot_growth, mu_decay, energy_scale, tau, lower, upper, chain, route, target,
              parent, column, joint, aligned, sign, b, C0, C1, C2, slide, axis):
    """ik.solve_ik's loop for each target in turn (see lm_batch.py); Q holds the starts and
    receives the last iterates. interior False: ik.lm_step (the later arguments unused);
    True: ik_limits.lm_interior_step (an InteriorLimits): the rotation weights × ρ_k, damping
    c·E_k + w̄_k (w̄_k = w̄·min(1, √E_k / ε), ε = bias_fade; ε = 0 keeps w̄), the barrier
    terms while μ_k ≥ μ_min, each joint at most τ of the way to its limit; Q then holds
    starts already moved inside."""
    dof, L, k = Q.shape[1], parent.shape[0], route.shape[0]
    SC = np.zeros((3, 1, dof))  # sin q, cos q, q of the current iterate
    q = SC[2]
    T, J = np.empty((1, L, 3, 4)), np.zeros((1, 6, dof))
    e, We, WJ, W, sw = np.empty(6), np.empty(6), np.empty((6, k)), W_E.copy(), np.ones(6)
    H, g, E, du, dl = np.empty((k, k)), np.empty(k), np.empty((3, 3)), np.empty(k), np.empty(k)
    for t in range(Q.shape[0]):
        Tt = targets[t]
        q[0, :] = Q[t]
        rho, mu = rot0, mu0
        for iteration in range(max_iter + 1):
            norm = _iterate_error(SC, T, Tt, e, E, chain, route, target, parent, column, joint, aligned, sign, b,
                                  C0, C1, C2, slide)
            error_norm[t], iterations[t] = norm, iteration
            if norm < tol:
                converged[t] = True
                break
            if iteration == max_iter:
                break
            # Δq = (Jᵀ W J + (E + w̄) I)⁻¹ Jᵀ W e  (ik.lm_step), or its interior form
            jacobian_columns(0, J, 0, T, target, route, column, joint, axis)
            if interior:
                sr = math.sqrt(rho)  # W_k = S W_E S (ik_limits.interior_weights)
                for r in range(3, 6):
                    sw[r] = sr
                for r in range(6):
                    for c in range(6):
                        W[r, c] = W_E[r, c] * (sw[r] * sw[c])
            energy = _normal_equations(J, e, W, We, WJ, H, g, route, column)
            bias = _faded_bias(w_bar, energy, bias_fade)
            for m in range(k):
                if not interior:
                    H[m, m] += energy + w_bar
                    continue
                H[m, m] += energy_scale * energy + bias
                du[m] = upper[m] - q[0, column[route[m]]]
                dl[m] = q[0, column[route[m]]] - lower[m]
                if mu >= mu_min:
                    H[m, m] += mu * (1.0 / (du[m] * du[m]) + 1.0 / (dl[m] * dl[m]))
                    g[m] -= mu * (1.0 / du[m] - 1.0 / dl[m])
            _cholesky_solve(H, g, k)
            finite = True
            for m in range(k):
                d = g[m]
                if interior:
                    room = tau * (du[m] if d > 0.0 else dl[m])
                    d = math.copysign(room, d) if abs(d) > room else d
                v = q[0, column[route[m]]] + d
                if not math.isfinite(v):
                    finite = False
                g[m] = v
            if not finite:
                break
            for m in range(k):
                q[0, column[route[m]]] = g[m]
            rho, mu = min(1.0, rot_growth * rho), mu_decay * mu
        Q[t] = q[0]


def lm_batch_solve(layout: Layout, link: str, targets, q0, *, W_E=None, w_bar=None, tol: float = 1e-10,
                   max_iter: int = 100, limits=None) -> lm_batch.LMBatchResult:
    """lm_batch.lm_batch, compiled: one target at a time, the same iterates and results
    (limits None, an ik_limits.InteriorLimits or FallbackLimits, as lm_batch.lm_batch)."""
    T = np.ascontiguousarray(analytic_batch.as_targets(targets))
    if isinstance(lm_batch.check_limits(limits), ik_limits.FallbackLimits):
        return lm_batch.with_fallback(lm_batch_solve, layout, link, T, q0, limits, W_E=W_E, w_bar=w_bar, tol=tol,
                                      max_iter=max_iter)
    n = len(T)
    Q = lm_batch.start_batch(layout, q0, n)
    plan = lm_batch.lm_plan(layout, link)
    W, w = lm_batch.weights(plan, W_E, w_bar)
    converged, iterations = np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.int64)
    error_norm = np.full(n, np.nan)
    interior = limits is not None
    constants = (0.0,) * 8  # μ_0, μ_min, ε, ρ_0, γ, β, c, τ: unused by limits=None
    if interior:
        constants = (*lm_batch.interior_constants(layout, link, limits), limits.rot0, limits.rot_growth,
                     limits.mu_decay, limits.energy, limits.boundary)
        Q = lm_batch.start_inside(plan, Q)
    _lm_batch(T, Q, converged, iterations, error_norm, W, w, float(tol), int(max_iter), interior, *constants,
              plan.lower, plan.upper, plan.chain, plan.route, plan.target, *model(layout), layout.axis)
    return lm_batch.finish(layout, plan, Q, converged, iterations, error_norm)


# -- compile time ------------------------------------------------------------------------------
def compile_all(layout: Layout, link: str) -> dict[str, float]:
    """Compile the kernels of this module for (layout, link); seconds per kernel (first calls).

    The SingleCall built on the way is returned under "single", ready to use.
    """
    Q = np.zeros((2, layout.dof))
    times: dict = {}
    t0 = time.perf_counter()
    fk_batch(layout, Q)
    times["fk_batch"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    fk_batch(layout, Q, links=[link])
    times["fk_batch_select"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    jacobian_batch(layout, Q, link)
    times["jacobian_batch"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    one = SingleCall(layout, link)
    one.fk_into(Q[0])
    times["single_fk"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    one.jacobian_into(Q[0])
    times["single_jacobian"] = time.perf_counter() - t0
    times["single"] = one
    return times
