"""Level-1 rotor against closed-form hover results (Padfield 2007, Sec. 3.2.1)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog.sim.config import load_bo105
from flightlog.sim.inflow import glauert_inflow
from flightlog.sim.rotor import rotor_loads

RHO = 1.225
CONFIG = load_bo105()
ROTOR = CONFIG.main_rotor


def test_derived_rotor_data_match_the_toml_comments():
    # bo105_padfield.toml: Lock number ~5.07, lambda_beta ~1.117, solidity ~0.070
    assert_allclose(ROTOR.lock_number(RHO), 5.07, atol=0.01)
    assert_allclose(np.sqrt(ROTOR.flap_frequency_ratio_squared), 1.117, atol=0.001)
    assert_allclose(ROTOR.solidity, 0.070, atol=0.001)


def test_hover_thrust_and_coning_match_closed_forms():
    theta0 = 0.24
    loads = rotor_loads(np.zeros(3), np.zeros(3), np.array([theta0, 0.0, 0.0]), ROTOR, RHO)
    lam = loads.inflow
    twist = ROTOR.twist
    ct = ROTOR.lift_slope * ROTOR.solidity / 2 * (theta0 / 3 + twist / 4 - lam / 2)
    beta0 = (
        ROTOR.lock_number(RHO)
        / (8 * ROTOR.flap_frequency_ratio_squared)
        * (theta0 + 0.8 * twist - 4 / 3 * lam)
    )
    assert_allclose(loads.thrust_coefficient, ct, rtol=1e-12)
    assert_allclose(lam, np.sqrt(ct / 2), rtol=1e-10)
    assert_allclose(loads.flapping, [beta0, 0.0, 0.0], atol=1e-12)
    assert_allclose(loads.force[:2], 0.0, atol=1e-9)


def test_hover_cyclic_and_pitch_rate_flapping_match_closed_forms():
    # S_beta = 8 (lambda_beta^2 - 1) / gamma; hover harmonic balance gives
    # beta1c = -theta1s / (1 + S^2), beta1s = S theta1s / (1 + S^2) and
    # beta1c = qbar (S + 16/gamma) / (1 + S^2) for a nose-up pitch rate.
    gamma = ROTOR.lock_number(RHO)
    s_beta = 8 * (ROTOR.flap_frequency_ratio_squared - 1) / gamma
    base = rotor_loads(np.zeros(3), np.zeros(3), np.array([0.24, 0.0, 0.0]), ROTOR, RHO)
    cyclic = rotor_loads(np.zeros(3), np.zeros(3), np.array([0.24, 0.01, 0.0]), ROTOR, RHO)
    d_beta = cyclic.flapping - base.flapping
    assert_allclose(d_beta[1:], 0.01 * np.array([-1, s_beta]) / (1 + s_beta**2), rtol=1e-10)
    q = 0.1
    pitching = rotor_loads(np.zeros(3), np.array([0.0, q, 0.0]), base_controls(), ROTOR, RHO)
    qbar = q / ROTOR.omega
    expected = qbar * (s_beta + 16 / gamma) / (1 + s_beta**2)
    assert_allclose(pitching.flapping[1] - base.flapping[1], expected, rtol=1e-10)
    # the spring hub moment (N_b/2) K_beta beta_1c opposes the forward tilt
    hub = 0.5 * ROTOR.blades * ROTOR.flap_spring
    assert_allclose(pitching.moment[1], -hub * pitching.flapping[1], rtol=1e-12)


def base_controls():
    return np.array([0.24, 0.0, 0.0])


def test_glauert_inflow_tends_to_ct_over_two_mu_at_high_speed():
    ct, mu = 0.005, 0.35
    lam = glauert_inflow(np.array(ct), np.array(0.0), np.array(mu), np.array(0.0))
    assert_allclose(lam * 2 * np.hypot(mu, lam), ct, rtol=1e-12)
    assert_allclose(lam, ct / (2 * mu), rtol=2e-3)


def test_rotor_is_vectorised_over_leading_dimensions():
    velocity = np.random.default_rng(0).normal(0.0, 10.0, (4, 5, 3))
    batch = rotor_loads(velocity, np.zeros(3), base_controls(), ROTOR, RHO)
    single = rotor_loads(velocity[2, 3], np.zeros(3), base_controls(), ROTOR, RHO)
    assert batch.force.shape == (4, 5, 3)
    assert_allclose(batch.force[2, 3], single.force, rtol=1e-12)


def test_unknown_flapping_model_is_rejected():
    with pytest.raises(ValueError, match="flapping must be"):
        rotor_loads(np.zeros(3), np.zeros(3), base_controls(), ROTOR, RHO, flapping="elastic")
