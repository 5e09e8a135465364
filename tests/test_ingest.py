"""A logger's recording end to end: six topics at 50-200 Hz in degrees, knots and deg/s^2, with
sensor noise, through the channel map to a flight table with forces and moments."""

import numpy as np
import pyarrow as pa
import pytest
from numpy.testing import assert_allclose

from flightlog import (
    FlightLogWarning,
    ingest_report,
    load_aircraft,
    load_flight,
    read_flight,
    write_flight,
)
from flightlog.mcap_writer import LOGGER_TOPICS, write_mcap
from flightlog.schema import CANONICAL, table_metadata, unit_of

# noise of each sensor, in the unit it records in
NOISE = {"deg/s": 0.05, "deg": 0.02, "knot": 0.1, "m/s^2": 0.02, "deg/s^2": 0.5}
TO_SI = {"deg/s": np.pi / 180, "deg": np.pi / 180, "knot": 1852 / 3600, "m/s^2": 1.0,
         "deg/s^2": np.pi / 180}


def flight_truth(t):
    """A smooth 80 kt flight with a few degrees of attitude motion, in SI."""
    signals = {}
    for i, name in enumerate(["p", "q", "r", "phi", "theta", "psi", "theta0", "theta1s",
                              "theta1c", "theta0tr"]):
        omega = 2 * np.pi * (0.15 + 0.05 * i)
        signals[name] = 0.05 * np.sin(omega * t + i) + 0.01 * i
    for i, (name, mean) in enumerate([("u", 41.0), ("v", 0.5), ("w", 2.0)]):
        signals[name] = mean + 0.8 * np.sin(2 * np.pi * 0.1 * (i + 1) * t)
    for i, (name, mean) in enumerate([("ax", 0.2), ("ay", 0.1), ("az", -9.81)]):
        signals[name] = mean + 0.5 * np.sin(2 * np.pi * 0.3 * (i + 1) * t + i)
    for name, rate in (("pdot", "p"), ("qdot", "q"), ("rdot", "r")):
        i = ["p", "q", "r"].index(rate)
        omega = 2 * np.pi * (0.15 + 0.05 * i)
        signals[name] = 0.05 * omega * np.cos(omega * t + i)
    return signals


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    rng = np.random.default_rng(7)
    folder = tmp_path_factory.mktemp("logger")
    t = np.arange(0, 30, 0.001)
    truth = flight_truth(t)
    noisy = {}
    for topic in LOGGER_TOPICS:
        for signal, unit in topic.fields.values():
            # noise drawn per message at the topic's rate, held between messages
            held = rng.normal(0, NOISE[unit] * TO_SI[unit], int(30 * topic.rate_hz) + 1)
            noisy[signal] = truth[signal] + held[np.minimum((t * topic.rate_hz).round(),
                                                            held.size - 1).astype(int)]
    path = folder / "flight.mcap"
    map_path = write_mcap(t, noisy, path)
    return path, map_path, truth, t


def test_six_topics_ingest_to_canonical_signals_within_noise(recording):
    path, map_path, truth, t = recording
    table = read_flight(path, map_path)
    frame = table.to_pandas()
    assert_allclose(np.diff(frame["time"]), 0.005, atol=1e-12)  # the 200 Hz topics set the base
    for topic in LOGGER_TOPICS:
        for signal, unit in topic.fields.values():
            values = frame[signal].to_numpy()
            valid = np.isfinite(values)
            expected = np.interp(frame["time"][valid], t, truth[signal])
            residual = values[valid] - expected
            sigma = NOISE[unit] * TO_SI[unit]
            assert unit_of(table, signal) == CANONICAL[signal].unit
            assert np.abs(residual).max() < 5 * sigma, signal
            assert np.sqrt(np.mean(residual**2)) < 1.1 * sigma, signal
            assert abs(residual.mean()) < 0.1 * sigma, signal
            assert valid.sum() >= frame.shape[0] - 200 / topic.rate_hz  # only the tail is null


def test_forces_and_moments_are_mass_times_acceleration_and_euler(recording):
    path, map_path, truth, t = recording
    table = read_flight(path, map_path)
    frame = table.to_pandas()
    bo105 = load_aircraft("bo105")
    m, Ixx, Iyy, Izz, Ixz = bo105.mass, bo105.Ixx, bo105.Iyy, bo105.Izz, bo105.Ixz
    for force, accel in (("X", "ax"), ("Y", "ay"), ("Z", "az")):
        assert_allclose(frame[force], m * frame[accel], rtol=1e-12)
    p, q, r = frame["p"], frame["q"], frame["r"]
    pdot, qdot, rdot = frame["pdot"], frame["qdot"], frame["rdot"]
    assert_allclose(frame["L"], Ixx * pdot - Ixz * (rdot + p * q) + (Izz - Iyy) * q * r,
                    rtol=1e-9, atol=1e-9)
    assert_allclose(frame["M"], Iyy * qdot + (Ixx - Izz) * p * r + Ixz * (p**2 - r**2),
                    rtol=1e-9, atol=1e-9)
    assert_allclose(frame["N"], Izz * rdot - Ixz * (pdot - q * r) + (Iyy - Ixx) * p * q,
                    rtol=1e-9, atol=1e-9)
    # and against the true motion, within what the sensor noise makes of them
    valid = frame["L"].notna()
    true_pdot = np.interp(frame["time"][valid], t, truth["pdot"])
    true_rdot = np.interp(frame["time"][valid], t, truth["rdot"])
    sigma = 0.5 * np.pi / 180 * np.hypot(Ixx, Ixz)
    residual = frame["L"][valid] - (Ixx * true_pdot - Ixz * true_rdot)
    assert np.abs(residual).max() < 5 * sigma
    derived = {k: v for k, v in ingest_report(table).derived.items()}
    assert set(derived) == {"X", "Y", "Z", "L", "M", "N"}
    assert table.schema.field("M").metadata[b"derived"].startswith(b"Euler")


