"""Random flight-test schedules with known manoeuvres: the truth for segmentation.

A schedule flies one control at a time with trim between, as flight tests do, with the
imperfections of real inputs: measurement noise up to 5 % of the input amplitude, 0.1-0.2 s
ramps, pilot-flown plateaus up to 20 % off the ideal ratios, a trim that drifts between
manoeuvres, and small off-axis activity. The input shapes are those of
:mod:`flightlog.sim.inputs`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from flightlog.schema import CONTROLS
from flightlog.sim.inputs import frequency_sweep, multistep, off_axis_activity

RATE = 100.0  # [Hz]
TRIM = {"theta0": 0.21, "theta1s": -0.07, "theta1c": 0.02, "theta0tr": 0.10}  # [rad]


def random_control_flight(
    seed: int, manoeuvres: int = 6, noise: float | None = None
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Control histories of ``manoeuvres`` random inputs at 100 Hz, and the truth.

    Parameters
    ----------
    seed : int
        Everything random follows from it.
    manoeuvres : int
        How many inputs.
    noise : float, optional
        Measurement noise as a fraction of a 1.5 deg input; default random in 0-5 %.

    Returns
    -------
    flight : pandas.DataFrame
        ``time`` [s] and the four controls [rad].
    truth : pandas.DataFrame
        One row per manoeuvre: ``kind axis t_start t_end amplitude dt_unit f_min f_max``
        (span of the input itself, [s]; [rad]; [s]; [rad/s]).
    """
    rng = np.random.default_rng(seed)
    noise = rng.uniform(0.0, 0.05) if noise is None else noise
    plan, t_now = [], rng.uniform(4.0, 8.0)
    for _ in range(manoeuvres):
        kind = rng.choice(["3211", "doublet", "sweep", "step"], p=[0.35, 0.25, 0.2, 0.2])
        axis = str(rng.choice(CONTROLS))
        amplitude = np.deg2rad(rng.uniform(0.8, 2.5)) * rng.choice([-1.0, 1.0])
        ramp = rng.uniform(0.1, 0.2)
        entry = {
            "kind": str(kind),
            "axis": axis,
            "t_start": t_now,
            "amplitude": abs(amplitude),
            "ramp": ramp,
            "dt_unit": np.nan,
            "f_min": np.nan,
            "f_max": np.nan,
        }
        if kind in ("3211", "doublet"):
            unit = rng.uniform(0.3, 0.8)
            ideal = np.array([3, 2, 1, 1.0]) if kind == "3211" else np.array([1, 1.0])
            widths = unit * ideal * rng.uniform(0.8, 1.2, ideal.size)
            levels = amplitude * np.resize([1.0, -1.0], ideal.size)
            entry |= {"dt_unit": unit, "levels": levels, "widths": widths}
            length = widths.sum() + ramp
        elif kind == "step":
            hold = rng.uniform(2.0, 5.0)
            entry |= {"levels": np.array([amplitude]), "widths": np.array([hold])}
            length = hold + ramp
        else:
            length = rng.uniform(25.0, 45.0)
            entry |= {
                "f_min": rng.uniform(0.8, 1.5),
                "f_max": rng.uniform(8.0, 12.0),
                "sweep_time": length,
            }
        entry["t_end"] = t_now + length
        plan.append(entry)
        t_now += length + rng.uniform(5.0, 9.0)
    duration = t_now
    t = np.arange(0.0, duration, 1.0 / RATE)
    controls = {}
    # the pilot re-trims between manoeuvres: each axis drifts by up to 0.2 deg during the trim
    # after a manoeuvre, and holds still during the next one
    ends = np.array([p["t_end"] for p in plan])
    starts = np.array([p["t_start"] for p in plan[1:]] + [duration])
    for axis in CONTROLS:
        shifts = rng.uniform(-1.0, 1.0, len(plan)) * np.deg2rad(0.2)
        drift = sum(
            shift * np.clip((t - end) / (start - end), 0.0, 1.0)
            for shift, end, start in zip(shifts, ends, starts, strict=True)
        )
        activity = off_axis_activity(np.deg2rad(0.03), random_state=rng)(t)
        controls[axis] = TRIM[axis] + drift + activity
    for p in plan:
        if p["kind"] == "sweep":
            shape = frequency_sweep(
                t, p["amplitude"], p["f_min"], p["f_max"], p["sweep_time"], start=p["t_start"]
            )
        else:
            shape = multistep(t, p["levels"], p["widths"], p["t_start"], p["ramp"])
        controls[p["axis"]] = controls[p["axis"]] + shape
    for axis in CONTROLS:
        controls[axis] = controls[axis] + rng.normal(0.0, noise * np.deg2rad(1.5), t.size)
    frame = pd.DataFrame({"time": t, **controls})
    truth = pd.DataFrame(plan)[
        ["kind", "axis", "t_start", "t_end", "amplitude", "dt_unit", "f_min", "f_max"]
    ]
    return frame, truth
