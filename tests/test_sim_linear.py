"""Linear mode: exact truth for the estimator."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog.sim.config import load_bo105
from flightlog.sim.helisim import helisim_derivatives, helisim_matrices, helisim_trim_attitude
from flightlog.sim.inputs import modified_3211, off_axis_activity
from flightlog.sim.linear import LinearModel, dimensional_jacobian, simulate_linear

CONFIG = load_bo105()
VARIABLES = ["u", "v", "w", "p", "q", "r", "theta0", "theta1s", "theta1c", "theta0tr"]


def all_axis_inputs():
    """A 3211 on each control in turn with small seeded activity on all of them."""
    inputs = {}
    for i, name in enumerate(["theta1s", "theta1c", "theta0", "theta0tr"]):
        activity = off_axis_activity(0.002, random_state=i)
        inputs[name] = lambda t, s=1.0 + 4.0 * i, a=activity: modified_3211(t, 0.01, 0.5, s) + a(t)
    return inputs


@pytest.fixture(scope="module")
def helisim_flight():
    a, _, speed = helisim_matrices(80)
    theta, phi = helisim_trim_attitude(a)
    truth = helisim_derivatives(80)
    frame = simulate_linear(
        truth, all_axis_inputs(), 18.0, speed=speed, theta=theta, phi=phi, output_rate=50.0
    )
    return truth, frame


def test_least_squares_recovers_the_derivatives(helisim_flight):
    truth, frame = helisim_flight
    regressors = np.column_stack([frame[VARIABLES].to_numpy(), np.ones(len(frame))])
    loads = frame[["X", "Y", "Z", "L", "M", "N"]].to_numpy()
    coefficients = np.linalg.lstsq(regressors, loads, rcond=None)[0][:-1].T
    expected = dimensional_jacobian(truth, CONFIG, "primed")
    scale = np.abs(expected).max(axis=1, keepdims=True)
    # every coefficient to 1e-6 of its row's largest derivative; the large ones to 1e-6
    assert_allclose(coefficients / scale, expected / scale, atol=1e-6)
    big = np.abs(expected) > 1e-3 * scale
    assert_allclose(coefficients[big], expected[big], rtol=1e-6)
    # forces per unit mass directly
    forces = np.linalg.lstsq(regressors, loads[:, :3] / CONFIG.mass, rcond=None)[0]
    for j, load in enumerate("XYZ"):
        for i, name in enumerate(VARIABLES):
            value = truth[f"{load}_{name}"]
            if abs(value) > 1e-3:
                assert_allclose(forces[i, j], value, rtol=1e-6, err_msg=f"{load}_{name}")


def test_flight_table_columns_and_specific_force(helisim_flight):
    _, frame = helisim_flight
    assert list(frame.columns[:10]) == ["time", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi"]
    assert_allclose(np.diff(frame["time"]), 0.02)
    assert_allclose(frame[["ax", "ay", "az"]], frame[["X", "Y", "Z"]] / CONFIG.mass)


def test_without_inputs_the_trim_is_held():
    theta, phi = 0.02, -0.03
    frame = simulate_linear({"X_u": -0.03, "M_q": -4.0}, None, 2.0, speed=40.0, theta=theta,
                            phi=phi)  # fmt: skip
    columns = ["u", "v", "w", "p", "q", "r", "phi", "theta"]
    assert_allclose(frame[columns].iloc[-1], frame[columns].iloc[0], atol=1e-10)
    # the accelerometer reads -g cos(theta) cos(phi) in trim
    assert_allclose(frame["az"], -9.81 * np.cos(theta) * np.cos(phi), rtol=1e-12)


def test_turbulence_acts_on_the_aerodynamics_only():
    gust = np.array([1.5, 0.0, 0.0])
    frame = simulate_linear(
        {"X_u": -0.05}, None, 0.05, speed=30.0, air_velocity=lambda t: np.tile(gust, (len(t), 1))
    )
    # X/m = X_u (u - u_e - u_gust): the gust moves the force, not the measured velocity
    assert_allclose(frame["X"].iloc[0] / CONFIG.mass, -0.05 * (0.0 - 1.5), rtol=1e-12)
    assert_allclose(frame["u"].iloc[0], 30.0)


def test_unknown_derivative_names_are_rejected():
    with pytest.raises(KeyError, match="unknown derivative names"):
        simulate_linear({"X_alpha": 1.0}, None, 1.0, speed=30.0)


@pytest.mark.parametrize("speed_kt", [0, 80, 140])
def test_linear_mode_reproduces_the_helisim_system_matrices(speed_kt):
    # Helisim derivatives with kinematics removed, put back through our rigid-body
    # equations, give Helisim's A and B (tables rounded to 4 decimals).
    a_h, b_h, speed = helisim_matrices(speed_kt)
    theta, phi = helisim_trim_attitude(a_h)
    model = LinearModel.from_derivatives(helisim_derivatives(speed_kt), speed, theta, phi)
    order = ["u", "w", "q", "theta", "v", "p", "phi", "r"]
    index = [["u", "v", "w", "p", "q", "r", "phi", "theta", "psi"].index(n) for n in order]
    base = np.concatenate([model.trim_state, model.trim_controls])
    step = 1e-6
    columns = index + [9, 10, 11, 12]
    jac = np.empty((8, 12))
    for k, column in enumerate(columns):
        plus, minus = base.copy(), base.copy()
        plus[column] += step
        minus[column] -= step
        d = model.state_derivative(plus[:9], plus[9:]) - model.state_derivative(
            minus[:9], minus[9:]
        )
        jac[:, k] = d[index] / (2 * step)
    assert_allclose(jac[:, :8], a_h.to_numpy(), atol=2e-3)
    assert_allclose(jac[:, 8:], b_h.to_numpy(), atol=1e-6)
