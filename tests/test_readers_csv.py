"""CSV recordings: unit headers, maps, bad files, and the real ATTAS record."""

import numpy as np
import pytest
from fvsysid import ATTAS_AIL_RUD, ATTAS_CHANNELS, attas_to_csv, require
from numpy.testing import assert_allclose
from rich.console import Console

from flightlog import (
    ChannelMapError,
    RecordingError,
    UnitError,
    ingest_report,
    load_channel_map,
    read_flight,
)
from flightlog.channel_map import channel_map_from_dict
from flightlog.errors import FlightLogWarning
from flightlog.schema import table_metadata, unit_of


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


# --- the layouts real tools write --------------------------------------------------------------

ROWS = [(0.0, 1.25, 100.5), (0.02, -2.75, 120.25), (0.04, 3.5e-1, 140.0)]  # time, p, u


def layout(delimiter, decimal=".", align=False):
    """The three ROWS as ``time [s]``, ``p [deg/s]``, ``u [KTAS]`` in one layout."""
    lines = [["time [s]", "p [deg/s]", "u [KTAS]"]] + [
        [f"{v:g}".replace(".", decimal) for v in row] for row in ROWS]
    if align:  # columns padded to a width, as fixed-format writers do
        return "".join("".join(f"{field:>14}" for field in line) + "\n" for line in lines)
    return "".join(delimiter.join(line) + "\n" for line in lines)


@pytest.mark.parametrize(("text", "described"), [
    (layout(","), "comma-separated, decimal point, a header line"),
    (layout(";"), "semicolon-separated, decimal point, a header line"),
    (layout("\t"), "tab-separated, decimal point, a header line"),
    (layout(";", ","), "semicolon-separated, decimal comma, a header line"),
    (layout("\t", ","), "tab-separated, decimal comma, a header line"),
    (layout(" ", ",", align=True), "blank-separated, decimal comma, a header line"),
    (layout(" ", align=True), "blank-separated, decimal point, a header line"),
])
def test_delimiter_and_decimal_mark_are_sniffed(tmp_path, text, described):
    table = read_flight(write(tmp_path / "f.csv", text))
    frame = table.to_pandas()
    # exactly the numbers written, whatever the layout; KTAS is knots: 1852/3600 m/s
    assert frame["time"].tolist() == [0.0, 0.02, 0.04]
    assert frame["p"].tolist() == np.deg2rad([1.25, -2.75, 0.35]).tolist()
    assert_allclose(frame["u"], np.array([100.5, 120.25, 140.0]) * 1852 / 3600, rtol=1e-12,
                    atol=1e-9)
    assert table_metadata(table)["flightlog.source"]["layout"] == described


@pytest.mark.parametrize(("unit", "si", "factor"), [
    ("DEG", "rad", np.pi / 180), ("KTAS", "m/s", 1852 / 3600), ("KIAS", "m/s", 1852 / 3600),
    ("FT", "m", 0.3048), ("DEG/S2", "rad/s^2", np.pi / 180), ("M/S**2", "m/s^2", 1.0),
    ("S", "s", 1.0), ("HPA", "Pa", 100.0), ("Kg/m3", "kg/m^3", 1.0), ("FPM", "m/s", 0.00508),
])
def test_unit_spellings_of_real_exports(tmp_path, unit, si, factor):
    path = write(tmp_path / "f.csv", f"time [s],x [{unit}]\n0,1.5\n1,-40\n")
    table = read_flight(path)
    assert unit_of(table, "x") == si
    assert_allclose(table["x"].to_numpy(), np.array([1.5, -40]) * factor, rtol=1e-12)


def test_unit_words_in_capitals_are_not_pint_symbols(tmp_path):
    # pint alone reads S as siemens and M/S as molar per siemens; a time in S is seconds
    path = write(tmp_path / "f.csv", "T [S],V [M/S]\n0,50\n0.5,51\n1,52\n")
    table = read_flight(path)
    assert table["time"].to_pylist() == [0.0, 0.5, 1.0]
    assert unit_of(table, "V") == "m/s"
    # MS is not guessed (millisecond? m/s? pint's megasiemens): unknown, so it passes through
    path = write(tmp_path / "g.csv", "time [s],V [MS]\n0,50\n1,52\n")
    with pytest.warns(FlightLogWarning, match="unknown unit 'MS'"):
        assert unit_of(read_flight(path), "V") == "MS"


