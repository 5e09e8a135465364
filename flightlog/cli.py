"""The ``flightlog`` command: parses arguments, calls the library, turns errors into exit codes.

Exit codes: 0 ok, 1 bad data (one line ``flightlog: error: ...``), 2 bad usage, 130 interrupted.
``--verbose`` adds the traceback.
"""

from __future__ import annotations

import importlib
import signal
import sys
import threading
import traceback
import warnings
from pathlib import Path

import click

from flightlog.atomic import write_csv
from flightlog.cli_support import (
    MANOEUVRES,
    flight_input,
    open_flight,
    parse_names,
    parse_window,
    print_frame,
    stderr,
    stdout,
)
from flightlog.errors import FlightLogError, FlightLogWarning

# numpy, pyarrow, pint, scikit-learn, scipy and matplotlib are imported by the commands that
# use them, so that `flightlog --help` starts fast and each command loads only what it needs
METHODS = ("rbfn", "ols", "oem", "fem", "fdee", "both", "all")
#: The columns an estimate fits, as ``estimate`` and ``review --estimate`` take them.
INPUTS_OPTION = click.option(
    "--inputs", help="Comma-separated input columns [SI]. Default: u,v,w,p,q,r and the "
                     "aircraft's controls (BO 105: theta0,theta1s,theta1c,theta0tr).")
OUTPUTS_OPTION = click.option(
    "--outputs", help="Comma-separated output columns [SI]. Default: X,Y,Z,L,M,N.")
#: Commands defined in the packages they belong to, as "module:function", imported when used.
PACKAGE_COMMANDS = {
    "batch": "flightlog.campaign.cli_batch:batch_command",
    "schedule": "flightlog.campaign.cli_schedule:schedule_command",
    "watch": "flightlog.live.cli:watch_command",
    "frequency-response": "flightlog.frequency.cli:frequency_response_command",
    "handling-qualities": "flightlog.frequency.cli:handling_qualities_command",
    "check": "flightlog.check.cli:check_command",
}


