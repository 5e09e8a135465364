"""Live: an MCAP followed while it is written (chunked, unchunked, cut mid-record);
`flightlog watch` on a flight being written: each manoeuvre by both methods as its fit's
span closes, the offline estimate of the finished file, the CSV log and the Rerun recording
written; a session stepped through a longer flight: its table ingest's, its segments the
offline ones, its estimates the offline ones; the segmenter's running median equal to
scipy's on short records."""

from __future__ import annotations

import io
import subprocess
import sys
import time
from pathlib import Path

import datafusion
import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from recordings import blueprint_views
from rerun.chunk import RrdReader
from scipy.ndimage import median_filter

from flightlog import read_flight
from flightlog.aircraft import load_aircraft
from flightlog.channel_map import load_channel_map
from flightlog.estimation import SPAN_PAD, estimate_per_segment
from flightlog.live import session as live_session
from flightlog.live import table as live_table
from flightlog.live.follow import McapFollower
from flightlog.live.session import SEGMENT_EVERY, LiveSession
from flightlog.mcap_writer import write_mcap
from flightlog.segmentation import running_median, segment
from flightlog.sim.flights import AMPLITUDE, fly
from flightlog.sim.inputs import Manoeuvre

BIN = Path(sys.executable).parent


def small_mcap(chunked: bool) -> bytes:
    """Three channels of 200 messages each, interleaved."""
    buffer = io.BytesIO()
    writer = Writer(buffer, chunk_size=700, use_chunking=chunked,
                    compression=CompressionType.ZSTD if chunked else CompressionType.NONE)
    writer.start()
    schema = writer.register_schema("s", "jsonschema", b"{}")
    channels = [writer.register_channel(f"/t{i}", "json", schema) for i in range(3)]
    for index in range(600):
        writer.add_message(channels[index % 3], log_time=index, publish_time=index,
                           data=f'{{"i": {index}}}'.encode())
    writer.finish()
    return buffer.getvalue()


@pytest.mark.parametrize("chunked", [True, False])
def test_follower_reads_every_message_once_as_the_file_grows_in_cut_pieces(tmp_path,
                                                                           chunked):
    data = small_mcap(chunked)
    path = tmp_path / "growing.mcap"
    follower = McapFollower(path)
    assert follower.read() == []  # not there yet
    rng = np.random.default_rng(1)
    cuts = np.sort(rng.integers(1, len(data), 40))  # most of them inside a record
    got = []
    with path.open("wb") as stream:
        for start, end in zip([0, *cuts], [*cuts, len(data)], strict=True):
            stream.write(data[start:end])
            stream.flush()
            got += [(channel.topic, message.log_time) for _, channel, message in follower.read()]
    assert follower.finished
    expected = [(channel.topic, message.log_time)
                for _, channel, message in make_reader(io.BytesIO(data)).iter_messages()]
    assert got == expected and len(got) == 600


def flight(path: Path) -> None:
    """A 36 s flight of two 3211s (longitudinal, then lateral cyclic), 1 % noise."""
    manoeuvres = [Manoeuvre(control, "3211", start, AMPLITUDE[control], pulse_width=0.5,
                            ramp_time=0.1)
                  for control, start in (("theta1s", 5.0), ("theta1c", 20.5))]
    frame, _ = fly(manoeuvres, 36.0, model="helisim", speed=41.2, noise=0.01, seed=3)
    return frame


