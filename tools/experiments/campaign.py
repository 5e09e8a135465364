"""Derivative schedules of a simulated campaign: the BO 105 flown at 11 speeds, 20-70 m/s.

Each flight is ``flightlog simulate --model level1-linear`` with a 3211 on each control and
1 % sensor noise (the level-1 model's own linearization at that speed is its truth); the
campaign goes through ``flightlog.batch`` and ``flightlog schedule`` against the
mean speed V, and the schedule of each of the 25 primary derivatives is scored against the
truth of each flight, read at the speed that flight was flown.

    python tools/experiments/campaign.py [--speeds 11] [--workers 2] [--keep DIR]

Writes ``docs/experiments/campaign.md`` with ``campaign_primary.png`` (the 25 primary
derivatives) and ``campaign_paper.png`` (Y_u, M_u, Z_theta0 as in the seed paper's Figs.
7-11), and prints every figure.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from flightlog.campaign.run import batch
from flightlog.campaign.schedule import (
    plot_schedules,
    schedule_campaign,
    summary,
    truth_errors,
)
from flightlog.cli import main as flightlog_main
from flightlog.estimation import PRIMARY

DOCS = Path(__file__).resolve().parents[2] / "docs" / "experiments"
CONTROLS = ("theta0", "theta1s", "theta1c", "theta0tr")
PAPER_DERIVATIVES = ("Y_u", "M_u", "Z_theta0")  # the seed paper's Figs. 7-11
NOISE = 0.01
MEDIAN_BAR, P90_BAR = 0.03, 0.10
DRIFT = 2.0  # [m/s] mean speed off the trim speed that the page names


def simulate_command(speed: float, seed: int, path: Path) -> list[str]:
    """The ``flightlog simulate`` arguments of one flight of the campaign."""
    inputs = [arg for control in CONTROLS for arg in ("--input", f"3211:{control}")]
    return ["simulate", "--model", "level1-linear", "--speed", f"{speed:g}", *inputs,
            "--noise", f"{NOISE:g}", "--seed", str(seed), "-o", str(path)]


def fly_campaign(folder: Path, speeds: np.ndarray) -> list[Path]:
    """Fly one flight per speed into ``folder`` (``bo105_<speed>.mcap``, seed = its index)."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for seed, speed in enumerate(speeds):
        path = folder / f"bo105_{speed:g}.mcap"
        with contextlib.redirect_stdout(io.StringIO()):  # its "wrote ..." line
            code = flightlog_main(simulate_command(speed, seed, path))
        if code:
            raise RuntimeError(f"flightlog {' '.join(simulate_command(speed, seed, path))} "
                               f"exited {code}")
        paths.append(path)
    return paths


def run(work: Path, speeds: np.ndarray, names=PRIMARY, workers: int = 2,
        scatters: tuple[str, ...] = ("fitted",)):
    """Fly, batch and schedule; return the manifest and, for each ``scatter`` variant of
    the smoother, the schedule table, the fitted schedules and the errors
    (:func:`flightlog.campaign.schedule.truth_errors`)."""
    fly_campaign(work / "flights", speeds)
    manifest = batch([work / "flights"], work / "campaign", workers=workers,
                     per_segment=False)
    variants = {}
    for scatter in scatters:
        table, schedules = schedule_campaign(work / "campaign", against="V",
                                             names=list(names), scatter=scatter)
        variants[scatter] = (table, schedules, truth_errors(table, schedules))
    return manifest, variants


def markdown(frame: pd.DataFrame, digits: int = 3) -> str:
    lines = ["| " + " | ".join(frame.columns) + " |", "|" + " --- |" * len(frame.columns)]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(
            f"{v:.{digits}g}" if isinstance(v, float | np.floating) else str(v)
            for v in row) + " |")
    return "\n".join(lines)


def figures(errors: pd.DataFrame) -> dict[str, float]:
    """Median and 90th percentile of the schedules' and the estimates' errors. [-]"""
    return {"median": float(errors["schedule_error"].median()),
            "p90": float(errors["schedule_error"].quantile(0.9)),
            "estimate_median": float(errors["estimate_error"].median()),
            "estimate_p90": float(errors["estimate_error"].quantile(0.9)),
            "count": len(errors)}


def by_derivative(errors: pd.DataFrame, overview: pd.DataFrame) -> pd.DataFrame:
    grouped = errors.groupby("derivative", sort=False)
    table = pd.DataFrame({
        "schedule median [%]": 100 * grouped["schedule_error"].median(),
        "schedule max [%]": 100 * grouped["schedule_error"].max(),
        "estimates median [%]": 100 * grouped["estimate_error"].median(),
        "estimates max [%]": 100 * grouped["estimate_error"].max(),
        "truth min": grouped["truth"].min(), "truth max": grouped["truth"].max()})
    smoothness = overview.set_index("derivative")
    table["length scale [m/s]"] = smoothness["length scale"]
    table["scatter"] = smoothness["scatter"]
    table.insert(0, "unit", smoothness["unit"])
    return table.reset_index()