def test_angular_accelerations_derived_when_not_recorded(recording, tmp_path):
    path, map_path, truth, t = recording
    text = map_path.read_text().split("[signals.pdot]")[0]
    reduced = tmp_path / "no_pdot.map.toml"
    reduced.write_text(text)
    table = read_flight(path, reduced)
    frame = table.to_pandas()
    assert table.schema.field("qdot").metadata[b"derived"].startswith(b"d/dt of q")
    interior = frame["qdot"].notna() & frame["time"].between(0.1, 29.8)
    true_qdot = np.interp(frame["time"][interior], t, truth["qdot"])
    # white rate noise of 0.05 deg/s at 100 Hz through a 0.1 s least-squares slope (11 source
    # samples): noise gain sqrt(12 / (n (n^2 - 1))) / h = 9.5 /s, so 0.48 deg/s^2 rms
    n, h = 11, 0.01
    expected_rms = np.deg2rad(NOISE["deg/s"]) * np.sqrt(12 / (n * (n**2 - 1))) / h
    residual = frame["qdot"][interior] - true_qdot
    assert 0.7 * expected_rms < np.sqrt(np.mean(residual**2)) < 1.3 * expected_rms


@pytest.mark.parametrize("suffix", [".parquet", ".arrow"])
def test_written_table_keeps_units_and_provenance(recording, tmp_path, suffix):
    path, map_path, _, _ = recording
    table = read_flight(path, map_path)
    out = write_flight(table, tmp_path / f"flight{suffix}")
    back = load_flight(out)
    assert back.equals(table)
    assert unit_of(back, "p") == "rad/s" and unit_of(back, "N") == "N m"
    metadata = table_metadata(back)
    assert metadata["flightlog.aircraft"]["mass"] == 2200.0
    assert metadata["flightlog.source"]["format"] == "mcap"
    assert metadata["flightlog.channel_map"]["signals"]["u"]["unit"] == "knot"
    assert metadata["flightlog.ingest_report"]["rows"] == table.num_rows
    assert metadata["flightlog.start_time"]["unix_ns"] == 1_700_000_000 * 10**9
    assert back.to_pandas().shape == (table.num_rows, table.num_columns)


def test_no_aircraft_no_loads(recording, tmp_path):
    path, map_path, _, _ = recording
    text = map_path.read_text().replace('aircraft = "bo105"', "")
    bare = tmp_path / "bare.map.toml"
    bare.write_text(text)
    table = read_flight(path, bare)
    assert not {"X", "L"} & set(table.column_names)
    assert read_flight(path, bare, aircraft="bo105").column("X").null_count < 10


def test_columns_are_float64_with_unit_and_description(recording):
    table = read_flight(*recording[:2])
    for field in table.schema:
        assert field.type == pa.float64()
        assert field.metadata[b"unit"] and field.metadata[b"description"]


def csv_with_roll_rate(path, numbers, unit):
    t = np.arange(numbers.size) / 100.0
    lines = [f"time [s],p [{unit}],theta1c [deg]"]
    lines += [f"{a:.2f},{b:.6g},{np.sin(a):.6g}" for a, b in zip(t, numbers, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def rendered(report):
    from io import StringIO

    from rich.console import Console

    stream = StringIO()
    report.render(Console(file=stream, width=200))
    return stream.getvalue()


def test_a_rate_recorded_in_deg_per_s_but_mapped_as_rad_per_s_is_reported(tmp_path):
    t = np.arange(2000) / 100.0
    in_deg_per_s = 30.0 * np.sin(2 * np.pi * 0.3 * t)  # a 30 deg/s roll, labelled rad/s
    path = csv_with_roll_rate(tmp_path / "flight.csv", in_deg_per_s, "rad/s")
    with pytest.warns(FlightLogWarning, match="unit rad/s is probably wrong; the values fit "
                                              r"deg/s \(largest 30 deg/s = 0.524 rad/s\)"):
        table = read_flight(path)
    # the hint is in the report stored with the table
    report = ingest_report(load_flight(write_flight(table, tmp_path / "flight.parquet")))
    (row,) = [s for s in report.signals if s.name == "p"]
    assert row.unit_hint == "deg/s" and row.out_of_range > 1000
    assert any("probably wrong; the values fit deg/s" in line for line in report.warnings)
    assert "out of range (unit probably deg/s)" in rendered(report)


def test_a_few_spikes_beyond_the_bound_are_not_called_a_wrong_unit(tmp_path):
    t = np.arange(2000) / 100.0
    in_rad_per_s = np.deg2rad(30.0) * np.sin(2 * np.pi * 0.3 * t)
    in_rad_per_s[[500, 900, 1500]] = 40.0  # sensor faults
    path = csv_with_roll_rate(tmp_path / "flight.csv", in_rad_per_s, "rad/s")
    with pytest.warns(FlightLogWarning, match="3 samples beyond the physical bound") as caught:
        report = ingest_report(read_flight(path))
    assert not any("probably wrong" in str(w.message) for w in caught)
    assert "3 out of range" in rendered(report) and "unit probably" not in rendered(report)
