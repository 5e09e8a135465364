"""The ``flightlog`` command: parses arguments, calls the library, turns errors into exit codes.

Exit codes: 0 ok, 1 bad data (one line ``flightlog: error: ...``), 2 bad usage, 130 interrupted.
``--verbose`` adds the traceback.
"""

from __future__ import annotations

import sys
import traceback
import warnings
from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, DownloadColumn, Progress, TimeRemainingColumn

from flightlog.errors import FlightLogError, FlightLogWarning
from flightlog.ingest import ingest_report, read_flight, write_flight

REPO = Path(__file__).resolve().parents[1]
FIXTURES = REPO / "fixtures"
stdout = Console(width=None if sys.stdout.isatty() else 140)
stderr = Console(stderr=True)


def _progress_bar(path: Path):
    """A byte-driven progress bar on stderr when it is a terminal; else a no-op callback."""
    if not sys.stderr.isatty():
        return None, None
    bar = Progress("[progress.description]{task.description}", BarColumn(), DownloadColumn(),
                   TimeRemainingColumn(), console=stderr, transient=True)
    task = bar.add_task(f"reading {path.name}", total=path.stat().st_size)
    return bar, lambda done: bar.update(task, completed=done)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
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
                   "for MCAP; CSV headers 'name [unit]' need none.")
@click.option("--aircraft", help="Aircraft TOML (mass [kg], Ixx Iyy Izz Ixz [kg m^2]) or a "
                                 "built-in name (bo105). Default: the map's aircraft; without "
                                 "one, no forces and moments.")
@click.option("--rate", type=click.FloatRange(min=0, min_open=True),
              help="Output sample rate [Hz]. Default: the highest mapped rate.")
@click.option("--strict", is_flag=True,
              help="Fail on a truncated or damaged recording instead of keeping what is readable.")
@click.option("--quiet", is_flag=True, help="Do not print the ingest report.")
def ingest(recording: Path, output: Path, mapping: Path | None, aircraft: str | None,
           rate: float | None, strict: bool, quiet: bool) -> None:
    """Turn RECORDING (.mcap or .csv) into a flight table and print the ingest report."""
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
    write_flight(table, output)
    if not quiet:
        ingest_report(table).render(stdout)
        stdout.print(f"wrote {output} ({table.num_rows} rows, {table.num_columns} columns)")


@cli.command()
@click.option("-o", "--output-dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("out"), show_default=True, help="Folder for what the demo writes.")
def demo(output_dir: Path) -> None:
    """Run the pipeline on the bundled fixture flight and print what it found."""
    recording = FIXTURES / "demo_flight.mcap"
    if not recording.is_file():
        raise FlightLogError(f"{recording}: bundled fixture missing (run tools/make_fixtures.py)")
    output_dir.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlightLogWarning)
        table = read_flight(recording, FIXTURES / "demo_flight.map.toml")
    output = write_flight(table, output_dir / "demo_flight.parquet")
    ingest_report(table).render(stdout)
    stdout.print(f"wrote {output} ({table.num_rows} rows, {table.num_columns} columns)")


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the CLI and map outcomes to exit codes."""
    args = sys.argv[1:] if argv is None else argv
    verbose = "--verbose" in args
    try:
        cli.main(args=args, prog_name="flightlog", standalone_mode=False)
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
