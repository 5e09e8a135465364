"""Linearised derivatives of the level-1 BO 105 against Padfield's Helisim tables."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog.sim.config import load_bo105
from flightlog.sim.helisim import helisim_derivatives, helisim_matrices
from flightlog.sim.linearize import (
    derivative_sweep,
    derivatives,
    load_jacobian,
    normalise,
    system_matrices,
)
from flightlog.sim.trim import trim, trim_points

CONFIG = load_bo105()
KNOT = 0.514444
SPEEDS_KT = (40, 60, 80, 100, 120)
TARGETS = (
    "Z_w", "M_q", "L_p", "N_r", "Y_v", "Z_theta0", "M_theta1s", "L_theta1c", "N_theta0tr", "X_u",
)  # fmt: skip


@pytest.fixture(scope="module")
def points():
    return dict(zip(SPEEDS_KT, trim_points(np.array(SPEEDS_KT) * KNOT, CONFIG), strict=True))


# Measured worst |model / Helisim - 1| at 40-120 kt, and where (docs/sim/helisim_comparison.md
# rounds them to whole percent): N_r 13.1 % (40 kt), X_u 8.7 % (40 kt), M_q 4.9 % (120 kt),
# M_theta1s 3.8 % (120 kt), Z_w 3.7 % (60-80 kt), L_p 3.5 % (120 kt), Z_theta0 3.1 % (60 kt),
# Y_v 1.9 %, L_theta1c 1.8 %, N_theta0tr 1.7 %.
WORST = {"N_r": 0.131, "X_u": 0.087, "M_q": 0.049, "M_theta1s": 0.038, "Z_w": 0.037,
         "L_p": 0.035, "Z_theta0": 0.031, "Y_v": 0.019, "L_theta1c": 0.018, "N_theta0tr": 0.017}


@pytest.mark.parametrize("speed_kt", SPEEDS_KT)
@pytest.mark.parametrize("name", TARGETS)
def test_target_derivatives_within_25_percent_of_helisim(points, speed_kt, name):
    ours = derivatives(points[speed_kt], CONFIG)[name]
    assert_allclose(ours, helisim_derivatives(speed_kt)[name], rtol=0.25)


def test_worst_target_differences_are_the_documented_ones(points):
    ours = {speed_kt: derivatives(point, CONFIG) for speed_kt, point in points.items()}
    worst = {name: max(abs(ours[speed_kt][name] / helisim_derivatives(speed_kt)[name] - 1)
                       for speed_kt in SPEEDS_KT) for name in TARGETS}
    # the README's "worst: N_r, 13 %"
    assert max(worst, key=worst.get) == "N_r"
    assert worst["N_r"] == pytest.approx(0.13, abs=0.005), worst
    for name, measured in WORST.items():
        # within three times what was measured, where that is inside the 25 % target
        assert worst[name] <= min(3 * measured, 0.25), (name, worst[name])


def test_control_derivatives_within_5_percent_where_the_rotor_dominates(points):
    for speed_kt, point in points.items():
        ours, ref = derivatives(point, CONFIG), helisim_derivatives(speed_kt)
        for name in ("Z_theta0", "M_theta1s", "L_theta1c", "N_theta0tr", "Y_theta0tr"):
            assert_allclose(ours[name], ref[name], rtol=0.05, err_msg=f"{name} {speed_kt} kt")


def test_primed_and_axis_moments_are_consistent(points):
    jac = load_jacobian(points[80], CONFIG)
    primed, axis = normalise(jac, CONFIG, "primed"), normalise(jac, CONFIG, "axis")
    assert_allclose(primed[:3], axis[:3])
    assert_allclose(primed[4], axis[4])
    # L' = (Izz L + Ixz N) / (Ixx Izz - Ixz^2)
    det = CONFIG.Ixx * CONFIG.Izz - CONFIG.Ixz**2
    expected = (CONFIG.Izz * CONFIG.Ixx * axis[3] + CONFIG.Ixz * CONFIG.Izz * axis[5]) / det
    assert_allclose(primed[3], expected)
    with pytest.raises(ValueError, match="moments must be"):
        normalise(jac, CONFIG, "dimensional")


def test_system_matrix_holds_helisim_kinematic_terms(points):
    a, _ = system_matrices(points[80], CONFIG)
    a_h, _, speed = helisim_matrices(80)
    # w-row q-column is Z_q + U_e, the u-row theta-column -g cos(theta_e)
    assert_allclose(a.loc["w", "q"], a_h.loc["w", "q"], rtol=0.01)
    assert_allclose(a.loc["u", "theta"], a_h.loc["u", "theta"], rtol=1e-3)
    # roll subsidence at 80 kt: -13.7 in both
    roll = np.linalg.eigvals(a.to_numpy()).real.min()
    assert_allclose(roll, np.linalg.eigvals(a_h.to_numpy()).real.min(), rtol=0.02)


def test_derivative_sweep_matches_single_trims(points):
    sweep = derivative_sweep([40 * KNOT, 80 * KNOT], CONFIG)
    assert list(sweep["speed"]) == [40 * KNOT, 80 * KNOT]
    single = derivatives(points[80], CONFIG)
    assert_allclose(sweep.iloc[1][list(single)].to_numpy(float), list(single.values()),
                    rtol=1e-6, atol=1e-9)  # fmt: skip


def test_quarter_fuselage_moments_bring_the_dutch_roll_onto_helisim():
    # Evidence for docs/sim/helisim_comparison.md: with the fuselage M, N fits scaled by 1/4
    # the 80 kt Dutch roll frequency is 2.62 rad/s against Helisim's 2.64 (1.89 unscaled).
    scaled = CONFIG.with_fuselage_moment_scale(0.25)
    frequency = {}
    for label, config in (("as shipped", CONFIG), ("quarter", scaled)):
        a, _ = system_matrices(trim(80 * KNOT, config), config)
        frequency[label] = np.abs(np.linalg.eigvals(a.to_numpy()).imag).max()
    helisim = np.abs(np.linalg.eigvals(helisim_matrices(80)[0].to_numpy()).imag).max()
    assert_allclose(frequency["quarter"], helisim, rtol=0.02)
    assert_allclose(frequency["as shipped"], 1.89, rtol=0.02)
