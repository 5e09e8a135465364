"""One time base: rates, gaps, nulls, sorting and repeated stamps, counted and reported."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from flightlog import (
    FlightLogWarning,
    RecordingError,
    ingest_report,
    load_flight,
    read_flight,
    write_flight,
)
from flightlog.readers.raw import RawSignal
from flightlog.timebase import align, common_rate


def signal(name, rate, duration=2.0, start=0.0, f=lambda t: 2.0 * t + 1.0):
    t = start + np.arange(int(round(duration * rate))) / rate
    return RawSignal(name, t, f(t), "m/s", name, "m/s")


def test_default_rate_is_the_highest_and_nothing_is_extrapolated():
    time, values, stats = align([signal("a", 50), signal("b", 200, start=0.5)])
    assert_allclose(np.diff(time), 0.005, atol=1e-12)
    assert time[-1] == pytest.approx(2.495)
    a, b = values["a"], values["b"]
    assert_allclose(a[np.isfinite(a)], 2.0 * time[np.isfinite(a)] + 1.0, atol=1e-12)
    # a ends at 1.98 s, b starts at 0.5 s: null outside each signal's own span
    assert np.isnan(a[time > 1.98 + 1e-9]).all() and np.isfinite(a[time <= 1.98]).all()
    assert np.isnan(b[time < 0.5 - 1e-9]).all() and np.isfinite(b[time >= 0.5]).all()
    rows = {s.name: s for s in stats}
    assert (rows["a"].source_rate_hz, rows["b"].source_rate_hz) == (
        pytest.approx(50), pytest.approx(200))
    assert rows["a"].samples_out + rows["a"].nulls == time.size


def test_chosen_rate():
    time, values, _ = align([signal("a", 100)], rate=10.0)
    assert_allclose(time, np.arange(20) / 10.0)
    assert_allclose(values["a"], 2.0 * time + 1.0, atol=1e-12)


def test_gap_becomes_nulls_and_is_counted():
    raw = signal("a", 100, duration=3.0)
    keep = (raw.time < 1.0) | (raw.time > 1.5)
    gapped = RawSignal("a", raw.time[keep], raw.values[keep], "m/s", "a", "m/s")
    time, values, stats = align([gapped])
    inside = (time > 0.99 + 1e-9) & (time < 1.51 - 1e-9)
    assert np.isnan(values["a"][inside]).all()
    assert np.isfinite(values["a"][~inside]).all()
    assert stats[0].gaps == 1
    assert stats[0].gap_seconds == pytest.approx(0.52)
    assert stats[0].nulls == inside.sum()


def test_short_dropout_within_gap_factor_is_interpolated():
    raw = signal("a", 100)
    keep = np.ones(raw.time.size, bool)
    keep[50] = False  # one lost sample: a 2-period interval, under the 3-period gap rule
    time, values, stats = align([RawSignal("a", raw.time[keep], raw.values[keep], "", "a", "")])
    assert stats[0].gaps == 0
    assert_allclose(values["a"], 2.0 * time + 1.0, atol=1e-12)


def test_backward_and_repeated_stamps_are_sorted_averaged_and_counted():
    t = np.arange(10) / 10.0
    t_recorded = np.concatenate([t[:5], t[6:7], t[5:6], t[7:], [0.3]])
    values = 2.0 * t_recorded + 1.0
    values[-1] = 2.0 * 0.3 + 1.0 + 0.2  # the repeated 0.3 s stamp reads 0.2 higher
    raw = RawSignal("a", t_recorded, values, "", "a", "")
    with pytest.warns(FlightLogWarning, match="2 backward time steps sorted, 1 samples"):
        time, aligned, stats = align([raw])
    assert (stats[0].out_of_order, stats[0].duplicates) == (2, 1)
    expected = 2.0 * time + 1.0
    expected[3] += 0.1  # mean of the two 0.3 s samples
    assert_allclose(aligned["a"], expected, atol=1e-12)


def test_non_finite_samples_are_dropped_and_counted():
    raw = signal("a", 100)
    values = raw.values.copy()
    values[[10, 20]] = [np.nan, np.inf]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, aligned, stats = align([RawSignal("a", raw.time, values, "", "a", "")])
    assert stats[0].invalid == 2 and caught
    assert np.isfinite(aligned["a"]).all()


def test_rate_rounding_and_errors():
    assert common_rate([49.7, 99.95, 200.4]) == 200.0
    assert common_rate([33.3333]) == pytest.approx(33.3333)
    with pytest.raises(RecordingError, match="no signal has two samples"):
        common_rate([float("nan")])
    empty = RawSignal("a", np.array([0.0, 1.0]), np.array([np.nan, np.nan]), "", "a", "")
    with pytest.raises(RecordingError, match="holds a single finite sample"):
        align([empty])


def test_samples_beyond_physical_bounds_are_dropped_and_counted():
    raw = signal("p", 100)
    values = 0.1 * np.sin(raw.time)
    values[[30, 31]] = 1000.0  # a rate of 1000 rad/s is a sensor fault
    with pytest.warns(FlightLogWarning, match="2 samples beyond the physical bound of 10 rad/s"):
        _, aligned, stats = align([RawSignal("p", raw.time, values, "rad/s", "p", "deg/s")])
    assert stats[0].out_of_range == 2
    assert np.abs(aligned["p"]).max() < 0.2


def roll_rate_in_deg_per_s(rate=100, duration=20.0):
    """A roll rate of the size a 3211 gives, 30 deg/s at most, as numbers in deg/s."""
    t = np.arange(int(duration * rate)) / rate
    return t, 30.0 * np.sin(2 * np.pi * 0.3 * t) * np.exp(-0.05 * t)


def test_a_rate_in_deg_per_s_mapped_as_rad_per_s_is_named_a_wrong_unit():
    t, numbers = roll_rate_in_deg_per_s()
    raw = RawSignal("p", t, numbers, "rad/s", "/ahrs/rates:roll_rate", "rad/s")
    with pytest.warns(FlightLogWarning) as caught:
        _, _, stats = align([raw])
    (message,) = [str(w.message) for w in caught]
    assert "beyond the physical bound of 10 rad/s dropped" in message
    assert ("its unit rad/s is probably wrong; the values fit deg/s (largest 28.8 deg/s = "
            "0.502 rad/s)") in message
    assert stats[0].unit_hint == "deg/s" and stats[0].out_of_range > 100


@pytest.mark.parametrize("spikes", [
    [300, 301, 302, 303, 304],  # a few, side by side
    list(range(100, 1900, 150)),  # 12, each alone
], ids=["a few", "isolated"])
def test_spikes_beyond_the_bound_are_not_a_wrong_unit(spikes):
    t, numbers = roll_rate_in_deg_per_s()
    values = np.deg2rad(numbers)  # the same roll rate, now in rad/s as mapped
    values[spikes] = 50.0  # 50 rad/s: in deg/s it would fit, but these are faults
    raw = RawSignal("p", t, values, "rad/s", "/ahrs/rates:roll_rate", "rad/s")
    with pytest.warns(FlightLogWarning, match=f"{len(spikes)} samples beyond") as caught:
        _, _, stats = align([raw])
    assert not any("probably wrong" in str(w.message) for w in caught)
    assert stats[0].out_of_range == len(spikes) and stats[0].unit_hint == ""


def test_constant_signal_is_kept_with_a_warning():
    raw = signal("theta0", 100, f=lambda t: 0.2 + 0 * t)
    with pytest.warns(FlightLogWarning, match="constant at 0.2"):
        _, aligned, _ = align([raw])
    assert_allclose(aligned["theta0"], 0.2)


def test_clock_jump_back_is_named():
    t = np.concatenate([np.arange(0, 5, 0.01), np.arange(3, 6, 0.01)])
    raw = RawSignal("a", t, np.sin(t), "", "a", "")
    with pytest.warns(FlightLogWarning, match="clock jumps back 1.99 s at 4.990 s"):
        align([raw])


def tone(name, hz, rate=200.0, duration=4.0):
    t = np.arange(int(round(duration * rate))) / rate
    return RawSignal(name, t, np.sin(2 * np.pi * hz * t), "1", name, "1")


def amplitude(time, values, hz):
    """Amplitude of the ``hz`` sine in ``values`` by least squares. [1]"""
    basis = np.column_stack([np.sin(2 * np.pi * hz * time), np.cos(2 * np.pi * hz * time)])
    coefficients, *_ = np.linalg.lstsq(basis, values, rcond=None)
    return float(np.hypot(*coefficients))


def test_a_tone_above_the_new_nyquist_frequency_is_filtered_not_aliased():
    # 35 Hz at 200 Hz onto 50 Hz: interpolated as it is, it would be a 15 Hz tone of amplitude 1
    slow = tone("slow", 3.0, rate=50.0)
    time, values, stats = align([tone("high", 35.0), tone("low", 2.0), slow], rate=50.0)
    assert np.isfinite(values["high"]).all() and np.isfinite(values["low"]).all()
    # measured 1.55e-3 of the 15 Hz alias over the record; 8.2e-4 at most 0.2 s from its ends
    # (the low-pass starts and ends at the record's ends: up to 0.087 at the very ends)
    assert amplitude(time, values["high"], 15.0) == pytest.approx(1.55e-3, rel=0.2)
    assert np.abs(values["high"][10:-10]).max() == pytest.approx(8.2e-4, rel=0.2)
    # 2 Hz passes: measured error 2.1e-4 at most (at the ends), amplitude 1 - 3e-7
    assert_allclose(values["low"], np.sin(2 * np.pi * 2.0 * time), atol=3e-4)
    assert amplitude(time, values["low"], 2.0) == pytest.approx(1.0, abs=1e-5)
    # a signal at the table's rate is not filtered: its samples, exactly
    assert_array_equal(values["slow"], slow.values)
    rows = {s.name: s for s in stats}
    assert (rows["high"].lowpass_hz, rows["low"].lowpass_hz, rows["slow"].lowpass_hz) == (
        20.0, 20.0, None)


def test_each_stretch_between_gaps_is_filtered_alone_and_nulls_stay():
    raw = tone("high", 35.0)
    keep = (raw.time < 1.5) | (raw.time >= 2.0)
    gapped = RawSignal("high", raw.time[keep], raw.values[keep], "1", "high", "1")
    time, values, stats = align([gapped], rate=50.0)
    inside = (time > 1.495 + 1e-9) & (time < 2.0 - 1e-9)
    assert np.isnan(values["high"][inside]).all() and np.isfinite(values["high"][~inside]).all()
    assert stats[0].gaps == 1 and stats[0].lowpass_hz == 20.0
    # each stretch has its own ends: 0.087 at most, as at a whole record's (0.38 if the filter
    # ran across the gap as though the samples were contiguous)
    assert np.abs(values["high"][~inside]).max() == pytest.approx(0.087, rel=0.05)


def test_the_report_names_the_low_passed_signals_and_their_cutoff(tmp_path):
    t = np.arange(800) / 200.0
    lines = ["time [s],p [rad/s],theta1c [deg]"]
    lines += [f"{a:.3f},{np.sin(2 * np.pi * 35.0 * a):.6g},{np.sin(a):.6g}" for a in t]
    path = tmp_path / "flight.csv"
    path.write_text("\n".join(lines) + "\n")
    report = ingest_report(load_flight(write_flight(read_flight(path, rate=50.0),
                                                     tmp_path / "flight.parquet")))
    assert {s.name: s.lowpass_hz for s in report.signals} == {"p": 20.0, "theta1c": 20.0}
    assert {s.name: s.lowpass_hz for s in ingest_report(read_flight(path)).signals} == {
        "p": None, "theta1c": None}
