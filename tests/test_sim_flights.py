"""Simulated flight tests: the pilot, the truth, the primed and axis forms."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog.errors import SimulationError
from flightlog.schema import CONTROLS
from flightlog.sim.config import load_bo105
from flightlog.sim.flights import axis_form, fly, input_sequence
from flightlog.sim.inputs import Manoeuvre
from flightlog.sim.linear import dimensional_jacobian
from flightlog.sim.linearize import derivative_names, linear_system, load_jacobian
from flightlog.sim.model import state_derivative
from flightlog.sim.pilot import TOLERATED_DIVERGENCE, Pilot, adapted_pilot
from flightlog.sim.trim import trim


def test_holding_pilot_keeps_the_aircraft_near_trim():
    schedule = input_sequence("3211", spacing=16.0)
    held, _ = fly(schedule, 70.0, output_rate=50.0)
    hands_off, _ = fly(schedule, 70.0, output_rate=50.0, pilot=None)
    # hands off, the phugoid and spiral carry it away; held, it comes back to trim
    drift = {name: abs(frame["theta"].iloc[-1] - frame["theta"].iloc[0])
             for name, frame in (("held", held), ("hands off", hands_off))}
    assert drift["held"] < 0.05 * drift["hands off"]
    assert np.abs(held["u"] - held["u"].iloc[0]).max() < 0.6 * np.abs(
        hands_off["u"] - hands_off["u"].iloc[0]).max()
    assert np.rad2deg(np.abs(held["phi"]).max()) < 15.0


def test_pilot_leaves_the_control_he_flies_alone():
    schedule = input_sequence("3211", controls=("theta1s",), start=5.0)
    frame, _ = fly(schedule, 20.0, output_rate=100.0)
    t = frame["time"].to_numpy()
    flown = schedule[0].signal(t)
    during = (t >= 5.0) & (t <= schedule[0].end + 2.0)
    assert_allclose(frame["theta1s"][during], flown[during], atol=1e-12)
    assert np.abs(frame["theta1c"][t > 6.0]).max() > 1e-5  # but holds roll meanwhile


def test_flight_loads_are_exactly_linear_in_the_truth():
    # hands off: a yaw damper makes pedal and yaw rate nearly collinear, and lstsq imprecise
    frame, truth = fly(input_sequence("doublet"), 75.0, output_rate=50.0, pilot=None)
    inputs = ["u", "v", "w", "p", "q", "r", *CONTROLS]
    design = np.column_stack([frame[inputs].to_numpy(), np.ones(len(frame))])
    config = load_bo105()
    for output, scale in (("X", config.mass), ("M", config.Iyy), ("L", config.Ixx)):
        coef = np.linalg.lstsq(design, frame[output].to_numpy() / scale, rcond=None)[0]
        expected = [truth["derivatives"][f"{output}_{name}"] for name in inputs]
        assert_allclose(coef[:-1], expected, rtol=1e-6, atol=1e-9)


def test_axis_form_matches_the_dimensional_moments():
    config = load_bo105()
    primed = {name: float(value) for name, value in zip(
        derivative_names(), np.random.default_rng(0).normal(size=60), strict=True)}
    axis = axis_form(primed, config)
    jacobian = dimensional_jacobian(primed, config, "primed")
    names = derivative_names()
    assert_allclose([axis[n] for n in names[30:40]], jacobian[3] / config.Ixx)
    assert_allclose([axis[n] for n in names[50:60]], jacobian[5] / config.Izz)


def test_helisim_needs_a_tabulated_speed():
    with pytest.raises(SimulationError, match="tabulated at 0, 20"):
        fly([], 1.0, speed=30.0)


def test_air_data_velocities_keep_the_loads_linear_in_turbulence():
    """Gusts change the air velocity, which the aerodynamics feel: measured through the air,
    u v w still give the loads exactly; measured in the earth frame they do not."""
    inputs = ["u", "v", "w", "p", "q", "r", *CONTROLS]
    for velocity, exact in (("air", True), ("inertial", False)):
        frame, truth = fly(input_sequence("3211", spacing=16.0), 70.0, turbulence=0.5,
                           seed=300, output_rate=50.0, velocity=velocity)
        design = np.column_stack([frame[inputs].to_numpy(), np.ones(len(frame))])
        coef = np.linalg.lstsq(design, frame["Z"].to_numpy() / load_bo105().mass,
                               rcond=None)[0]
        expected = [truth["derivatives"][f"Z_{name}"] for name in inputs]
        assert np.allclose(coef[:-1], expected, rtol=1e-6, atol=1e-9) == exact
    assert truth["velocity_sensor"] == "inertial"
    with pytest.raises(SimulationError, match="velocity must be one of inertial, air"):
        fly([], 1.0, velocity="pitot")


def test_the_adapted_pilot_is_the_holding_pilot_where_the_aircraft_allows():
    config = load_bo105()
    point = trim(41.2, config)
    pilot, free = adapted_pilot(lambda x, u: state_derivative(x, u, config), point.state,
                                point.controls, load_jacobian(point, config), config)
    assert pilot == Pilot() and free.all()
    # at 70 m/s the level-1 model diverges in pitch at 1.3 /s: the pilot tightens his loops
    # and keeps holding pitch through a longitudinal input
    point = trim(70.0, config)
    a, _ = linear_system(lambda x, u: state_derivative(x, u, config), point.state,
                         point.controls)
    assert np.linalg.eigvals(a).real.max() == pytest.approx(1.33, abs=0.03)
    pilot, free = adapted_pilot(lambda x, u: state_derivative(x, u, config), point.state,
                                point.controls, load_jacobian(point, config), config)
    assert pilot.bandwidth == 2.4 and list(free) == [True, False, True, True]


def test_the_adapted_pilot_holds_the_nonlinear_model_at_every_speed():
    """Linearized at each trim 0-70 m/s: stable with the pilot's loops closed, and with the
    loop of each control he lets go of during its inputs open, slow enough to let run."""
    config = load_bo105()
    for speed in np.arange(0.0, 71.0, 5.0):
        point = trim(float(speed), config)

        def aircraft(x, u):
            return state_derivative(x, u, config)

        pilot, free = adapted_pilot(aircraft, point.state, point.controls,
                                    load_jacobian(point, config), config)
        a, b = linear_system(aircraft, point.state, point.controls)
        gains = pilot.gains(load_jacobian(point, config), config)[:, :8]
        assert np.linalg.eigvals(a + b @ gains).real.max() < 0, speed
        for control in np.flatnonzero(free):
            let_go = gains.copy()
            let_go[control] = 0.0
            assert np.linalg.eigvals(a + b @ let_go).real.max() < TOLERATED_DIVERGENCE


@pytest.mark.slow
@pytest.mark.parametrize("speed", [0.0, 70.0])
def test_the_nonlinear_model_is_flyable_with_large_inputs_over_the_speed_range(speed):
    """A 3211 and then a doublet of 4 deg on collective and longitudinal cyclic, 2 deg
    lateral cyclic and 6 deg tail rotor, 6 s apart: the pilot brings the nonlinear aircraft
    back to trim after them, in hover and at the top speed."""
    sizes = {"theta0": 4.0, "theta1s": 4.0, "theta1c": 2.0, "theta0tr": 6.0}
    schedule = [Manoeuvre(control, shape, 2.0 + 6.0 * k, np.deg2rad(sizes[control]),
                          pulse_width=0.3, ramp_time=0.1)
                for k, (shape, control) in enumerate(
                    (shape, control) for shape in ("3211", "doublet") for control in sizes)]
    frame, truth = fly(schedule, 56.0, model="level1", speed=speed, output_rate=20.0)
    attitude = np.rad2deg(frame[["phi", "theta"]].abs().max())
    rates = np.rad2deg(frame[["p", "q", "r"]].abs().max())
    settled = frame[frame["time"] > 52.0]
    trim_theta = truth["theta_rad"]
    # measured: pitch attitude up to 38 deg in hover, bank 25 deg at 70 m/s, yaw rate 60 and
    # 93 deg/s; 4 s after the last input the pitch attitude is within 2.0 and 1.1 deg of trim
    assert attitude.max() < 75.0 and rates.max() < 120.0, (attitude, rates)
    assert np.rad2deg(np.abs(settled["theta"] - trim_theta).max()) < 5.0
    assert np.rad2deg(settled[["p", "q", "r"]].abs().max().max()) < 5.0
    # the inputs were large: the aircraft left the linear range
    assert attitude.max() > 20.0
