"""Segmentation against schedules with known manoeuvres."""

import numpy as np
import pandas as pd
import pytest
from manoeuvres import score
from numpy.testing import assert_allclose

from flightlog import SignalNotFoundError
from flightlog.segment_thresholds import Thresholds
from flightlog.segmentation import segment
from flightlog.sim.inputs import doublet, frequency_sweep, modified_3211, step
from flightlog.sim.schedule import random_control_flight

RATE = 100.0


def flight(axis_input, axis="theta1s", duration=40.0):
    t = np.arange(0.0, duration, 1.0 / RATE)
    frame = {"time": t, "theta0": 0.2 + 0 * t, "theta1s": -0.05 + 0 * t,
             "theta1c": 0.01 + 0 * t, "theta0tr": 0.1 + 0 * t}
    frame[axis] = frame[axis] + axis_input(t)
    return pd.DataFrame(frame)


def test_ideal_3211_timing_and_unit():
    found = segment(flight(lambda t: modified_3211(t, 0.02, 0.5, start=10.0, ramp_time=0.15)))
    (row,) = found[found["kind"] != "trim"].itertuples()
    assert (row.kind, row.axis) == ("3211", "theta1s")
    assert row.t_start == pytest.approx(10.0, abs=0.02)
    assert row.t_end == pytest.approx(13.65, abs=0.03)  # 7 dt and the last ramp
    assert row.dt_unit == pytest.approx(0.5, rel=0.01)
    assert row.amplitude == pytest.approx(0.02, rel=0.01)
    assert row.analysis_end == pytest.approx(row.t_end + 5.0)
    assert row.confidence > 0.95


def test_doublet_and_step():
    found = segment(flight(lambda t: doublet(t, -0.03, 0.7, start=5.0, ramp_time=0.1)
                           + step(t, 0.02, start=20.0, ramp_time=0.1) * (t < 24.0),
                           axis="theta1c"))
    manoeuvres = found[found["kind"] != "trim"]
    assert list(manoeuvres["kind"]) == ["doublet", "step"]
    assert manoeuvres["dt_unit"].iloc[0] == pytest.approx(0.7, rel=0.01)
    assert_allclose(manoeuvres[["t_start", "t_end"]].iloc[1], [20.0, 24.0], atol=0.03)


def test_sweep_frequencies():
    found = segment(flight(lambda t: frequency_sweep(t, 0.02, 1.0, 10.0, 40.0, start=5.0),
                           axis="theta0", duration=60.0))
    (row,) = found[found["kind"] != "trim"].itertuples()
    assert row.kind == "sweep"
    assert_allclose([row.t_start, row.t_end], [5.0, 45.0], atol=0.3)
    # the first and last half cycles give the frequency range, to within their own spread
    assert 0.9 < row.f_min < 1.4 and 7.5 < row.f_max < 10.5


def test_trim_segments_need_steady_controls_and_small_rates():
    frame = flight(lambda t: modified_3211(t, 0.02, 0.5, start=10.0))
    frame["p"] = np.where(frame["time"] > 30.0, 0.1, 0.0)  # rolling from 30 s on: not trim
    frame["q"] = frame["r"] = 0.0
    trims = segment(frame).query("kind == 'trim'")
    assert_allclose(trims[["t_start", "t_end"]].to_numpy(), [[0.0, 10.0], [18.5, 30.0]],
                    atol=0.1)


def test_detection_rate_across_random_schedules():
    # 40 schedules, 240 manoeuvres: random kinds, axes, timing, amplitudes 0.8-2.5 deg, unit
    # times 0.3-0.8 s, noise 0-5 %, ramps 0.1-0.2 s, plateaus 20 % off, drifting trim
    totals = {"truth": 0, "found": 0, "detections": 0, "spurious": 0}
    for seed in range(40):
        frame, truth = random_control_flight(seed)
        for key, value in score(segment(frame), truth).items():
            totals[key] += value
    assert totals["truth"] == 240
    assert totals["found"] / totals["truth"] >= 0.98, totals
    assert totals["spurious"] / totals["detections"] <= 0.02, totals
    # measured: all 240 found (intersection over union 0.9 or more, 235 of them 0.95), no
    # spurious detection, as the README says
    assert totals["found"] == 240 and totals["spurious"] == 0, totals


def test_five_noise_levels_of_five_percent_all_found():
    totals = {"truth": 0, "found": 0, "detections": 0, "spurious": 0}
    for seed in range(100, 110):
        frame, truth = random_control_flight(seed, noise=0.05)
        for key, value in score(segment(frame), truth).items():
            totals[key] += value
    assert totals["found"] == totals["truth"] and totals["spurious"] == 0, totals


def test_explain_says_why_a_candidate_is_rejected():
    four_pulses = lambda t: (step(t, 0.02, 10.0) - 2 * step(t, 0.02, 11.0)  # noqa: E731
                             + 2 * step(t, 0.02, 12.0) - 2 * step(t, 0.02, 13.0)
                             + step(t, 0.02, 14.0))
    assert segment(flight(four_pulses)).query("kind != 'trim'").empty
    explained = segment(flight(four_pulses), explain=True)
    (row,) = explained.query("kind == 'rejected'").itertuples()
    assert "4 alternating pulses but widths 1.7:1.8:1.8:1.7 dt, not 3:2:1:1" in row.reason


