"""Frequency responses in the review recording: a tab with each Bode picture and summary."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from flightlog.cli import main
from flightlog.errors import FlightLogError
from flightlog.frequency.response import COLUMNS, write_response
from flightlog.review import write_review
from tests.test_review import blueprint_views, read_store, static, synthetic_table


def second_order(conditioned: bool = True) -> pd.DataFrame:
    """q/theta1s of 16 / (s^2 + 4 s + 16) on 0.5-20 rad/s, coherent from 1 rad/s."""
    omega = np.geomspace(0.5, 20.0, 60)
    response = 16.0 / ((1j * omega) ** 2 + 4j * omega + 16.0)
    frame = pd.DataFrame({
        "input": "theta1s", "output": "q", "frequency_hz": omega / (2 * np.pi),
        "frequency_rad_s": omega, "magnitude_db": 20 * np.log10(np.abs(response)),
        "phase_deg": np.rad2deg(np.unwrap(np.angle(response))),
        "coherence": np.where(omega >= 1.0, 0.95, 0.3), "random_error": 0.02,
        "coherence_error": 0.05,
        "conditioned": conditioned})
    frame.attrs["ratio_units"] = {"theta1s->q": "1/s"}
    return frame[COLUMNS]


def test_a_response_gets_its_tab(tmp_path):
    path = write_review(synthetic_table(), tmp_path / "r.rrd",
                        responses={"pitch sweep": second_order()})
    store = read_store(path)
    png = static(store, "/frequency/pitch\\ sweep", "EncodedImage:blob")[0]
    assert bytes(png[:8]) == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    text = static(store, "/frequency/pitch\\ sweep/summary", "TextDocument:text")[0]
    # the coherent range starts at the first grid point above 1 rad/s
    assert "| theta1s | q | 1/s | 0.5-20 | 1.06-20 | 0.95 | yes |" in text, text
    views = blueprint_views(path)
    bode = views["pitch sweep: Bode (magnitude, phase, coherence)"]
    assert bode["space_origin"] == ["/frequency/pitch\\ sweep"]
    assert bode["class_identifier"] == ["2D"]
    assert views["pitch sweep: pairs and coherent ranges"]["space_origin"] == [
        "/frequency/pitch\\ sweep/summary"]


def test_without_responses_no_tab(tmp_path):
    views = blueprint_views(write_review(synthetic_table(), tmp_path / "r.rrd"))
    assert not [name for name in views if "Bode" in name]


def test_bad_responses(tmp_path, capsys):
    with pytest.raises(FlightLogError, match="response pitch: lacks column coherence"):
        write_review(synthetic_table(), tmp_path / "r.rrd",
                     responses={"pitch": second_order().drop(columns="coherence")})
    assert not (tmp_path / "r.rrd").exists()
    flight = tmp_path / "flight.parquet"
    pq.write_table(synthetic_table(), flight)
    (tmp_path / "a").mkdir()
    write_response(second_order(), tmp_path / "a" / "pitch.csv")
    write_response(second_order(), tmp_path / "pitch.csv")
    code = main(["review", str(flight), "-o", str(tmp_path / "x.rrd"), "--response",
                 str(tmp_path / "pitch.csv"), "--response", str(tmp_path / "a" / "pitch.csv")])
    assert code == 2 and "need different names" in capsys.readouterr().err
    code = main(["review", str(flight), "-o", str(tmp_path / "x.rrd"), "--response",
                 str(tmp_path / "pitch.csv")])
    assert code == 0 and (tmp_path / "x.rrd").stat().st_size > 20_000


def test_derivative_tabs_carry_the_manoeuvre_strip():
    from flightlog.review.layout import Contents, blueprint

    def find(container, name):
        if getattr(container, "name", None) == name:
            return container
        found = [find(c, name) for c in getattr(container, "contents", None) or []]
        return next((f for f in found if f is not None), None)

    def tab(contents):
        return find(blueprint(contents).root_container, "derivatives").contents[0]

    with_segments = tab(Contents(lanes=["theta0", "trim"], derivatives={"M": ["M_q"]},
                                 span=(0, 70)))
    strip, grid = with_segments.contents
    assert with_segments.name == "M" and strip.origin == "/segments/state"
    assert strip.contents == ["/segments/state/theta0"]  # the controls' lanes, not trim
    assert with_segments.row_shares == [3, 7]
    assert type(grid).__name__ == "Grid" and grid.contents[0].origin == "/derivatives/M/M_q"
    alone = tab(Contents(derivatives={"M": ["M_q"]}, span=(0, 70)))
    assert [type(v).__name__ for v in alone.contents] == ["Grid"]
