"""Channel maps: field paths, scales, and every malformed map a user can write."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog import ChannelMapError, load_channel_map
from flightlog.channel_map import channel_map_from_dict, parse_field_path


@pytest.mark.parametrize(("path", "parts"), [
    ("roll_rate", ("roll_rate",)),
    ("header.stamp", ("header", "stamp")),
    ("imu.accel[2]", ("imu", "accel", 2)),
    ("a.b[0][1].c", ("a", "b", 0, 1, "c")),
])
def test_field_paths(path, parts):
    assert parse_field_path(path) == parts


@pytest.mark.parametrize("path", ["", "a..b", "a[x]", "1a", "a[2]b", "a.[1]", "a b"])
def test_bad_field_paths(path):
    with pytest.raises(ChannelMapError, match="field path"):
        parse_field_path(path)


def test_stick_percent_with_scale_and_offset():
    mapping = channel_map_from_dict({"signals": {"theta0": {
        "column": "COLL", "unit": "percent", "scale": "0.16 deg/percent", "offset": "2 deg"}}})
    values, unit = mapping.signals["theta0"].to_si(np.array([0.0, 50.0, 100.0]))
    assert unit == "rad"
    assert_allclose(values, np.deg2rad([2.0, 10.0, 18.0]), rtol=1e-12)


def test_passthrough_signal_in_si():
    mapping = channel_map_from_dict({"signals": {"altitude": {
        "topic": "/air", "field": "alt", "unit": "ft"}}})
    values, unit = mapping.signals["altitude"].to_si(np.array([1000.0]))
    assert (unit, values[0]) == ("m", pytest.approx(304.8))


@pytest.mark.parametrize(("text", "message"), [
    ("[signals.p\ntopic = 1", "not valid TOML"),
    ('colour = "red"', "unknown top-level key colour"),
    ('[time]\nsource = "log_time"\nzone = "UTC"', r"\[time\] takes only"),
    ('[signals.p]\ntopic = "/a"\nfield = "x"', "no unit"),
    ('[signals.p]\ntopic = "/a"\nfield = "x"\nunit = "deg/s"\nfeild = "y"', "unknown key feild"),
    ('[signals.p]\ntopic = "/a"\nunit = "deg/s"', "needs both topic and field"),
    ('[signals.p]\ntopic = "/a"\nfield = "x"\ncolumn = "P"\nunit = "deg/s"', "either topic"),
    ('[signals.p]\ntopic = "/a"\nfield = "x..y"\nunit = "deg/s"', "field path"),
    ('[signals.p]\ntopic = "/a"\nfield = "x"\nunit = "blorps/s"', "unknown unit"),
    ('[signals.p]\ntopic = "/a"\nfield = "x"\nunit = "m/s"', "does not convert to rad/s"),
    ('[signals.theta0]\ncolumn = "C"\nunit = "percent"', "one is an angle"),
    ('[signals.p]\ncolumn = "P"\nunit = "deg/s"\nscale = [1, 2]', "scale must be a number"),
    ('signals = 3', "must be a table"),
])
def test_malformed_maps(tmp_path, text, message):
    path = tmp_path / "bad.map.toml"
    path.write_text(text)
    with pytest.raises(ChannelMapError, match=message) as caught:
        load_channel_map(path)
    assert str(path) in str(caught.value)


def test_missing_map(tmp_path):
    with pytest.raises(ChannelMapError, match="no such channel map"):
        load_channel_map(tmp_path / "absent.toml")


def test_aircraft_path_is_relative_to_the_map(tmp_path):
    (tmp_path / "maps").mkdir()
    path = tmp_path / "maps" / "m.toml"
    path.write_text('aircraft = "heli.toml"\n')
    assert load_channel_map(path).aircraft == str(tmp_path / "maps" / "heli.toml")