def test_watch_estimates_each_manoeuvre_of_a_flight_being_written(tmp_path):
    frame = flight(tmp_path)
    path = tmp_path / "live.mcap"
    signals = {name: frame[name].to_numpy() for name in frame.columns if name != "time"}
    write_mcap(frame["time"].to_numpy(), signals, tmp_path / "offline.mcap")  # the map
    whole = tmp_path / "whole.mcap"  # in time order and small chunks, as a logger writes
    write_mcap(frame["time"].to_numpy(), signals, whole, pace=1e6)
    data = whole.read_bytes()
    log, rrd = tmp_path / "live.csv", tmp_path / "live.rrd"
    watch = subprocess.Popen(
        [str(BIN / "flightlog"), "watch", str(path), "--map",
         str(tmp_path / "offline.map.toml"), "--log-derivatives", str(log), "-o", str(rrd),
         "--method", "both"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert watch.stderr.readline().startswith("watching")  # set up, waiting for the file
        # the first 25 s of the 36 s flight: the longitudinal 3211's window closes at 13.8 s
        with path.open("wb") as stream:
            stream.write(data[: len(data) * 25 // 36])
            stream.flush()
            deadline = time.monotonic() + 240
            while not (log.exists() and "3211:theta1s" in log.read_text()):
                assert time.monotonic() < deadline and watch.poll() is None, "not live"
                time.sleep(0.2)
            stream.write(data[len(data) * 25 // 36:])  # the rest, footer and all
        out, err = watch.communicate(timeout=300)
    finally:
        watch.kill()  # on a failure above, not left following the file
    assert watch.returncode == 0, err
    rows = pd.read_csv(log)
    made = rows[rows["method"] != "recursive"].copy()
    made["input"] = made["segment"].str.split("@").str[0]
    assert sorted(made["input"].unique()) == ["3211:theta1c", "3211:theta1s"]
    # both methods once, SPAN_PAD of record after each window
    assert (made["stage"] == "final").all()
    per_manoeuvre = made
    assert per_manoeuvre.groupby(["segment", "method"]).size().tolist() == [60] * 4
    # as the offline estimate of the finished file, each segment alone
    table = read_flight(path, tmp_path / "offline.map.toml")
    found = segment(table)
    offline = estimate_per_segment(table, found[found["kind"] == "3211"], method="both")
    offline["input"] = "3211:" + offline["axis"]
    both = per_manoeuvre.merge(offline, on=["input", "derivative", "method"],
                               suffixes=("_live", ""))
    assert len(both) == 240
    # to rounding (measured 6e-9 standard deviations at most)
    off = ((both["value_live"] - both["value"]).abs() / both["std"])[both["identifiable"]]
    inside = off <= 1e-6
    assert inside.all(), both.loc[~inside, ["segment", "derivative", "method"]]
    assert "3211:theta1c" not in made["input"].iloc[:120].tolist()  # theta1s first
    assert rrd.exists() and not rrd.with_name(".live.rrd.part").exists()
    store = RrdReader(rrd).stream().collect()
    entities = {str(e) for e in store.schema().entity_paths()}
    assert "/signals/states/q" in entities
    assert {f"/derivatives/M/M_q/{child}" for child in ("mean", "ci", "ols", "ols_ci")} \
        <= entities  # review's children of a derivative
    # review's layout: every signal plot from the record's start, a tab per output whose
    # panels name their unit and hold every estimate drawn
    views, _ = blueprint_views(rrd)
    controls = views["controls [rad]: theta0 blue, theta1s orange, theta1c green, theta0tr red"]
    assert controls["TimeAxis:view_range"] == [{"start": 0, "end": 0}]  # first row to cursor
    context = datafusion.SessionContext()  # the colours the title names: theta1s orange
    style = store.reader(index=None, contents="/signals/controls/theta1s",
                         ctx=context).to_arrow_table()
    assert style.column("/signals/controls/theta1s:SeriesLines:colors").to_pylist() == [
        [0xFF7F0EFF]]
    m_q = views["M_q [1/s]"]
    assert m_q["space_origin"] == ["/derivatives/M/M_q"]
    (low, high), = m_q["ScalarAxis:range"]
    drawn = made[made["derivative"] == "M_q"][["value", "ci_low", "ci_high"]].to_numpy()
    assert low < drawn.min() and drawn.max() < high
    # the manoeuvre strip of `review`, as each manoeuvre was reported
    for axis in ("theta1s", "theta1c"):
        (row,) = found[(found["kind"] == "3211") & (found["axis"] == axis)].itertuples()
        times, states = strip_states(store, f"/segments/state/{axis}")
        assert states == ["none", "3211", "free response", "none"], (axis, states)
        np.testing.assert_allclose(times[1:], [row.t_start, row.t_end, row.analysis_end],
                                   atol=1e-6)


def strip_states(store, entity: str) -> tuple[np.ndarray, list[str]]:
    """Times [s] and states of a manoeuvre-strip lane as the viewer reads them (a row per
    time, the latest logged), where the state changes."""
    context = datafusion.SessionContext()  # must outlive the query
    table = store.reader(index="flight_time", contents=entity, ctx=context).to_arrow_table()
    table = table.sort_by("flight_time")
    seconds = table.column("flight_time").cast(pa.int64()).to_numpy() / 1e9
    states = [v[0] for v in table.column(f"{entity}:StateChange:state").to_pylist()]
    changes = [i for i, state in enumerate(states) if i == 0 or state != states[i - 1]]
    return seconds[changes], [states[i] for i in changes]


def test_running_median_equals_scipys_on_records_shorter_than_its_window():
    rng = np.random.default_rng(4)
    for size, mode in [(8001, "mirror"), (8000, "mirror"), (17, "nearest"), (8001, "nearest")]:
        for n in (1, 2, 5, 399, 3999, 4000, 4001, 20000):
            values = rng.normal(size=n).cumsum()
            np.testing.assert_array_equal(running_median(values, size, mode),
                                          median_filter(values, size=size, mode=mode))


def long_flight() -> pd.DataFrame:
    """110 s: five 3211s 20 s apart, longer than the segmenter's trailing window."""
    manoeuvres = [Manoeuvre(control, "3211", start, AMPLITUDE[control], pulse_width=0.5,
                            ramp_time=0.1)
                  for control, start in zip(("theta1s", "theta1c") * 3,
                                            (5.0, 25.5, 45.0, 65.5, 85.0), strict=False)]
    frame, _ = fly(manoeuvres, 110.0, model="helisim", speed=41.2, noise=0.01, seed=5)
    return frame


class Collected:
    """A sink that keeps every estimate."""

    def __init__(self) -> None:
        self.made = []

    def estimated(self, estimate) -> None:
        self.made.append(estimate)


@pytest.fixture(scope="module")
def watched_long_flight(tmp_path_factory):
    """The long flight written in 0.1 s pieces, a session stepped after each; the table
    before the end, the session, its estimates and the finished file."""
    folder = tmp_path_factory.mktemp("long")
    frame = long_flight()
    signals = {name: frame[name].to_numpy() for name in frame.columns if name != "time"}
    whole = folder / "whole.mcap"
    map_path = write_mcap(frame["time"].to_numpy(), signals, whole, pace=1e6)
    data = whole.read_bytes()
    sink = Collected()
    session = LiveSession(folder / "live.mcap", load_channel_map(map_path), load_aircraft("bo105"),
                          interval=0.0, sinks=[sink])
    windows = []  # what the segmenter was given, run by run

    def segment_window(window, *args, **kwargs):
        windows.append(window)
        return segment(window, *args, **kwargs)

    tables = []  # the rows before the last piece

    def before_end(k: int) -> None:
        if k == PIECES - 2:
            tables.append(session.live.rows(0))

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(live_session, "segment", segment_window)
        stepped_through(session, data, before_end)
    return tables[0], session, sink.made, read_flight(whole, map_path), windows


#: The long flight is written in this many pieces, the session stepped after each.
PIECES = 1100


def stepped_through(session: LiveSession, data: bytes, after_step=lambda k: None) -> None:
    """Write ``data`` to the session's file in ``PIECES`` pieces, stepping it after each (and
    calling ``after_step(k)``), then once more."""
    with pytest.MonkeyPatch.context() as patch, session.path.open("wb") as stream:
        patch.setattr(live_session, "EXTEND_EVERY", 0.0)  # each step: as fast as it may be
        for k in range(PIECES):
            stream.write(data[len(data) * k // PIECES:len(data) * (k + 1) // PIECES])
            stream.flush()
            session.step()
            after_step(k)
        session.step()


def test_live_table_grows_to_the_table_ingest_builds(watched_long_flight):
    before_end, session, _, table, _ = watched_long_flight
    assert session.live.num_rows == table.num_rows == 22001
    assert session.table.equals(table)  # at the end: ingest's table, report and all
    # before the end, row by row as they became final: ingest's rows of the finished file
    assert before_end.num_rows > 21000
    assert before_end.schema.names == table.schema.names
    for name in table.column_names:
        np.testing.assert_array_equal(
            before_end.column(name).to_numpy(zero_copy_only=False),
            table.column(name).to_numpy(zero_copy_only=False)[:before_end.num_rows],
            err_msg=name)


def test_live_segments_are_the_offline_segments(watched_long_flight):
    _, session, _, table, windows = watched_long_flight
    offline = segment(table)
    offline = offline[offline["kind"] == "3211"].reset_index(drop=True)
    assert len(offline) == 5
    live = session.segments.reset_index(drop=True)
    timing = ["kind", "axis", "t_start", "t_end", "analysis_end"]
    pd.testing.assert_frame_equal(live[timing], offline[timing])
    # amplitude, pulse widths: measured from the trim line fitted over the record around it,
    # which ended SPAN_PAD after the window when the manoeuvre was last segmented live
    measured = ["amplitude", "dt_unit", "f_min", "f_max", "confidence"]
    pd.testing.assert_frame_equal(live[measured], offline[measured],
                                  check_exact=False, rtol=2e-3)
    # the segmenter saw a trailing window, not the whole record, once the record was long
    assert session._settled > 60.0
    # of the columns it reads; every SEGMENT_EVERY of record, and as each of the five
    # windows closed and at the end
    assert {tuple(w.column_names) for w in windows} == {
        ("time", "p", "q", "r", "theta0", "theta1s", "theta1c", "theta0tr")}
    assert len(windows) <= table.num_rows / session.live.rate / SEGMENT_EVERY + 2 * 5 + 1


def test_without_the_record_a_session_holds_a_bounded_window_and_estimates_the_same(
        watched_long_flight, tmp_path):
    _, kept, made, _, _ = watched_long_flight
    data = kept.path.with_name("whole.mcap").read_bytes()
    sink = Collected()
    session = LiveSession(tmp_path / "live.mcap", kept.mapping, kept.aircraft, interval=0.0,
                          sinks=[sink], keep_record=False)
    rows_held, samples_held = [], []

    def held(_: int) -> None:
        if session.live.started:
            rows_held.append(session.live.num_rows - session.live.first_row)
            samples_held.append(sum(len(t.time_ns) for t in session.topics.values()))

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(live_table, "BLOCK_ROWS", 1024)  # 5 s: let go of in a 110 s flight
        stepped_through(session, data, held)  # as the kept session was stepped
    assert session.table is None and session.live.num_rows == kept.live.num_rows == 22001
    # rows: the segmenter's 40 s look back from the oldest open moment (up to 15 s behind),
    # a fit's 5 s lead and a block; measured 13 395 of the 22 001 at most
    assert max(rows_held) <= 14_000
    # samples: the alignment's context twice over and the small reads not yet joined;
    # measured 1 492 at most of the 77 006 messages
    assert max(samples_held) <= 2_000
    # the estimates of the session that kept everything, bit for bit
    assert [e.segment for e in sink.made] == [e.segment for e in made]
    for lean, full in zip(sink.made, made, strict=True):
        pd.testing.assert_frame_equal(lean.derivatives, full.derivatives, check_exact=True)

def test_live_estimates_are_the_offline_estimates(watched_long_flight):
    _, session, made, table, _ = watched_long_flight
    offline = segment(table)
    offline = offline[offline["kind"] == "3211"]
    expected = estimate_per_segment(table, offline, method="both")
    expected["label"] = [f"{k}:{a}@{t:.2f}" for k, a, t in
                         zip(expected["kind"], expected["axis"], expected["t_start"],
                             strict=True)]
    made = [e for e in made if e.segment != "recursive"]
    assert [e.stage for e in made] == ["final"] * 5
    # each on the record up to its fit's span, however far the last read went
    late = [e.record_end - e.analysis_end - SPAN_PAD for e in made]
    np.testing.assert_allclose(late, 0.0, atol=1e-9)
    # the offline fit to rounding: the same rows, each segment low-passed over its span
    live = pd.concat([e.derivatives.assign(label=e.segment) for e in made]).merge(
        expected, on=["label", "derivative", "method"], suffixes=("_live", ""))
    assert len(live) == 5 * 60 * 2
    # (BLAS threads sum in another order): measured 2.3e-8 standard deviations at most
    identifiable = live[live["identifiable"]]
    for column in ("value", "std", "at_trim", "trace_std"):
        off = (identifiable[f"{column}_live"] - identifiable[column]).abs() / identifiable["std"]
        assert off.max() <= 1e-6, (column, identifiable.loc[off.idxmax(), [
            "label", "derivative", "method"]].tolist(), off.max())
