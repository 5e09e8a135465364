"""MATLAB .mat recordings: the FVSysID ATTAS records and the TREX 550 helicopter in
shared/flight-data, v7.3 (HDF5) files, and bad maps."""

import h5py
import numpy as np
import pytest
import scipy.io
from flight_checks import attitude_changes
from fvsysid import SHARED, require
from numpy.testing import assert_allclose, assert_array_equal

from flightlog import ChannelMapError, RecordingError, ingest_report, read_flight
from flightlog.channel_map import channel_map_from_dict
from flightlog.readers.matlab import read_matlab

FVSYSID = SHARED / "flight-data" / "fvsysid"
AIL_RUD = FVSYSID / "fAttasAilRud1.mat"
ELEVATOR = FVSYSID / "fAttasElv1.mat"
HELICOPTER = SHARED / "flight-data" / "helicopter" / "trex550_io_100hz.mat"

# fvsysid/README.txt, "Test aircraft ATTAS": channel number, name, unit
ATTAS = {"ax": (2, "m/s^2"), "ay": (3, "m/s^2"), "az": (4, "m/s^2"), "p": (7, "deg/s"),
         "q": (8, "deg/s"), "r": (9, "deg/s"), "phi": (10, "deg"), "theta": (11, "deg"),
         "psi": (12, "deg"), "VTAS": (15, "m/s"), "HQNH": (16, "ft"), "DAIL_L": (28, "deg")}


def attas_map(variable):
    return channel_map_from_dict({
        "time": {"variable": variable, "column": 1, "unit": "s"},
        "signals": {name: {"variable": variable, "column": column, "unit": unit}
                    for name, (column, unit) in ATTAS.items()}})


def test_specific_force_is_one_g_in_flight():
    frame = read_flight(require(AIL_RUD), attas_map("fAttasAilRud1")).to_pandas().dropna()
    force = np.sqrt(frame["ax"] ** 2 + frame["ay"] ** 2 + frame["az"] ** 2)
    assert_allclose(force.mean(), 9.81, rtol=0.01)  # bank-to-bank and rudder: near 1 g
    assert frame["az"].mean() < -9.0  # z down: the specific force of lift points up


def test_gyro_rates_integrate_to_the_recorded_attitude_change():
    # Euler rates from p q r and the attitude, integrated over 4 s, against the recorded
    # change (Padfield Eq. 3.56), through the aileron input (+-30 deg of bank) and the rudder
    frame = read_flight(require(AIL_RUD), attas_map("fAttasAilRud1")).to_pandas().dropna()
    starts = (*np.arange(2.0, 30.0, 4.0), *np.arange(62.0, 86.0, 4.0))
    changes = attitude_changes(frame, starts, 4.0)
    error = (changes["integrated"] - changes["recorded"]).abs()
    assert (error < np.radians(1.5)).all(), changes[error >= np.radians(1.5)]
    assert changes["recorded"].abs().max() > np.radians(25)


def test_rates_duration_and_the_joined_records_as_the_files_say():
    report = ingest_report(read_flight(require(AIL_RUD), attas_map("fAttasAilRud1")))
    row = report.signals[0]
    assert row.source_rate_hz == pytest.approx(25)
    assert row.samples_in == 1502
    # two 30 s records joined: the time column jumps by 30.08 s, a gap in the report
    assert (row.gaps, row.gap_seconds) == (1, pytest.approx(30.08))
    assert report.duration_s == pytest.approx(90.08)
    assert report.inventory["fAttasAilRud1"] == {"records": 1502, "used": True,
                                                 "shape": [1502, 45]}
    report = ingest_report(read_flight(require(ELEVATOR), attas_map("fAttasElv1")))
    assert (report.signals[0].samples_in, report.signals[0].gaps) == (626, 0)
    assert report.duration_s == pytest.approx(25.0)


def test_the_mat_record_is_the_asc_record():
    # fAttasAilRud1.asc is the same record with a continuous time axis
    recording = read_matlab(require(AIL_RUD), attas_map("fAttasAilRud1"))
    text = np.loadtxt(require(FVSYSID / "fAttasAilRud1.asc"))
    for signal in recording.signals:
        column, unit = ATTAS[signal.name]
        expected = text[:, column - 1]
        if unit.startswith("deg"):
            expected = np.radians(expected)
        elif unit == "ft":
            expected = expected * 0.3048
        assert_allclose(signal.values, expected, rtol=1e-12, err_msg=signal.name)


def test_named_variables_of_the_helicopter_record():
    mapping = channel_map_from_dict({
        "time": {"column": "t"},
        "signals": {"lateral": {"variable": "inr", "column": 1, "unit": "1"},
                    "collective": {"variable": "inr", "column": 4, "unit": "1"},
                    "out1": {"variable": "outr", "column": 1, "unit": "1"}}})
    table = read_flight(require(HELICOPTER), mapping)
    report = ingest_report(table)
    assert report.rate_hz == pytest.approx(100)
    assert report.duration_s == pytest.approx(85.89)  # "86 s at 100 Hz"
    data = scipy.io.loadmat(HELICOPTER)
    assert_array_equal(table.column("collective").to_numpy(), data["inr"][:, 3])
    assert not report.inventory["ga"]["used"] and report.inventory["t"]["used"]