def test_names_line_over_units_line_after_a_preamble(tmp_path):
    # the FVSysID header: free text, a blank line, names, units, a blank line, then the data
    text = ("Date file: flight_10.cdf\n2 Variables plus time, with 3 values each\n\n"
            "      T      Q     VTAS\n      S  DEG/S      KTAS\n\n"
            "    0.0    1.0    100.0\n    0.1   -2.0    101.5\n    0.2    0.5    103.0\n")
    table = read_flight(write(tmp_path / "f.asc", text))
    frame = table.to_pandas()
    assert frame["time"].tolist() == [0.0, 0.1, 0.2]
    assert_allclose(frame["Q"], np.deg2rad([1.0, -2.0, 0.5]), rtol=1e-15)
    assert_allclose(frame["VTAS"], np.array([100.0, 101.5, 103.0]) * 1852 / 3600, rtol=1e-12)
    source = table_metadata(table)["flightlog.source"]
    assert source["preamble"] == ["Date file: flight_10.cdf",
                                  "2 Variables plus time, with 3 values each"]
    assert source["layout"] == "blank-separated, decimal point, names and units lines"


def test_iso_8601_time_column_gives_rate_and_absolute_start(tmp_path):
    stamps = [f"2024-05-01T12:00:{i * 0.02:06.3f}+02:00" for i in range(250)]
    text = "utc,p [deg/s]\n" + "".join(f"{s},{i}\n" for i, s in enumerate(stamps))
    table = read_flight(write(tmp_path / "f.csv", text))
    report = ingest_report(table)
    assert report.rate_hz == pytest.approx(50.0, rel=1e-12)
    assert report.duration_s == pytest.approx(4.98, abs=1e-12)
    assert_allclose(np.diff(table["time"].to_numpy()), 0.02, atol=1e-12)
    start = table_metadata(table)["flightlog.start_time"]
    assert start["iso"] == "2024-05-01T10:00:00+00:00"  # the offset taken into account
    assert start["unix_ns"] == 1_714_557_600 * 10**9
    assert report.inventory["utc"]["used"]


def test_iso_time_without_a_zone_is_read_as_utc_and_said(tmp_path):
    path = write(tmp_path / "f.csv", "Time;p [deg/s]\n2024-05-01 12:00:00.5;1,5\n"
                 "2024-05-01 12:00:01.0;2,5\n2024-05-01 12:00:01.5;3,5\n")
    with pytest.warns(FlightLogWarning, match="no time zone: read as UTC"):
        table = read_flight(path)
    assert table["time"].to_pylist() == [0.0, 0.5, 1.0]
    assert table["p"].to_numpy().tolist() == np.deg2rad([1.5, 2.5, 3.5]).tolist()
    assert table_metadata(table)["flightlog.start_time"]["iso"] == (
        "2024-05-01T12:00:00.500000+00:00")
    assert any("no time zone" in w for w in ingest_report(table).warnings)


def test_unknown_unit_passes_through_with_a_warning(tmp_path):
    path = write(tmp_path / "f.csv", "time [s],p [deg/s],EGT [degR_x]\n0,1,600\n1,2,610.5\n")
    with pytest.warns(FlightLogWarning, match="'EGT \\[degR_x\\]': unknown unit"):
        table = read_flight(path)
    assert table["EGT"].to_pylist() == [600.0, 610.5]  # unconverted
    assert unit_of(table, "EGT") == "degR_x"
    report = ingest_report(table)
    assert report.inventory["EGT [degR_x]"]["used"]
    assert [w for w in report.warnings if "passed through unconverted as EGT" in w]
    assert_allclose(table["p"].to_numpy(), np.deg2rad([1, 2]))
    console = Console(record=True, width=200)
    report.render(console)  # brackets in names are text, not markup
    assert "unconverted as EGT [degR_x]" in console.export_text()


def test_units_in_parentheses_where_they_are_units(tmp_path):
    path = write(tmp_path / "f.csv", "Time (s),Altitude (FT),Fuel (left),IAS (KIAS)\n"
                 "0,1000,50,100\n0.5,1010,49,101\n")
    table = read_flight(path)
    assert table["time"].to_pylist() == [0.0, 0.5]
    assert_allclose(table["Altitude"].to_numpy(), [304.8, 307.848], rtol=1e-12)
    assert_allclose(table["IAS"].to_numpy(), np.array([100, 101]) * 1852 / 3600, rtol=1e-12)
    # "left" is no unit: a name without one, not ingested, and the report says so
    assert ingest_report(table).inventory["Fuel (left)"] == {"records": 2, "used": False}


def test_an_index_in_brackets_is_a_name_not_a_unit(tmp_path):
    path = write(tmp_path / "f.csv", "time [s],gyro_rad[0],q [rad/s]\n0,1,2\n1,2,3\n")
    report = ingest_report(read_flight(path))
    assert report.inventory["gyro_rad[0]"] == {"records": 2, "used": False}