class _Commands(click.Group):
    """The command group, with the package commands of PACKAGE_COMMANDS imported on demand."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted([*super().list_commands(ctx), *PACKAGE_COMMANDS])

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in PACKAGE_COMMANDS:
            return super().get_command(ctx, name)
        module, function = PACKAGE_COMMANDS[name].split(":")
        return getattr(importlib.import_module(module), function)


def _progress_bar(path: Path):
    """A byte-driven progress bar on stderr when it is a terminal; else a no-op callback."""
    from rich.progress import BarColumn, DownloadColumn, Progress, TimeRemainingColumn

    if not sys.stderr.isatty():
        return None, None
    bar = Progress("[progress.description]{task.description}", BarColumn(), DownloadColumn(),
                   TimeRemainingColumn(), console=stderr, transient=True)
    task = bar.add_task(f"reading {path.name}", total=path.stat().st_size)
    return bar, lambda done: bar.update(task, completed=done)


@click.group(cls=_Commands, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="flightlog", prog_name="flightlog",
                      message="%(prog)s %(version)s")
@click.option("--verbose", is_flag=True, help="Show the traceback of an error.")
@click.pass_context
def cli(ctx: click.Context, verbose: bool) -> None:
    """Stability and control derivatives from flight-test recordings.

    Recordings (MCAP, CSV) become flight tables (Arrow; SI units; one time base; forces and
    moments from the aircraft's mass and inertia).
    """
    ctx.obj = {"verbose": verbose}


@cli.command()
@click.argument("recording", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Flight table to write: .parquet (default format) or .arrow.")
@click.option("--map", "mapping", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Channel map TOML: topic/field or column and unit of each signal. Required "
                   "but for CSV with 'name [unit]' headers or names over units.")
@click.option("--aircraft", help="Aircraft TOML (mass [kg], Ixx Iyy Izz Ixz [kg m^2]) or a "
                                 "built-in name (bo105). Default: the map's aircraft; without "
                                 "one, no forces and moments.")
@click.option("--rate", type=click.FloatRange(min=0, min_open=True),
              help="Output sample rate [Hz]. Default: the highest mapped rate.")
@click.option("--strict", is_flag=True,
              help="Fail on a truncated or damaged recording instead of keeping what is readable.")
@click.option("--quiet", is_flag=True, help="Do not print the ingest report.")
@click.option("--check", is_flag=True,
              help="Also check that the accelerometers, gyros, velocities and attitude agree "
                   "(flightlog check), its summary in the report; exit 1 if a sensor does not.")
def ingest(recording: Path, output: Path, mapping: Path | None, aircraft: str | None,
           rate: float | None, strict: bool, quiet: bool, check: bool) -> None:
    """Turn RECORDING into a flight table and print the ingest report.

    RECORDING: .mcap, PX4 .ulg, ArduPilot .bin or .log, MATLAB .mat, or a text table (.csv
    .tsv .txt .asc .dat; delimiter, decimal comma and header lines are sniffed). The CSV files
    of PX4's ulog2csv (one LOG_TOPIC_INSTANCE.csv per topic): give any one of them and a map
    whose signals name topic and field, as for the .ulg; the others are found beside it.
    """
    from flightlog.ingest import ingest_report, read_flight, write_flight

    if output.suffix == "":
        output = output.with_suffix(".parquet")
    bar, progress = _progress_bar(recording)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlightLogWarning)  # they are printed in the report
        if bar:
            with bar:
                table = read_flight(recording, mapping, aircraft, rate, strict=strict,
                                    progress=progress)
        else:
            table = read_flight(recording, mapping, aircraft, rate, strict=strict)
    if check:
        from flightlog.check.run import checked

        table = checked(table)
    write_flight(table, output)
    if not quiet:
        ingest_report(table).render(stdout)
        stdout.print(f"wrote {output} ({table.num_rows} rows, {table.num_columns} columns)")
    if check and ingest_report(table).check["ok"] is False:
        raise click.exceptions.Exit(1)


@cli.command("segment")
@flight_input
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path),
              help="Segments CSV to write (kind, axis, t_start, t_end, analysis_end [s], "
                   "amplitude [the control's unit], dt_unit [s], f_min, f_max [rad/s], "
                   "confidence, reason).")
@click.option("--explain", is_flag=True, help="Also list rejected candidates, with the reason.")
@click.option("--controls", help="Comma-separated control columns to examine. Default: the "
                                 "aircraft's controls (theta0,theta1s,theta1c,theta0tr where "
                                 "its file names none).")
@click.option("--min-amplitude", "min_amplitudes", multiple=True, metavar="[CONTROL=]QUANTITY",
              help="Smallest input: an angle for every control in an angle unit (default "
                   "0.3deg), or CONTROL=QUANTITY in a unit that converts to that control's "
                   "(throttle=2percent, out1=0.05). Repeatable.")
@click.option("--relative-amplitude", metavar="FRACTION", type=click.FloatRange(0.0, 1.0),
              show_default="0.1", help="Smallest input as a fraction of the control's largest "
                                      "departure from trim in the record [-].")
@click.option("--noise-factor", metavar="FACTOR", type=click.FloatRange(0.0), show_default="5",
              help="Smallest input in multiples of the control's measured noise [-].")
@click.option("--reference-window", metavar="S", type=click.FloatRange(0.0, min_open=True),
              show_default="40", help="Running median that follows the trim [s]; longer "
                                      "than twice the longest pulse.")
@click.option("--settle-time", metavar="S", type=click.FloatRange(0.0), show_default="5",
              help="Free response kept after each input for estimation [s].")
@click.option("--min-trim", metavar="S", type=click.FloatRange(0.0, min_open=True),
              show_default="3",
              help="Shortest trim segment [s].")
@click.option("--trim-rate", metavar="DEG_S", type=click.FloatRange(0.0, min_open=True),
              show_default="2",
              help="Largest body rate in trim [deg/s].")
def segment_command(flight: Path, mapping: Path | None, aircraft: str | None,
                    output: Path | None, explain: bool, controls: str | None,
                    min_amplitudes: tuple[str, ...], relative_amplitude: float | None,
                    noise_factor: float | None, reference_window: float | None,
                    settle_time: float | None, min_trim: float | None,
                    trim_rate: float | None) -> None:
    """Find the manoeuvres (3211, doublet, multistep, sweep, step, trim) in FLIGHT.

    FLIGHT is a flight table (.parquet, .arrow) or a recording (.mcap with --map, .csv).
    """
    import math

    from flightlog.segment_thresholds import Thresholds
    from flightlog.segmentation import segment

    floors: dict[str, str] = {}
    for text in min_amplitudes:
        control, _, quantity = text.rpartition("=")
        floors[control.strip()] = quantity
    given = {"min_amplitude": floors.pop("", None), "relative_amplitude": relative_amplitude,
             "noise_factor": noise_factor, "reference_window": reference_window,
             "settle_time": settle_time, "min_trim": min_trim,
             "trim_rate": None if trim_rate is None else math.radians(trim_rate)}
    thresholds = Thresholds(min_amplitudes=floors,
                            **{name: value for name, value in given.items() if value is not None})
    found = segment(open_flight(flight, mapping, aircraft), thresholds,
                    axes=tuple(parse_names(controls)) if controls else None, explain=explain)
    if output:
        write_csv(found, output)
    columns = ["kind", "axis", "t_start", "t_end", "analysis_end", "amplitude", "dt_unit",
               "f_min", "f_max", "confidence"] + (["reason"] if explain else [])
    print_frame(found, f"{len(found)} segments in {flight.name}", columns)
    if output:
        stdout.print(f"wrote {output}")


def _cutoff(text: str | None) -> float | None:
    if text is None:
        from flightlog.estimation import LOWPASS

        return LOWPASS
    if text.strip().lower() == "none":
        return None
    try:
        cutoff = float(text)
    except ValueError as exc:
        raise click.BadParameter(f"expected a cutoff in Hz or 'none', got {text!r}",
                                 param_hint="--lowpass") from exc
    if not cutoff > 0:
        raise click.BadParameter(f"cutoff must be positive, got {text!r}",
                                 param_hint="--lowpass")
    return cutoff


@cli.command("estimate")
@click.argument("flights", nargs=-1, required=True,
                type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--map", "mapping", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="For recordings: their channel map TOML.")
@click.option("--aircraft", help="For recordings: aircraft TOML or built-in name (bo105).")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path),
              help="Derivatives CSV to write: derivative, output, input, value (forces per "
                   "unit mass, moments per axis inertia: the mean of the delta-method "
                   "trace), std, ci_low, ci_high (95 %), dimensional, unit, method, "
                   "identifiable, note, at_trim (the derivative at the trim: the median "
                   "inputs over 1 s before each manoeuvre), trace_std, median.")
@click.option("--method", type=click.Choice(METHODS), default="rbfn", show_default=True,
              help="RBFN delta method, equation-error least squares, output-error maximum "
                   "likelihood (from the least-squares start, on the data as recorded; std "
                   "from the Cramér-Rao bound corrected for coloured residuals), "
                   "filter-error maximum likelihood (fem: the same model with a Kalman filter "
                   "in the loop and a gust state on u, v and w, measured inputs low-passed at "
                   "5 Hz, for flights in turbulence), "
                   "frequency-domain equation error (fdee: 0.1-2 Hz, each span transformed "
                   "alone, trim and biases out by construction), rbfn and ols side by side "
                   "(both), or rbfn, ols and oem (all).")
@click.option("--window", help="Only samples in T0:T1 [s].")
@INPUTS_OPTION
@OUTPUTS_OPTION
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the network and the bootstrap.")
@click.option("--segments", "segments_paths", multiple=True,
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Segments CSV (flightlog segment): estimate on their spans, t_start to "
                   "analysis_end [s]; with several FLIGHTS one per flight, in their order.")
@click.option("--kind", type=click.Choice(MANOEUVRES),
              help="With --segments: only this kind of manoeuvre.")
@click.option("--axis", metavar="CONTROL",
              help="With --segments: only manoeuvres on this control (a flight-table column, "
                   "e.g. theta1s).")
@click.option("--per-segment", is_flag=True,
              help="With --segments: one row set per segment instead of one pooled fit.")
@click.option("--lowpass", metavar="HZ|none", show_default="2 Hz",
              help="Zero-phase low-pass of inputs and outputs alike before the fit [Hz]; "
                   "removes the sensor noise in the inputs that biases every estimate. "
                   "'none' fits the data as recorded.")
@click.option("--traces", "traces_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Parquet file of every derivative's trace: time [s] and one column per "
                   "derivative (unit in the field metadata); with --method both prefixed "
                   "rbfn: and ols:.")
def estimate_command(flights: tuple[Path, ...], mapping: Path | None, aircraft: str | None,
                     output: Path | None, method: str, window: str | None, inputs: str | None,
                     outputs: str | None, seed: int, segments_paths: tuple[Path, ...],
                     kind: str | None, axis: str | None, per_segment: bool,
                     lowpass: str | None, traces_path: Path | None) -> None:
    """Estimate stability and control derivatives of FLIGHTS.

    Each FLIGHT is a flight table (.parquet, .arrow) or a recording (.mcap with --map, .csv).
    Several flights of one aircraft give one fit to them all (repeated manoeuvres), each
    record with its own initial state in output error.
    """
    from flightlog.estimation import estimate_flight, estimate_flights, estimate_per_segment
    from flightlog.traces import write_traces

    if per_segment and traces_path:
        raise click.UsageError("--traces writes the traces of one fit; not with --per-segment")
    several = len(flights) > 1
    if several and (per_segment or traces_path or window):
        raise click.UsageError("--per-segment, --traces and --window take one FLIGHT")
    if segments_paths and len(segments_paths) != len(flights):
        raise click.UsageError(f"{len(segments_paths)} --segments for {len(flights)} "
                               "FLIGHTS: give one segments CSV per flight, in their order")
    if not segments_paths and (kind or axis or per_segment):
        raise click.UsageError("--kind, --axis and --per-segment need --segments")
    tables = [open_flight(flight, mapping, aircraft) for flight in flights]
    options = {"inputs": parse_names(inputs), "outputs": parse_names(outputs), "method": method,
               "window": parse_window(window), "seed": seed, "lowpass": _cutoff(lowpass)}
    chosen = [_chosen_segments(path, table, kind, axis)
              for path, table in zip(segments_paths, tables, strict=True)] \
        if segments_paths else None
    if per_segment:
        derivatives, traces = estimate_per_segment(tables[0], chosen[0], **options), None
    elif several:
        options.pop("window")
        derivatives, traces = estimate_flights(tables, chosen, **options).derivatives, None
    else:
        result = estimate_flight(tables[0], segments=chosen and chosen[0], **options)
        derivatives, traces = result.derivatives, result.trace_frame()
    if output:
        write_csv(derivatives, output)
    if traces_path:
        write_traces(traces, traces_path)
    columns = [c for c in ("segment", "derivative", "method", "value", "std", "ci_low",
                           "ci_high", "at_trim", "unit", "identifiable", "note")
               if c in derivatives]
    filtered = ""  # output error and fdee fit the data as recorded
    if method == "fem":
        from flightlog.estimation import INPUT_LOWPASS

        filtered = f", measured inputs low-passed at {INPUT_LOWPASS:g} Hz, outputs as recorded"
    elif options["lowpass"] and method not in ("oem", "fdee"):
        filtered = (f", inputs and outputs low-passed at {options['lowpass']:g} Hz"
                    + (" for rbfn and ols" if method == "all" else ""))
    names = ", ".join(f.name for f in flights)
    names = f"{len(flights)} flights ({names})" if several else names
    print_frame(derivatives, f"{len(derivatives)} derivatives of {names}{filtered}", columns)
    for path in filter(None, (output, traces_path)):
        stdout.print(f"wrote {path}")


def _chosen_segments(path: Path, table, kind: str | None, axis: str | None):
    from flightlog.segmentation import load_segments

    chosen = load_segments(path, float(table.column("time")[-1].as_py()))
    chosen = chosen[chosen["kind"] != "trim"]
    if kind:
        chosen = chosen[chosen["kind"].astype(str) == kind]
    if axis:
        chosen = chosen[chosen["axis"] == axis]
    if chosen.empty:
        raise FlightLogError(f"{path}: no segment of kind {kind or 'any'} on axis "
                             f"{axis or 'any'}")
    return chosen


@cli.command("verify")
@flight_input
@click.option("--derivatives", "derivatives_path", required=True,
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Derivatives CSV (flightlog estimate); the 'dimensional' column is used.")
@click.option("--segments", "segments_path", required=True,
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Segments CSV (flightlog segment) of FLIGHT.")
@click.option("--kind", type=click.Choice(MANOEUVRES),
              default="sweep", show_default=True, help="Manoeuvres to predict.")
@click.option("--axis", metavar="CONTROL",
              help="Only manoeuvres on this control (a flight-table column, e.g. theta1s).")
@click.option("--method", type=click.Choice([m for m in METHODS if m not in ("both", "all")]),
              default="rbfn", show_default=True, help="Which method's derivatives to use.")
@click.option("--simulate", is_flag=True,
              help="Fly the identified model on the measured controls alone (initial "
                   "state and biases fitted per segment) and compare its states and outputs, "
                   "instead of predicting each load from the measured states.")
@click.option("--kinematics", type=click.Choice(["full", "linear"]), default="full",
              show_default=True,
              help="With --simulate: the rigid-body equations in full (the identified "
                   "aerodynamics in the 6-DOF equations of motion) or linearised about trim.")
@click.option("--frequency", "response_path",
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Response CSV (flightlog frequency-response): compare the model's transfer "
                   "functions with it by Tischler's cost J (J <= 50 close, <= 100 acceptable), "
                   "the model linearised about the trim before the first chosen segment.")
@click.option("--modes", "modes_path", type=click.Path(dir_okay=False, path_type=Path),
              help="With --simulate: CSV of the model's modes (eigenvalue [1/s], natural "
                   "frequency [rad/s], damping, period, time to half or double [s]).")
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path),
              help="PNG of measured against predicted loads (with --simulate: states and "
                   "outputs).")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path),
              help="CSV of the Theil coefficient and R^2 per output.")
def verify_command(flight: Path, mapping: Path | None, aircraft: str | None,
                   derivatives_path: Path, segments_path: Path, kind: str, axis: str | None,
                   method: str, simulate: bool, kinematics: str, response_path: Path | None,
                   modes_path: Path | None, plot: Path | None, output: Path | None) -> None:
    """Predict the loads of FLIGHT's manoeuvres from derivatives, fly the identified model
    on them (--simulate), or compare its frequency responses (--frequency)."""
    from flightlog.estimation import load_derivatives
    from flightlog.schema import unit_of
    from flightlog.verification import plot_verification, verify

    if modes_path and not simulate:
        raise click.UsageError("--modes needs --simulate (the modes are the model's)")
    if simulate and response_path:
        raise click.UsageError("give --simulate or --frequency, not both")
    table = open_flight(flight, mapping, aircraft)
    derivatives = load_derivatives(derivatives_path)
    chosen = _chosen_segments(segments_path, table, kind, axis)
    if response_path:
        _verify_frequency(table, derivatives, chosen, method, response_path, plot, output)
        return
    if simulate:
        from flightlog.model_verification import modes, simulate_segments

        metrics, predictions, model = simulate_segments(table, derivatives, chosen, method,
                                                        kinematics)
        found = modes(model)
        what = f"the {method} model flown ({kinematics} kinematics) on"
    else:
        metrics, predictions = verify(table, derivatives, chosen, method)
        what = "prediction of"
    if output:
        write_csv(metrics, output)
    if modes_path:
        write_csv(found, modes_path)
    if plot:
        plot_verification(predictions, metrics, plot,
                          {o: unit_of(table, o) for o in metrics["output"]})
    print_frame(metrics, f"{what} {len(chosen)} {kind} segments of {flight.name} "
                         f"({method} derivatives)")
    if simulate:
        print_frame(found, f"modes of the {method} model about the trim before the first "
                           "segment (real [1/s], imag and frequency [rad/s], period and times "
                           "[s])")
    for path in (output, modes_path, plot):
        if path:
            stdout.print(f"wrote {path}")


def _verify_frequency(table, derivatives, chosen, method: str, response_path: Path,
                      plot: Path | None, output: Path | None) -> None:
    """``verify --frequency``: Tischler's J of the model against a response table."""
    from flightlog.frequency.plot import bode_plot
    from flightlog.frequency.response import read_response
    from flightlog.model_verification import (
        frequency_verification,
        transfer_function,
        trimmed_model,
    )

    responses = read_response(response_path)
    identified = trimmed_model(table, derivatives, chosen, method)
    costs = frequency_verification(identified, responses)
    if output:
        write_csv(costs, output)
    if plot:
        pairs = costs[costs["input"] != "all"]
        bode_plot(responses, plot, {f"{i}->{o}": transfer_function(identified, i, o)
                                    for i, o in zip(pairs["input"], pairs["output"],
                                                    strict=True)},
                  title=f"{response_path.name}; dashed: the {method} model")
    print_frame(costs, f"{method} model against {response_path.name}: Tischler's J (<= 50 "
                       "close, <= 100 acceptable), band [rad/s]")
    for path in (output, plot):
        if path:
            stdout.print(f"wrote {path}")


@cli.command("review")
@flight_input
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Rerun recording to write (.rrd); open it with 'rerun REVIEW.rrd'.")
@click.option("--derivatives", "derivatives_path",
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Derivatives CSV (flightlog estimate): derivative, output, input, value, "
                   "ci_low, ci_high, method; std, unit, identifiable, note when present.")
@click.option("--segments", "segments_path",
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Segments CSV (flightlog segment): kind, axis, t_start, t_end [s]; "
                   "analysis_end [s], amplitude [rad], dt_unit [s], f_min, f_max [rad/s], "
                   "confidence when present.")
@click.option("--estimate", "compute", is_flag=True,
              help="Segment FLIGHT and estimate on its 3211s (or on the whole flight if it has "
                   "none) here, and show the derivative traces and fits too.")
@INPUTS_OPTION
@OUTPUTS_OPTION
@click.option("--decimate", type=click.IntRange(min=1),
              help="Keep every N-th sample of every series (a gap if any sample it stands for "
                   "is null). Default: every sample.")
@click.option("--response", "response_paths", multiple=True,
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Frequency-response CSV (flightlog frequency-response), shown as its Bode "
                   "plot and summary in a tab of its own; may be given several times.")
def review_command(flight: Path, mapping: Path | None, aircraft: str | None, output: Path,
                   derivatives_path: Path | None, segments_path: Path | None, compute: bool,
                   inputs: str | None, outputs: str | None, decimate: int | None,
                   response_paths: tuple[Path, ...]) -> None:
    """Write FLIGHT as a Rerun recording that opens on a ready layout.

    Signals by group, manoeuvres, derivatives and documents; FLIGHT is a flight table
    (.parquet, .arrow) or a recording (.mcap with --map, .csv).
    """
    from flightlog.review import from_estimate, write_review

    if output.suffix == "":
        output = output.with_suffix(".rrd")
    table = open_flight(flight, mapping, aircraft)
    shown: dict = {"derivatives": derivatives_path, "segments": segments_path}
    if (inputs or outputs) and not compute:
        raise click.UsageError("--inputs and --outputs choose the columns of --estimate")
    if compute:
        if derivatives_path or segments_path:
            raise click.UsageError("--estimate computes segments and derivatives; "
                                   "give it without --derivatives and --segments")
        from flightlog.estimation import estimate_flight
        from flightlog.segmentation import segment

        found = segment(table)
        chosen = found[found["kind"] == "3211"]
        estimate = estimate_flight(table, segments=chosen if len(chosen) else None,
                                   inputs=parse_names(inputs), outputs=parse_names(outputs),
                                   with_fits=True)
        shown = {"segments": found, **from_estimate(estimate)}
    names = [p.stem for p in response_paths]
    if len(set(names)) < len(names):
        raise click.UsageError("--response files need different names (each names its tab)")
    write_review(table, output, decimate=decimate,
                 responses=dict(zip(names, response_paths, strict=True)), **shown)
    stdout.print(f"wrote {output} ({table.num_rows} rows, {table.num_columns - 1} signals); "
                 f"open it with: rerun {output}")


def _input_spec(text: str):
    """``KIND:CONTROL[:AMPLITUDE_DEG[:UNIT_S]]`` as a manoeuvre shape, control, size, unit."""
    from flightlog.schema import CONTROLS

    parts = text.split(":")
    kinds = ("3211", "doublet", "step", "sweep")
    if len(parts) < 2 or parts[0] not in kinds or parts[1] not in CONTROLS:
        raise click.BadParameter(
            f"{text!r}: expected KIND:CONTROL[:AMPLITUDE_DEG[:UNIT_S]] with KIND one of "
            f"{', '.join(kinds)} and CONTROL one of {', '.join(CONTROLS)}")
    try:
        numbers = [float(p) for p in parts[2:4]]
    except ValueError as exc:
        raise click.BadParameter(f"{text!r}: amplitude [deg] and unit [s] are numbers") from exc
    return parts[0], parts[1], *numbers


@cli.command("simulate")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Recording to write: .mcap (six JSON topics at 50-200 Hz, with its channel "
                   "map) or .csv (100 Hz, unit headers); a .truth.json goes beside it.")
@click.option("--speed", type=click.FloatRange(0.0, 72.0), default=41.2, show_default=True,
              help="Trim speed [m/s] (41.2 m/s is 80 kt).")
@click.option("--input", "inputs", multiple=True, required=True,
              help="KIND:CONTROL[:AMPLITUDE_DEG[:UNIT_S]], flown in the order given with trim "
                   "between: KIND 3211, doublet, step or sweep (0.5-12 rad/s over 30 s); "
                   "CONTROL theta0, theta1s, theta1c or theta0tr; amplitude [deg] (default 1, "
                   "theta1c 0.5); unit time dt [s] of a 3211 or doublet (default 0.5).")
@click.option("--model", type=click.Choice(["helisim", "level1-linear", "level1"]),
              default="level1-linear", show_default=True,
              help="helisim: linear, Padfield's Helisim derivatives (speeds of 0, 20 ... 140 "
                   "kt); level1-linear: linear, the level-1 model's derivatives at this speed; "
                   "level1: the nonlinear level-1 model; its truth file also holds the "
                   "derivatives along the flown trajectory (.local.parquet beside it). The "
                   "holding pilot adapts to the model: tighter loops and no letting go of "
                   "an axis that diverges too fast for it (pitch above about 55 m/s).")
@click.option("--noise", type=click.FloatRange(0.0, 1.0), default=0.0, show_default=True,
              help="Gaussian measurement noise, standard deviation relative to each signal's.")
@click.option("--turbulence", type=click.FloatRange(0.0), default=0.0, show_default=True,
              help="Dryden turbulence intensity on u, v, w [m/s].")
@click.option("--velocity", type=click.Choice(["inertial", "air"]), default="inertial",
              show_default=True,
              help="What the u, v, w sensors measure: velocity in the earth frame "
                   "(inertial navigation) or through the air (an air-data boom; gusts "
                   "included).")
@click.option("--seed", type=int, default=0, show_default=True, help="Noise seed.")
@click.option("--realtime", is_flag=True,
              help="Write the MCAP as a logger does, at wall-clock pace (for flightlog watch).")
@click.option("--speedup", type=click.FloatRange(0.0, min_open=True),
              help="With --realtime: this many times faster than wall clock.")
def simulate_command(output: Path, speed: float, inputs: tuple[str, ...], model: str,
                     noise: float, turbulence: float, velocity: str, seed: int,
                     realtime: bool, speedup: float | None) -> None:
    """Fly simulated BO 105 flight-test inputs and write them as a recording."""
    import numpy as np

    from flightlog.sim.flights import AMPLITUDE, fly
    from flightlog.sim.inputs import Manoeuvre
    from flightlog.sim.recording import (
        LOCAL_SUFFIX,
        write_csv_recording,
        write_recording,
        write_truth,
    )

    if output.suffix.lower() not in (".mcap", ".csv"):
        raise click.BadParameter(f"{output}: write .mcap or .csv", param_hint="-o")
    manoeuvres, start = [], 5.0
    for text in inputs:
        kind, control, *numbers = _input_spec(text)
        amplitude = np.deg2rad(numbers[0]) if numbers else AMPLITUDE[control]
        unit = numbers[1] if len(numbers) > 1 else 0.5
        manoeuvre = Manoeuvre(control, kind, start, amplitude, pulse_width=unit,
                              ramp_time=0.1, omega_min=0.5, omega_max=12.0, sweep_time=30.0)
        manoeuvres.append(manoeuvre)
        start = (manoeuvre.end if np.isfinite(manoeuvre.end) else start + 5.0) + 12.0
    frame, truth = fly(manoeuvres, start, model=model, speed=speed, noise=noise,
                       turbulence=turbulence, velocity=velocity, seed=seed)
    if (realtime or speedup) and output.suffix.lower() != ".mcap":
        raise click.BadParameter(f"{output}: --realtime writes .mcap", param_hint="-o")
    if speedup and not realtime:
        raise click.UsageError("--speedup goes with --realtime")
    if output.suffix.lower() == ".mcap":
        pace = (speedup or 1.0) if realtime else None
        if pace:
            stdout.print(f"writing {output} at {pace:g}x real time "
                         f"({frame['time'].iloc[-1] / pace:.1f} s)")
        written = write_recording(frame, output, truth, pace=pace)
    else:
        written = (write_csv_recording(frame.iloc[::2], output), write_truth(truth, output))
    if "local" in truth:
        written = (*written, output.with_name(output.stem + LOCAL_SUFFIX))
    stdout.print(f"wrote {output} ({frame['time'].iloc[-1]:.1f} s, {len(manoeuvres)} inputs, "
                 f"model {model}) and {', '.join(str(p) for p in written)}")


@cli.command()
@click.option("-o", "--output-dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("out"), show_default=True, help="Folder for what the demo writes.")
def demo(output_dir: Path) -> None:
    """Run the whole pipeline on the bundled BO 105 flights and print what it found.

    Ingest the 80 kt 3211 flight, find its manoeuvres, estimate the derivatives on the 3211s
    (RBFN delta method and least squares, beside the truth), predict the sweep flight's loads
    from them, and write the review recording.
    """
    from flightlog.demo import run_demo
    from flightlog.estimation import LOWPASS
    from flightlog.ingest import ingest_report

    result = run_demo(output_dir)
    ingest_report(result.flight).render(stdout)
    columns = ["kind", "axis", "t_start", "t_end", "analysis_end", "amplitude", "dt_unit",
               "confidence"]
    print_frame(result.segments, "segments of the 3211 flight", columns)
    derivatives = result.derivatives
    table = derivatives.pivot(index="derivative", columns="method", values="value")
    table["truth"] = derivatives.groupby("derivative")["truth"].first()
    truth = table["truth"].where(table["truth"] != 0)  # no relative error of a zero
    table["rbfn error [%]"] = 100 * (table["rbfn"] - truth).abs() / truth.abs()
    table["rbfn 95% CI"] = derivatives[derivatives["method"] == "rbfn"].set_index(
        "derivative").apply(lambda r: f"{r.ci_low:.4g} to {r.ci_high:.4g}", axis=1)
    table = table.reindex(derivatives["derivative"].drop_duplicates()).reset_index()
    print_frame(result.verification, "the 3211 derivatives predicting the sweep flight's loads "
                                     "(perturbations from trim)")
    for path in result.written:
        stdout.print(f"wrote {path}")
    stdout.print(f"open the review with: rerun {result.written[-1]}")
    errors = table["rbfn error [%]"].dropna()
    print_frame(table, "derivatives from the 3211s, inputs and outputs low-passed at "
                       f"{LOWPASS:g} Hz (forces per unit mass, moments per axis inertia; SI); "
                       f"rbfn error median {errors.median():.2f} %, 90th percentile "
                       f"{errors.quantile(0.9):.1f} % over {len(errors)} non-zero truths")
    stdout.print(result.summary())


@cli.command("inspect")
@click.argument("recording", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--map-template", "template", type=click.Path(dir_okay=False, path_type=Path),
              help="Write a channel map TOML: recognised fields as signals, the others "
                   "commented out.")
@click.option("--json", "as_json", is_flag=True, help="Print the listing as JSON.")
def inspect_command(recording: Path, template: Path | None, as_json: bool) -> None:
    """List the topics, messages, columns or variables of RECORDING: counts, rates [Hz], time
    spans [s] and numeric fields with the units the file states."""
    import json

    from rich.markup import escape
    from rich.table import Table

    from flightlog.inspect import field_summary, inspect_recording, write_map_template

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlightLogWarning)
        inventory = inspect_recording(recording)
    if as_json:
        print(json.dumps(inventory.to_dict(), indent=1))
    else:
        table = Table(title=f"{recording.name} ({inventory.format})", title_justify="left")
        for name in ("topic", "type", "count", "rate [Hz]", "span [s]", "numeric fields"):
            numeric = name in ("count", "rate [Hz]", "span [s]")
            table.add_column(escape(name), justify="right" if numeric else "left",
                             no_wrap=numeric)
        for topic in inventory.topics:
            name = topic.topic if topic.instances == 1 else (
                f"{topic.topic}[{topic.instance}]" if topic.instance is not None
                else f"{topic.topic} ({topic.instances} instances)")
            fields = escape(field_summary(topic.fields))  # "[deg]" is not rich markup
            table.add_row(escape(name), escape(topic.kind), str(topic.count),
                          "" if topic.rate_hz is None else f"{topic.rate_hz:.4g}",
                          "" if topic.span_s is None else f"{topic.span_s:.4g}", fields)
        stdout.print(table)
    if template is not None:
        write_map_template(inventory, template)
        stdout.print(f"wrote {template}")


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM ends a command like Ctrl-C: outputs are not left half-done


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the CLI and map outcomes to exit codes."""
    args = sys.argv[1:] if argv is None else argv
    verbose = "--verbose" in args
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    try:
        code = cli.main(args=args, prog_name="flightlog", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.exceptions.Abort:
        stderr.print("flightlog: interrupted", style="red", highlight=False)
        return 130
    except KeyboardInterrupt:
        print("flightlog: interrupted", file=sys.stderr)
        return 130
    except (FlightLogError, OSError) as exc:
        if verbose:
            traceback.print_exc()
        print(f"flightlog: error: {exc}", file=sys.stderr)
        return 1
    return code if isinstance(code, int) else 0  # a command's click.exceptions.Exit(N)


if __name__ == "__main__":
    sys.exit(main())
