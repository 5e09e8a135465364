"""CSV recordings: unit headers, maps, bad files, and the real ATTAS record."""

import numpy as np
import pytest
from fvsysid import ATTAS_AIL_RUD, ATTAS_CHANNELS, attas_to_csv, require
from numpy.testing import assert_allclose

from flightlog import (
    ChannelMapError,
    RecordingError,
    UnitError,
    ingest_report,
    load_channel_map,
    read_flight,
)
from flightlog.schema import unit_of


def write(path, text):
    path.write_text(text)
    return path


def test_unit_headers_need_no_map(tmp_path):
    path = write(tmp_path / "f.csv", "time [ms],p [deg/s],u [knot],alt [ft],note\n"
                 "0,10,100,1000,a\n10,20,100,1000,b\n20,30,100,1000,c\n")
    table = read_flight(path)
    frame = table.to_pandas()
    assert_allclose(frame["time"], [0.0, 0.01, 0.02])
    assert_allclose(frame["p"], np.deg2rad([10, 20, 30]))
    assert_allclose(frame["u"], 100 * 1852 / 3600)
    assert_allclose(frame["alt"], 304.8)
    assert (unit_of(table, "p"), unit_of(table, "alt")) == ("rad/s", "m")
    # the column without a unit is not ingested, and the report says so
    assert ingest_report(table).inventory["note"] == {"records": 3, "used": False}


def test_map_names_other_headers(tmp_path):
    path = write(tmp_path / "f.csv", "T,COLL,PRGX [deg/s]\n0,0,1\n0.5,50,2\n1.0,100,3\n")
    mapping = write(tmp_path / "m.toml", '[time]\ncolumn = "T"\nunit = "s"\n'
                    '[signals.theta0]\ncolumn = "COLL"\nunit = "percent"\n'
                    'scale = "0.16 deg/percent"\noffset = "2 deg"\n')
    frame = read_flight(path, mapping).to_pandas()
    assert_allclose(frame["theta0"], np.deg2rad([2, 10, 18]))
    assert "PRGX" in frame  # still read from its unit header


@pytest.mark.parametrize(("text", "error", "message"), [
    ("", RecordingError, "file is empty"),
    ("time [s],p [deg/s]\n", RecordingError, "no data rows"),
    ("p [deg/s],q [deg/s]\n1,2\n", RecordingError, "no time column"),
    ("time [s],p [deg/s]\n0,1\n1,2,3\n", RecordingError, "not a readable CSV"),
    ("time [s],p [deg/s]\n0,fast\n1,slow\n", RecordingError, "column 'p \\[deg/s\\]' holds"),
    ("time [s],p [blorp]\n0,1\n1,2\n", UnitError, "column 'p \\[blorp\\]'.*unknown unit"),
    ("time [s],p [m]\n0,1\n1,2\n", UnitError, "does not convert to rad/s"),
    ("time [s],p [deg/s],p [rad/s]\n0,1,2\n1,2,3\n", ChannelMapError, "more than one column"),
])
def test_bad_csv(tmp_path, text, error, message):
    path = write(tmp_path / "bad.csv", text)
    with pytest.raises(error, match=message) as caught:
        read_flight(path)
    assert str(path) in str(caught.value)


def test_binary_file_is_not_a_csv(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(RecordingError, match="bad.csv"):
        read_flight(path)


def test_mapped_column_missing(tmp_path):
    path = write(tmp_path / "f.csv", "time [s],P\n0,1\n1,2\n")
    mapping = write(tmp_path / "m.toml", '[signals.p]\ncolumn = "PRGX"\nunit = "deg/s"\n')
    with pytest.raises(ChannelMapError, match="column 'PRGX' not in file"):
        read_flight(path, load_channel_map(mapping))


def test_real_attas_record_degrees_become_radians(tmp_path):
    csv = tmp_path / "attas.csv"
    data = attas_to_csv(require(ATTAS_AIL_RUD), csv)
    table = read_flight(csv)
    frame = table.to_pandas()
    assert table.num_rows == data.shape[0] == 1502
    assert_allclose(np.diff(frame["time"]), 0.04, atol=1e-9)  # 25 Hz
    column = {name: i for i, (_, name, _) in enumerate(ATTAS_CHANNELS)}
    assert_allclose(frame["p"], np.deg2rad(data[:, column["PRGX"]]), rtol=1e-8)
    assert_allclose(frame["beta"], np.deg2rad(data[:, column["BECG"]]), rtol=1e-8)
    assert_allclose(frame["pdot"], np.deg2rad(data[:, column["PDOT"]]), rtol=1e-8)
    assert_allclose(frame["HQNH"], 0.3048 * data[:, column["HQNH"]], rtol=1e-8)
    assert_allclose(frame["N1T1L"], 0.01 * data[:, column["N1T1L"]], rtol=1e-8)
    assert unit_of(table, "rdot") == "rad/s^2" and unit_of(table, "PSTAT") == "Pa"
    # every one of the 44 channels besides time comes through; no aircraft, so no loads
    assert table.num_columns == 45
    report = ingest_report(table)
    assert all(row.nulls == 0 for row in report.signals)
    assert report.not_computed == ["X Y Z L M N: no aircraft given (--aircraft FILE or bo105)"]
    # a real bank-to-bank manoeuvre: roll rate peaks near 34 deg/s, that is 0.59 rad/s
    assert np.abs(frame["p"]).max() == pytest.approx(np.deg2rad(33.68), abs=0.01)