def test_file_without_header_is_mapped_by_column_number(tmp_path):
    path = write(tmp_path / "f.asc", "  0.0  1.0  2.0\n  0.5  3.0  4.0\n  1.0  5.0  6.0\n")
    mapping = channel_map_from_dict({"time": {"column": 1, "unit": "s"},
                                     "signals": {"q": {"column": 3, "unit": "DEG/S"}}})
    table = read_flight(path, mapping)
    assert table["time"].to_pylist() == [0.0, 0.5, 1.0]
    assert_allclose(table["q"].to_numpy(), np.deg2rad([2.0, 4.0, 6.0]), rtol=1e-15)
    report = ingest_report(table)
    assert report.inventory["column 2"] == {"records": 3, "used": False}
    assert report.signals[0].source == "column 3"


@pytest.mark.parametrize(("text", "mapping", "error", "message"), [
    ("0 1\n1 2\n", None, RecordingError, "no header line, so map its columns by number"),
    ("0 1\n1 2\n", {"signals": {"q": {"column": 3, "unit": "rad/s"}}}, ChannelMapError,
     "column 3 not in file.*from 1 to 2"),
    ("name,x\nunit,y\nmore,z\n0,1\n1,2\n", None, RecordingError, "3 header lines"),
    ("time [s],p [deg/s]\n0,1\n1,2\n2,3,4\n3,4,5\n", None, RecordingError,
     "line 4 and those after it split into 3 columns, line 3 into 2"),
    ("just one column\n1\n2\n", None, RecordingError, "no time column"),  # one column: no delimiter
    ("time [s],p [blorp]\n0,1\n1,2\n", None, UnitError, "'p \\[blorp\\]'.*unknown unit"),
    ("time [s],EGT [blorp]\n0,fast\n1,slow\n", None, RecordingError, "'EGT \\[blorp\\]' holds"),
    ("t [MS],p [deg/s]\n0,1\n1,2\n", None, UnitError, "time column 't \\[MS\\]'.*unknown unit"),
    ("stamp,p [deg/s]\n12:00:00,1\n12:00:01,2\n", {"time": {"column": "stamp"}},
     ChannelMapError, "time column 'stamp' has no unit"),
])
def test_bad_layouts(tmp_path, text, mapping, error, message):
    path = write(tmp_path / "bad.csv", text)
    with pytest.raises(error, match=message) as caught:
        read_flight(path, None if mapping is None else channel_map_from_dict(mapping))
    assert str(path) in str(caught.value)
    assert "\n" not in str(caught.value)


def test_headerless_decimal_comma_after_semicolons(tmp_path):
    # "0,5;2,5" splits alike by ";" (2 fields) and by "," (3 fields): the semicolon wins
    path = write(tmp_path / "f.txt", "0,0;1,5\n0,5;2,5\n1,0;-3,25\n")
    table = read_flight(path, channel_map_from_dict({"time": {"column": 1, "unit": "s"},
                                                     "signals": {"x": {"column": 2,
                                                                       "unit": "FT"}}}))
    assert table["time"].to_pylist() == [0.0, 0.5, 1.0]
    assert_allclose(table["x"].to_numpy(), 0.3048 * np.array([1.5, 2.5, -3.25]), rtol=1e-15)


def topic_csv(folder, name, header, rows):
    (folder / name).write_text(",".join(header) + "\n"
                               + "".join(",".join(map(str, row)) + "\n" for row in rows))


def test_per_topic_files_of_two_logs_in_one_folder(tmp_path):
    # "flight" and "flight_2" both have a sensor_combined file: flight_2_*.csv is flight 2's
    for log, rate in (("flight", 0.1), ("flight_2", 0.2)):
        topic_csv(tmp_path, f"{log}_sensor_combined_0.csv", ["timestamp", "gyro_rad[0]"],
                  [(5_000_000 + 4000 * i, rate) for i in range(5)])  # 250 Hz from 5 s of boot
        topic_csv(tmp_path, f"{log}_airspeed_validated_0.csv",
                  ["timestamp", "true_airspeed_m_s"],
                  [(5_004_000 + 8000 * i, 20 + i) for i in range(2)])
    mapping = channel_map_from_dict({"signals": {
        "p": {"topic": "sensor_combined", "field": "gyro_rad[0]", "unit": "rad/s"},
        "VTAS": {"topic": "airspeed_validated", "field": "true_airspeed_m_s", "unit": "KTAS"}}})
    table = read_flight(tmp_path / "flight_2_airspeed_validated_0.csv", mapping)
    report = ingest_report(table)
    assert table["p"].to_pylist() == [0.2] * 5
    assert report.rate_hz == pytest.approx(250.0, rel=1e-12)
    assert_allclose(table["time"].to_numpy(), [0.0, 0.004, 0.008, 0.012, 0.016], atol=1e-15)
    # VTAS 4 ms and 12 ms after the first gyro sample: 20 and 21 knots there
    assert_allclose(table["VTAS"].to_numpy()[1:4], np.array([20, 20.5, 21]) * 1852 / 3600,
                    rtol=1e-12)
    assert sorted(report.inventory) == ["airspeed_validated", "sensor_combined"]
