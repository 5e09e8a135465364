"""Text exports nobody here wrote: the FVSysID ``.asc`` records as they come, and the per-topic
CSV files PX4's ``ulog2csv`` writes from the real ULog logs (shared/flight-data)."""

import contextlib
import io

import numpy as np
import pytest
from flight_checks import attitude_changes
from fvsysid import SHARED, require
from numpy.testing import assert_allclose

from flightlog import ChannelMapError, ingest_report, read_flight
from flightlog.channel_map import channel_map_from_dict
from flightlog.schema import table_metadata, unit_of

FVSYSID = SHARED / "flight-data" / "fvsysid"
ULOG = SHARED / "flight-data" / "ulog"
HFB_HEADER = FVSYSID / "hfb320_1_10_withHeader.asc"
HFB = FVSYSID / "hfb320_1_10.asc"
ATTAS = FVSYSID / "fAttasAilRud1.asc"
Y13 = FVSYSID / "y13aus_da1.asc"
FIXED_WING = ULOG / "px4_fixedwing_v6c_takeoff.ulg"
VTOL = ULOG / "px4_vtol_cubeorange_small.ulg"

# the ULog map of tests/test_readers_ulog.py: it reads the .ulg and its ulog2csv files alike
IMU = {
    **{name: {"topic": "sensor_combined", "field": f"gyro_rad[{i}]", "unit": "rad/s"}
       for i, name in enumerate("pqr")},
    **{name: {"topic": "sensor_combined", "field": f"accelerometer_m_s2[{i}]", "unit": "m/s^2"}
       for i, name in enumerate(("ax", "ay", "az"))},
    "attitude": {"topic": "vehicle_attitude", "field": "q", "attitude": "quaternion"},
}


def by_number(time_column, signals):
    """A map of a headerless record: ``{name: (column, unit)}``, columns counted from 1."""
    return channel_map_from_dict({
        "time": {"column": time_column, "unit": "s"},
        "signals": {name: {"column": c, "unit": u} for name, (c, u) in signals.items()}})


def test_hfb320_with_its_header_needs_no_map():
    # names over units (S RAD PA ... RAD/S2 M/S2), after two lines of text: 601 rows at 10 Hz
    table = read_flight(require(HFB_HEADER))
    report = ingest_report(table)
    assert (table.num_rows, report.rate_hz, report.duration_s) == (601, 10.0, 60.0)
    assert table.num_columns == 20  # T and its 19 variables
    assert [unit_of(table, c) for c in ("PDYN", "Q", "QDOT", "AZCG")] == [
        "Pa", "rad/s", "rad/s^2", "m/s^2"]
    source = table_metadata(table)["flightlog.source"]
    assert source["preamble"][1] == "19 Variables plus time, with 601 values each"
    frame = table.to_pandas()
    assert frame["PDYN"].iloc[0] == 4467.594 and frame["Q"].iloc[0] == -0.00344005
    # the same numbers as the copy without a header, mapped by column number
    plain = read_flight(require(HFB), by_number(1, {"q": (8, "RAD/S"), "theta": (7, "RAD"),
                                                    "ax": (10, "M/S2")})).to_pandas()
    assert plain["q"].tolist() == frame["Q"].tolist()
    assert plain["theta"].tolist() == frame["THE"].tolist()
    assert plain["ax"].tolist() == frame["AXCG"].tolist()


def test_hfb320_pitch_rate_integrates_to_the_pitch_attitude():
    # theta_dot = q cos(phi) - r sin(phi) (Padfield Eq. 3.56): over each 10 s of the 3-2-1-1 and
    # the pulse, the integrated rates give the recorded change of THE to 0.3 deg
    frame = read_flight(require(HFB_HEADER)).to_pandas()
    time, theta = frame["time"].to_numpy(), frame["THE"].to_numpy()
    rate = frame["Q"] * np.cos(frame["PHI"]) - frame["R"] * np.sin(frame["PHI"])
    changes = []
    for start in range(0, 60, 10):
        span = (time >= start) & (time <= start + 10)
        recorded = theta[span][-1] - theta[span][0]
        integrated = np.trapezoid(rate[span], time[span])
        assert abs(integrated - recorded) < np.radians(0.3), (start, recorded, integrated)
        changes.append(abs(recorded))
    assert max(changes) > np.radians(5)  # the pulse pitches the aircraft up by 5.4 deg


def test_attas_record_as_it_comes_mapped_by_column_number():
    # README.txt's channel list: 1 T [s], 7-9 PRGX QRGY RRGZ [DEG/S], 10-12 PHI THE PSI [DEG]
    mapping = by_number(1, {"p": (7, "DEG/S"), "q": (8, "DEG/S"), "r": (9, "DEG/S"),
                            "phi": (10, "DEG"), "theta": (11, "DEG"), "psi": (12, "DEG"),
                            "HQNH": (16, "FT")})
    table = read_flight(require(ATTAS), mapping)
    report = ingest_report(table)
    assert (table.num_rows, report.rate_hz) == (1502, 25.0)
    assert report.duration_s == pytest.approx(60.04, abs=1e-9)
    data = np.loadtxt(ATTAS)
    frame = table.to_pandas()
    assert_allclose(frame["p"], np.deg2rad(data[:, 6]), rtol=1e-15)
    assert_allclose(frame["HQNH"], 0.3048 * data[:, 15], rtol=1e-15)
    assert report.inventory["column 45"] == {"records": 1502, "used": False}
    # the bank-to-bank: roll rate and attitude integrate to the recorded bank changes
    changes = attitude_changes(frame, np.arange(0.0, 56.0, 4.0), 4.0)
    roll = changes[changes["angle"] == "phi"]
    assert ((roll["integrated"] - roll["recorded"]).abs() < np.radians(1.5)).all()
    assert roll["recorded"].abs().max() > np.radians(20)


