"""The closed-form leg IK of a registered robot's leg, for the tests (bench.robot_models builds it)."""
from reference_impl.analytic import leg_ik
from reference_impl.fast.analytic_batch import leg_ik_batch_full as leg_ik_batch

from bench.robot_models import closed_form_leg


def op3_single(side, target, tol=1e-10):
    return leg_ik(closed_form_leg("op3", side), target, tol)


def op3_batch(side, targets, verify=True, tol=1e-10):
    return leg_ik_batch(closed_form_leg("op3", side), targets, verify, tol)


def textbook_single(side, target, tol=1e-10):
    return leg_ik(closed_form_leg("textbook_biped", side), target, tol)


def textbook_batch(side, targets, verify=True, tol=1e-10):
    return leg_ik_batch(closed_form_leg("textbook_biped", side), targets, verify, tol)