def test_time_variable_found_by_name(tmp_path):
    path = tmp_path / "flight.mat"
    scipy.io.savemat(path, {"t": np.arange(5) * 0.1 + 3.0, "p": np.arange(5.0)})
    mapping = channel_map_from_dict({"signals": {"p": {"column": "p", "unit": "deg/s"}}})
    frame = read_flight(path, mapping).to_pandas()
    assert_allclose(frame["time"], np.arange(5) * 0.1, atol=1e-12)
    assert_allclose(frame["p"], np.radians(np.arange(5.0)))


def write_v73(path, variables):
    """A v7.3 MAT-file as MATLAB writes one: HDF5, arrays column-major (so transposed),
    a MATLAB_class on each, structs as groups."""
    with h5py.File(path, "w", userblock_size=512) as file:
        for name, value in variables.items():
            if isinstance(value, dict):
                group = file.create_group(name)
                group.attrs["MATLAB_class"] = np.bytes_("struct")
                for field, array in value.items():
                    group.create_dataset(field, data=np.atleast_2d(array).T)
                continue
            if isinstance(value, str):
                dataset = file.create_dataset(name, data=np.frombuffer(value.encode(), np.uint8)
                                              .astype(np.uint16)[:, None])
                dataset.attrs["MATLAB_class"] = np.bytes_("char")
                continue
            dataset = file.create_dataset(name, data=np.atleast_2d(value).T)
            dataset.attrs["MATLAB_class"] = np.bytes_("double")


def test_a_v73_file_reads_as_its_v5_twin(tmp_path):
    matrix = np.column_stack([np.arange(50) * 0.04, np.sin(np.arange(50) * 0.1),
                              np.cos(np.arange(50) * 0.1)])
    variables = {"data": matrix, "flight": {"p": matrix[:, 1]}, "pilot": "J. Doe"}
    write_v73(tmp_path / "new.mat", variables)
    scipy.io.savemat(tmp_path / "old.mat", variables)
    mapping = channel_map_from_dict({
        "time": {"variable": "data", "column": 1},
        "signals": {"q": {"variable": "data", "column": 3, "unit": "deg/s"},
                    "p": {"column": "flight.p", "unit": "deg/s"}}})
    new = read_flight(tmp_path / "new.mat", mapping).to_pandas()
    old = read_flight(tmp_path / "old.mat", mapping).to_pandas()
    assert_array_equal(new.to_numpy(), old.to_numpy())
    assert_allclose(new["q"], np.radians(matrix[:, 2]))
    assert_allclose(new["p"], np.radians(matrix[:, 1]))


@pytest.mark.parametrize(("signal", "message"), [
    ({"variable": "fAttas", "column": 7}, r"variable 'fAttas' not in file \(it has: "
                                          r"fAttasAilRud1 \(1502 x 45\)\)"),
    ({"variable": "fAttasAilRud1", "column": 46}, "fAttasAilRud1 has 45 column"),
    ({"column": "fAttasAilRud1"}, "is a 1502 x 45 matrix: give variable and column = N"),
    ({"column": "PRGX"}, "variable 'PRGX' not in file"),
])
def test_map_that_does_not_fit_the_file(signal, message):
    mapping = channel_map_from_dict({"time": {"column": 1},
                                     "signals": {"p": {**signal, "unit": "deg/s"}}})
    with pytest.raises(ChannelMapError, match=message) as caught:
        read_flight(require(AIL_RUD), mapping)
    assert str(AIL_RUD) in str(caught.value)


def test_column_numbers_count_from_one():
    with pytest.raises(ChannelMapError, match="count from 1"):
        channel_map_from_dict({"signals": {"p": {"variable": "m", "column": 0, "unit": "deg/s"}}})


def test_bad_files(tmp_path):
    mapping = channel_map_from_dict({"signals": {"p": {"column": 2, "unit": "deg/s"}}})
    garbage = tmp_path / "bad.mat"
    garbage.write_bytes(b"\x01\x02" * 200)
    with pytest.raises(RecordingError, match="bad.mat: not a readable MAT-file"):
        read_flight(garbage, mapping)
    two = tmp_path / "two.mat"
    scipy.io.savemat(two, {"a": np.ones((5, 3)), "b": np.ones((5, 3))})
    with pytest.raises(RecordingError, match="two.mat: no time"):
        read_flight(two, mapping)
    timed = tmp_path / "timed.mat"
    scipy.io.savemat(timed, {"t": np.arange(5.0), "a": np.ones((5, 3)), "b": np.ones((4, 3))})
    with pytest.raises(ChannelMapError, match="column 2 of which matrix"):
        read_flight(timed, mapping)
    short = channel_map_from_dict({"signals": {"p": {"variable": "b", "column": 2,
                                                     "unit": "deg/s"}}})
    with pytest.raises(ChannelMapError, match=r"b\(:, 2\) \(signal p\) has 4 samples, time t 5"):
        read_flight(timed, short)