def test_simulated_record_starting_at_102_s():
    table = read_flight(require(Y13), by_number(1, {"p": (4, "rad/s")}))
    report = ingest_report(table)
    assert (table.num_rows, report.rate_hz, report.duration_s) == (321, 20.0, 16.0)
    assert table["time"][0].as_py() == 0.0  # the file's 102.00 s


@pytest.fixture(scope="module")
def ulog2csv(tmp_path_factory):
    """The per-topic CSV files of a ULog log, as ``ulog2csv`` writes them (``<log>_<topic>_
    <instance>.csv``), in a folder of their own."""
    from pyulog.ulog2csv import convert_ulog2csv

    def convert(log, delimiter=","):
        folder = tmp_path_factory.mktemp(f"{log.stem}_{ord(delimiter)}")
        with contextlib.redirect_stdout(io.StringIO()):  # it prints each file it writes
            convert_ulog2csv(str(require(log)), None, str(folder), delimiter, None, None)
        return folder

    return convert


@pytest.mark.parametrize("delimiter", [",", ";"])
def test_ulog2csv_files_read_with_the_ulog_map_give_the_ulog_table(ulog2csv, delimiter):
    folder = ulog2csv(FIXED_WING, delimiter)
    mapping = channel_map_from_dict({"signals": IMU})
    from_log = read_flight(FIXED_WING, mapping)
    # any one file of the flight will do: the map's topics name the others
    from_csv = read_flight(folder / f"{FIXED_WING.stem}_cpuload_0.csv", mapping)
    assert from_csv.column_names == from_log.column_names
    assert from_csv["time"].to_pylist() == from_log["time"].to_pylist()
    for name in from_log.column_names[1:]:  # ulog2csv writes float32 samples in their
        assert_allclose(from_csv[name].to_numpy(), from_log[name].to_numpy(),  # shortest form
                        rtol=1e-6, atol=1e-6, err_msg=name)
    assert (table_metadata(from_csv)["flightlog.start_time"]
            == table_metadata(from_log)["flightlog.start_time"])  # from the GPS file's UTC
    report = ingest_report(from_csv)
    assert report.inventory["sensor_combined"] == {"records": 1297, "used": True}
    assert report.inventory["estimator_attitude[1]"]["used"] is False
    assert len(report.inventory) == 95  # every file of the log, used or not
    rates = {row.name: row.source_rate_hz for row in report.signals}
    assert rates["p"] == pytest.approx(200, rel=0.01)
    assert rates["phi"] == pytest.approx(20, rel=0.01)


def test_ulog2csv_gyro_rates_integrate_to_the_recorded_attitude_change(ulog2csv):
    folder = ulog2csv(FIXED_WING)
    table = read_flight(folder / f"{FIXED_WING.stem}_sensor_combined_0.csv",
                        channel_map_from_dict({"signals": IMU}))
    frame = table.to_pandas().dropna(subset=["p", "phi"])
    changes = attitude_changes(frame, np.arange(0.7, 2.2, 0.5), 0.5)
    error = (changes["integrated"] - changes["recorded"]).abs()
    assert (error < np.radians(1.5)).all(), changes[error >= np.radians(1.5)]
    assert changes["recorded"].abs().max() > np.radians(35)


def test_ulog2csv_gravity_in_the_specific_force_on_the_ground(ulog2csv):
    folder = ulog2csv(VTOL)
    frame = read_flight(folder / f"{VTOL.stem}_sensor_combined_0.csv",
                        channel_map_from_dict({"signals": IMU})).to_pandas()
    force = np.sqrt(frame["ax"] ** 2 + frame["ay"] ** 2 + frame["az"] ** 2)
    assert_allclose(force.mean(), 9.81, rtol=0.03)  # a real, biased IMU at rest


@pytest.mark.parametrize(("signals", "time", "message"), [
    ({"p": {"topic": "wind_tunnel", "field": "x", "unit": "rad/s"}}, {},
     "no CSV file for mapped topic.*: \\*_wind_tunnel_0.csv"),
    ({"p": {"topic": "sensor_combined", "instance": 3, "field": "gyro_rad[0]", "unit": "rad/s"}},
     {}, "no CSV file.*: \\*_sensor_combined_3.csv"),
    ({"p": {"topic": "sensor_combined", "field": "gyro[0]", "unit": "rad/s"}}, {},
     "sensor_combined_0.csv: field 'gyro\\[0\\]' \\(signal p\\) not in file"),
    ({"p": {"topic": "sensor_combined", "field": "gyro_rad[0]", "unit": "rad/s"},
      "q": {"column": "gyro_rad[1]", "unit": "rad/s"}}, {}, "signal q names a column"),
    ({"p": {"topic": "sensor_combined", "field": "gyro_rad[0]", "unit": "rad/s"}},
     {"source": "time_boot"}, "time column 'time_boot' not in file"),
])
def test_map_that_does_not_fit_the_files(ulog2csv, signals, time, message):
    folder = ulog2csv(FIXED_WING)
    path = folder / f"{FIXED_WING.stem}_sensor_combined_0.csv"
    with pytest.raises(ChannelMapError, match=message) as caught:
        read_flight(path, channel_map_from_dict({"signals": signals, "time": time}))
    assert str(folder) in str(caught.value) and "\n" not in str(caught.value)
