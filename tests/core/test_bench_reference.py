"""The benchmark's exact reference and its hard-case errors (raytrace_addon.bench.reference)."""

import numpy as np

from raytrace_addon.bench.reference import HardCase, exact_distance, hard_case_errors, hard_cases, tracer_distances
from raytrace_addon.core.spheres import ROBUST_ROOTS, ROOT_METHODS, TEXTBOOK_ROOTS

EPS64 = np.finfo(np.float64).eps


def test_exact_distance_of_cases_with_exact_answers():
    # Along x past a sphere centred 1.5 off the axis: t = 10 - sqrt(2.5^2 - 1.5^2) = 8.
    assert exact_distance(HardCase("", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (10.0, 1.5, 0.0), 2.5)) == 8.0
    # From inside (centre 1 behind the origin, radius 3): the far root, 3 - 1 = 2.
    assert exact_distance(HardCase("", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0), 3.0)) == 2.0
    # Passing 2.5000001 from the centre of a radius-2.5 sphere: a miss.
    assert exact_distance(HardCase("", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (10.0, 2.5000001, 0.0), 2.5)) is None
    # Sphere wholly behind the origin: no root t >= 0.
    assert exact_distance(HardCase("", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (-10.0, 0.0, 0.0), 2.5)) is None


def test_tracer_agrees_with_the_reference_on_a_well_conditioned_ray():
    case = HardCase("", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (10.0, 1.5, 0.0), 2.5)
    for method in ROOT_METHODS.values():
        (t,) = tracer_distances([case], method, np.float64)
        # About ten float64 operations, each off by at most half an ulp, on
        # numbers no larger than |f|^2 = 102.25 against t = 8: 16 ulps of 8 is ample.
        assert abs(t - 8.0) <= 16 * EPS64 * 8.0


def test_hard_cases_separate_the_formulas():
    """The robust formula keeps float64 digits where the textbook one loses them (docs/core-accuracy.md)."""
    cases = hard_cases()
    exact = [exact_distance(c) for c in cases]
    assert all(t is not None for t in exact)  # every case is built to hit
    robust = hard_case_errors(ROBUST_ROOTS, np.float64, cases, exact)
    textbook = hard_case_errors(TEXTBOOK_ROOTS, np.float64, cases, exact)
    assert robust["missed"] == 0 and robust["false_hits"] == 0
    # The far cases put t near 1e7 with r = 1: the textbook's B^2 - 4AC cancels
    # about 14 of float64's 16 digits there, the robust roots keep them to a few ulps of |f|.
    assert textbook["max_err_radius"] > 1e3 * robust["max_err_radius"]