def test_three_alternating_pulses_are_a_multistep():
    # a bank-to-bank aileron input: neither 3211 nor doublet, still a test input
    three_pulses = lambda t: (step(t, 0.02, 10.0) - 2 * step(t, 0.02, 11.0)  # noqa: E731
                              + 2 * step(t, 0.02, 13.0) - step(t, 0.02, 14.0))
    (row,) = segment(flight(three_pulses)).query("kind != 'trim'").itertuples()
    assert (row.kind, row.axis) == ("multistep", "theta1s")
    assert_allclose([row.t_start, row.t_end], [10.0, 14.0], atol=0.1)
    assert "3 alternating pulses of 0.99, 2.00, 1.00 s" in row.reason


def test_small_off_axis_activity_is_not_a_manoeuvre():
    wobble = lambda t: np.deg2rad(0.1) * np.sin(2 * np.pi * 0.7 * t)  # noqa: E731
    assert segment(flight(wobble), explain=True).query("kind != 'trim'").empty
    # below the default threshold it is seen, and rejected: its frequency does not rise
    sensitive = segment(flight(wobble), Thresholds(min_amplitude=np.deg2rad(0.05)), explain=True)
    assert list(sensitive.query("kind != 'trim'")["kind"]) == ["rejected"]
    assert "does not rise" in sensitive.query("kind == 'rejected'")["reason"].iloc[0]


def test_needs_controls():
    with pytest.raises(SignalNotFoundError, match="none of the controls"):
        segment(pd.DataFrame({"time": [0.0, 0.1], "p": [0.0, 0.0]}))


@pytest.mark.slow
def test_detection_on_flights_flown_by_the_simulator():
    # the BO 105 (Helisim, 80 kt) flown by the holding pilot, whose activity on the other axes
    # is in the recorded controls; random kinds, axes, order, timing, sizes, units, noise 0-5 %
    from flightlog.sim.flights import AMPLITUDE, fly
    from flightlog.sim.inputs import Manoeuvre

    totals = {"truth": 0, "found": 0, "detections": 0, "spurious": 0}
    for seed in range(12):
        rng = np.random.default_rng(1000 + seed)
        schedule, start, rows = [], 5.0, []
        for _ in range(6):
            kind = str(rng.choice(["3211", "doublet", "sweep", "step"], p=[0.4, 0.3, 0.15, 0.15]))
            control = str(rng.choice(["theta0", "theta1s", "theta1c", "theta0tr"]))
            manoeuvre = Manoeuvre(
                control, kind, start, AMPLITUDE[control] * rng.uniform(0.8, 1.6)
                * rng.choice([-1, 1]), pulse_width=rng.uniform(0.3, 0.8),
                ramp_time=rng.uniform(0.1, 0.2), omega_min=0.6, omega_max=10.0,
                sweep_time=20.0)
            end = manoeuvre.end if kind != "step" else start + 3.0
            if kind == "step":  # a step held 3 s, then back to trim
                back = Manoeuvre(control, "step", end, -manoeuvre.amplitude,
                                 ramp_time=manoeuvre.ramp_time)
                schedule.append(back)
                end += manoeuvre.ramp_time
            schedule.append(manoeuvre)
            rows.append({"kind": kind, "axis": control, "t_start": start, "t_end": end})
            start = end + rng.uniform(8.0, 12.0)
        frame, _ = fly(schedule, start, noise=rng.uniform(0.0, 0.05), seed=seed,
                       output_rate=100.0)
        for key, value in score(segment(frame), pd.DataFrame(rows)).items():
            totals[key] += value
    assert totals["truth"] == 72
    assert totals["found"] / totals["truth"] >= 0.98, totals
    assert totals["spurious"] / totals["detections"] <= 0.02, totals
    # measured: all 72 found, no spurious detection, as the README says
    assert totals["found"] == 72 and totals["spurious"] == 0, totals


def test_a_manoeuvre_cut_off_by_the_record_is_not_reported_as_another():
    cut = flight(lambda t: modified_3211(t, 0.02, 0.5, start=37.0), duration=40.0)
    assert segment(cut).query("kind != 'trim'").empty  # only 3 s of its 3.5 s are recorded
    (row,) = segment(cut, explain=True).query("kind == 'rejected'").itertuples()
    assert row.reason.startswith("cut off by the end of the record")
    late = flight(lambda t: modified_3211(t, 0.02, 0.5, start=-1.0), duration=20.0)
    (row,) = segment(late, explain=True).query("kind == 'rejected'").itertuples()
    assert row.reason.startswith("already under way at the start of the record")


def test_an_input_that_ends_on_a_slightly_different_trim_is_still_the_input():
    # a 5 deg doublet after which the pilot holds 1.2 deg more: above the detection threshold
    # (0.5 deg, a tenth of the input), but far below half the input
    retrimmed = lambda t: (doublet(t, np.deg2rad(5.0), 1.0, 10.0, 0.1)  # noqa: E731
                           + step(t, np.deg2rad(1.2), 12.0, 0.5))
    (row,) = segment(flight(retrimmed)).query("kind != 'trim'").itertuples()
    assert (row.kind, row.axis) == ("doublet", "theta1s")
    assert_allclose([row.t_start, row.t_end, row.dt_unit], [10.0, 12.38, 1.0], atol=0.05)
    # measured from the trim before and after, not as a step to the new one
    assert row.reason.startswith("2 alternating pulses, widths 0.99:1 dt")
    assert row.amplitude == pytest.approx(0.1028, rel=0.02)  # measured (5.9 deg)