def trim_speed(flight: str) -> float:
    """Trim speed of a flight of :func:`fly_campaign` from its id (``bo105_<speed>-<hash>``)."""
    return float(flight.rsplit("-", 1)[0].removeprefix("bo105_"))


def by_flight(errors: pd.DataFrame) -> pd.DataFrame:
    grouped = errors.groupby("flight", sort=False)
    table = pd.DataFrame({
        "V flown [m/s]": grouped["x"].first(),
        "schedule median [%]": 100 * grouped["schedule_error"].median(),
        "schedule max [%]": 100 * grouped["schedule_error"].max(),
        "estimates median [%]": 100 * grouped["estimate_error"].median()}).reset_index()
    table.insert(1, "trim speed [m/s]", table["flight"].map(trim_speed))
    return table.sort_values("trim speed [m/s]")


def bar_text(found: dict[str, float]) -> str:
    return (f"median {100 * found['median']:.2f} % (bar {100 * MEDIAN_BAR:g} %: "
            f"{'met' if found['median'] <= MEDIAN_BAR else 'not met'}), 90th percentile "
            f"{100 * found['p90']:.2f} % (bar {100 * P90_BAR:g} %: "
            f"{'met' if found['p90'] <= P90_BAR else 'not met'})")


def write_page(speeds, found, derivative_table, flight_table, seconds, workers) -> str:
    """The page; ``found``, ``derivative_table`` by scatter variant (fitted, stated)."""
    worst = derivative_table["fitted"].sort_values("schedule max [%]", ascending=False)
    largest = ", ".join(f"{row['derivative']} {row['schedule max [%]']:.1f} %"
                        for _, row in worst.head(3).iterrows())
    drifted = flight_table[(flight_table["V flown [m/s]"]
                            - flight_table["trim speed [m/s]"]).abs() > DRIFT]
    lines = [
        "# Campaign: derivative schedules against speed",
        "",
        f"Generated by `python tools/experiments/campaign.py --speeds {len(speeds)} --workers "
        f"{workers}` ({seconds:.0f} s on this machine).",
        "",
        "On a campaign of one's own:",
        "",
        "```sh",
        "flightlog batch FLIGHTS/ -o CAMPAIGN/",
        "flightlog schedule CAMPAIGN/ --against V --derivatives X_u,M_q -o schedule.csv "
        "--plot schedule.png --review schedule.rrd",
        "```",
        "",
        "`schedule.csv` has one row per estimate, per schedule point and per truth "
        "(`kind` estimate, schedule or truth): `x` in `against_unit`, and `value`, `std`, "
        "`lower`, `upper` in the derivative's `unit` (an estimate's 95 % interval, or the "
        "schedule's 95 % band). The schedule is given on 101 speeds spanning the flights "
        "and at each flight's own speed. The review opens on a `schedules` tab, one plot per "
        "derivative over a `V [cm/s]` timeline.",
        "",
        "## Set-up",
        "",
        f"- {len(speeds)} flights of the BO 105 at trim speeds "
        f"{', '.join(f'{s:g}' for s in speeds)} m/s, each "
        "`flightlog simulate --model level1-linear --speed S --input 3211:theta0 --input "
        "3211:theta1s --input 3211:theta1c --input 3211:theta0tr --noise 0.01 --seed k` "
        "(k = 0, 1, ... in speed order): linear aerodynamics with the level-1 model's own "
        "linearization at S, so each flight's `.truth.json` holds the derivatives it was "
        "flown with, in the estimates' normalization (forces per unit mass, moments per axis "
        "inertia); the holding pilot, six logger topics at 50-200 Hz, 1 % sensor noise.",
        "- `flightlog.batch` on the folder (Dask LocalCluster of "
        f"{workers} workers): RBFN delta method on all the 3211s of each flight together "
        "(the whole-record estimate, `segment == \"\"`), V the mean speed over the samples "
        "estimated on.",
        "- `flightlog schedule CAMPAIGN --against V` (`flightlog.campaign.schedule`): per "
        "derivative a Gaussian process through the estimates, each with its own variance "
        "std^2 as noise, kernel `s^2 exp(-(x - x')^2 / 2 l^2) + n^2 delta` on V scaled to "
        "0..1; `s`, the length scale `l` (the schedule's smoothness) and the scatter `n` "
        "between flights beyond their stated std chosen by maximum marginal likelihood "
        "(`--scatter fitted`, the default). Band: the posterior 95 % interval of the "
        "schedule. Beside it `--scatter stated`: no `n`, each estimate's std is its whole "
        "uncertainty.",
        "- Score: `|schedule(V_i) / truth_i - 1|` at the V of every flight i, for the "
        f"{len(PRIMARY)} primary derivatives (`flightlog.estimation.PRIMARY`), "
        f"{found['fitted']['count']} pairs; beside it the same for each flight's own "
        "estimate.",
        "",
        "## Result",
        "",
        f"**Schedules (default, `--scatter fitted`) against the truth: "
        f"{bar_text(found['fitted'])}.** With `--scatter stated`: "
        f"{bar_text(found['stated'])}. The estimates themselves: median "
        f"{100 * found['fitted']['estimate_median']:.2f} %, 90th percentile "
        f"{100 * found['fitted']['estimate_p90']:.2f} %.",
        "",
        "![the 25 primary derivatives against speed](campaign_primary.png)",
        "",
        "The seed paper's Figs. 7-11 show Y_u, M_u and Z_theta0 against speed; here from the "
        "3211 flights (the paper's came from trim points):",
        "",
        "![Y_u, M_u, Z_theta0 against speed](campaign_paper.png)",
        "",
        "With `--scatter stated`:",
        "",
        "![the 25 primary derivatives, scatter stated](campaign_primary_stated.png)",
        "",
        "## By derivative",
        "",
        "Relative errors over the flights, `--scatter fitted`; length scale `l` [m/s] and "
        "scatter `n` [the derivative's unit] as fitted.",
        "",
        markdown(derivative_table["fitted"]),
        "",
        "## By flight",
        "",
        "V flown is the mean speed over the 3211s, as the campaign records it; the truth "
        "is the linearization at the trim speed.",
        "",
        markdown(flight_table),
        "",
        "## What the figures say",
        "",
        f"- The largest errors (`--scatter fitted`, worst flight): {largest}. A relative "
        "error is large where the truth is small: derivatives that pass near zero within "
        "the speed range (X_w, M_w) score a large fraction of a small number.",
        f"- Flights flown more than {DRIFT:g} m/s from their trim speed on average over "
        "their 3211s (the holding pilot does not hold speed through every input): "
        + (", ".join(f"{r['flight']} (trim {r['trim speed [m/s]']:g} m/s, flown "
                     f"{r['V flown [m/s]']:.1f} m/s)" for _, r in drifted.iterrows())
           or "none") + ". The linear model's derivatives stay those of the trim speed "
        "however far the aircraft drifts, so such a flight's estimates stand at a speed "
        "whose truth is another. The fitted scatter `n` takes that disagreement as "
        "scatter between flights, smooths over it for every speed and widens the band. "
        "With `--scatter stated` the schedule must pass within the tiny stated std of "
        "two flights that stand close in speed and disagree: the marginal likelihood "
        "then picks a short length scale, and the schedule rings between the flights "
        "with a band that balloons there (third figure). It scores better only because "
        "it is read at the flown speeds, where it goes through the estimates; between "
        "them the fitted scatter gives the schedule to use. `stated` is for estimates "
        "whose std is known to hold the whole flight-to-flight scatter.",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=int, default=11, help="Flights, 20-70 m/s.")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--keep", type=Path, help="Folder for the flights and the campaign.")
    args = parser.parse_args()
    speeds = np.linspace(20.0, 70.0, args.speeds)
    names = list(dict.fromkeys([*PRIMARY, *PAPER_DERIVATIVES]))
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as scratch:
        work = args.keep or Path(scratch)
        manifest, variants = run(work, speeds, names, args.workers, ("fitted", "stated"))
    seconds = time.monotonic() - started
    found, derivative_table = {}, {}
    for scatter, (table, schedules, errors) in variants.items():
        primary = errors[errors["derivative"].isin(PRIMARY)]
        found[scatter] = figures(primary)
        derivative_table[scatter] = by_derivative(primary, summary(table, schedules))
    flight_table = by_flight(variants["fitted"][2].query("derivative in @PRIMARY"))
    DOCS.mkdir(parents=True, exist_ok=True)
    for scatter, name in (("fitted", "campaign_primary.png"),
                          ("stated", "campaign_primary_stated.png")):
        table = variants[scatter][0]
        plot_schedules(table[table["derivative"].isin(PRIMARY)], DOCS / name,
                       f"{len(speeds)} simulated BO 105 flights: schedules of the primary "
                       f"derivatives against speed (--scatter {scatter})")
    table = variants["fitted"][0]
    plot_schedules(table[table["derivative"].isin(PAPER_DERIVATIVES)],
                   DOCS / "campaign_paper.png", "as the seed paper's Figs. 7-11")
    (DOCS / "campaign.md").write_text(write_page(speeds, found, derivative_table,
                                                 flight_table, seconds, args.workers))
    pd.set_option("display.width", 200)
    print(manifest[["flight", "status"]].to_string(index=False))
    print(derivative_table["fitted"].to_string(index=False))
    print(flight_table.to_string(index=False))
    for scatter, figure in found.items():
        print(f"--scatter {scatter}: schedules against the truth over {figure['count']} "
              f"pairs: {bar_text(figure)}")
    print(f"estimates: median {100 * found['fitted']['estimate_median']:.2f} %, 90th "
          f"percentile {100 * found['fitted']['estimate_p90']:.2f} % ({seconds:.0f} s)")
    print(f"wrote {DOCS / 'campaign.md'}")


if __name__ == "__main__":
    main()
