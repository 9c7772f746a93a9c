"""Fast paths of the reference implementation: the same kinematics, laid out for speed.

The lecture's recursive code (reference_impl.robot, ik, analytic) stays the one a
student reads; this package is separate and small, and every function in it is
tested for equality with that code (tests/reference_impl/fast/test_fast.py).

    from reference_impl.fast import compile_layout, fk_numpy, numba_kernels
    layout = compile_layout(robot)                  # once: structure-of-arrays description
    p, R = fk_numpy.fk_batch(layout, Q)             # numpy, (N, L, 3), (N, L, 3, 3)
    J = fk_numpy.jacobian_batch(layout, Q, "l_leg_end")   # (N, 6, dof)
    nb = numba_kernels()                            # FastPathUnavailable without numba
    p, R = nb.fk_batch(layout, Q); J = nb.jacobian_batch(layout, Q, "l_leg_end")
    one = nb.SingleCall(layout, "l_leg_end"); one.fk_into(q); one.jacobian_into(q)
    lm = nb.SingleSolve(layout, "l_leg_end"); ok = lm.solve(T, q0, nb.FALLBACK); lm.q

Modules:
  layout          Layout: per-link arrays (parent, b, C0 = R̄(I+K²), C1 = R̄K, C2 = R̄K², ...)
  fk_numpy        batched FK and Jacobians, numpy, structure-of-arrays
  analytic_batch  batched closed-form leg IK (analytic.py's formulas, one branch at a time)
  lm_batch        batched Levenberg-Marquardt (ik.py's "lm", ik_limits' policies), numpy
  kernels_numba   optional compiled kernels of all of the above (numba, single thread), one
                  namespace over fk_numba, analytic_numba, lm_numba and lm_single_numba
                  (SingleSolve: one LM target per compiled call)
"""

from . import analytic_batch, fk_numpy, lm_batch
from .availability import FastPathUnavailable, numba_kernels, numba_status
from .layout import Layout, compile_layout

__all__ = ["FastPathUnavailable", "Layout", "analytic_batch", "compile_layout", "fk_numpy",
           "lm_batch", "numba_kernels", "numba_status"]
