"""Verification: predict the loads of other manoeuvres from estimated derivatives.

Derivatives identified on one kind of input (3211s) are checked on data not used to identify
them (frequency sweeps), as in Fu and Kaletka and the seed paper (Tables 9-11). Each segment's
loads are predicted by the linear model about the trim just before it::

    F(t) = F_trim + sum_i (dF/dx_i) (x_i(t) - x_i,trim)

and compared with the measured loads by Theil's inequality coefficient and R^2, both on the
perturbations from trim (the trim itself would flatter any model).

References
----------
[1] R. V. Jategaonkar, *Flight Vehicle System Identification*, 2nd ed., AIAA, 2015, Sec. 11.3.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
from matplotlib.figure import Figure

from estimator import r2_score, theil_inequality
from flightlog.atomic import atomic_output
from flightlog.errors import SignalNotFoundError, VerificationError
from flightlog.estimation import TRIM_WINDOW


def predict_segment(frame: pd.DataFrame, derivatives: pd.DataFrame, segment) -> pd.DataFrame:
    """Measured and predicted perturbation of each output over one segment.

    Parameters
    ----------
    frame : pandas.DataFrame
        The flight table.
    derivatives : pandas.DataFrame
        Rows with ``output``, ``input`` and ``dimensional`` [output unit per input unit].
    segment : row with ``t_start`` and ``analysis_end`` [s]

    Returns
    -------
    pandas.DataFrame
        ``time`` and, per output, ``<output>`` (measured) and ``<output>_predicted``, both as
        perturbations from the trim.
    """
    time = frame["time"].to_numpy()
    inside = (time >= segment.t_start) & (time <= segment.analysis_end)
    before = (time >= segment.t_start - TRIM_WINDOW) & (time < segment.t_start)
    if before.sum() < 3:
        before = inside & (time < segment.t_start + 0.2)
    columns = sorted(set(derivatives["output"]) | set(derivatives["input"]))
    missing = [c for c in columns if c not in frame]
    if missing:
        raise SignalNotFoundError(f"flight table has no column {', '.join(missing)} "
                                  "that the derivatives need")
    trim = frame.loc[before, columns].mean()  # the mean, being linear, keeps F_trim = F(x_trim)
    out = {"time": time[inside]}
    for output, rows in derivatives.groupby("output", sort=False):
        measured = frame.loc[inside, output].to_numpy() - trim[output]
        predicted = np.zeros(inside.sum())
        for row in rows.itertuples():
            predicted += row.dimensional * (frame.loc[inside, row.input].to_numpy()
                                            - trim[row.input])
        out[output] = measured
        out[f"{output}_predicted"] = predicted
    return pd.DataFrame(out)


def verify(table: pa.Table | pd.DataFrame, derivatives: pd.DataFrame, segments: pd.DataFrame,
           method: str = "rbfn") -> tuple[pd.DataFrame, list[pd.DataFrame]]:
    """Theil inequality coefficient and R^2 of each output over the chosen segments.

    Parameters
    ----------
    table : pyarrow.Table or pandas.DataFrame
        The flight table.
    derivatives : pandas.DataFrame
        Derivatives table (``flightlog estimate``); rows of ``method`` are used.
    segments : pandas.DataFrame
        Segments to predict (``t_start``, ``analysis_end`` [s]).
    method : str
        Which method's derivatives to use.

    Returns
    -------
    metrics : pandas.DataFrame
        Per output: ``theil`` [-] (0 perfect, 1 worst), ``r2`` [-], ``samples``.
    predictions : list of pandas.DataFrame
        Per segment, from :func:`predict_segment`.
    """
    frame, chosen = of_method(table, derivatives, segments, method)
    predictions = [predict_segment(frame, chosen, row) for row in segments.itertuples()]
    return pooled_metrics(predictions, dict.fromkeys(chosen["output"])), predictions


def of_method(table: pa.Table | pd.DataFrame, derivatives: pd.DataFrame,
              segments: pd.DataFrame, method: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The flight table as a DataFrame and the rows of ``method``.

    Raises
    ------
    VerificationError
        No derivatives of ``method``, or no segment to verify on.
    """
    frame = table.to_pandas() if isinstance(table, pa.Table) else table
    chosen = derivatives[derivatives["method"] == method]
    if chosen.empty:
        raise VerificationError(f"no derivatives of method {method!r} "
                                f"(have: {', '.join(sorted(set(derivatives['method'])))})")
    if segments.empty:
        raise VerificationError("no segment to verify on")
    return frame, chosen


def pooled_metrics(predictions: list[pd.DataFrame], outputs) -> pd.DataFrame:
    """Theil's U, R^2 and the sample count of each of ``outputs`` over the segments'
    ``<output>`` and ``<output>_predicted`` columns pooled."""
    pooled = pd.concat(predictions, ignore_index=True)
    return pd.DataFrame([
        {"output": output,
         "theil": theil_inequality(pooled[output], pooled[f"{output}_predicted"]),
         "r2": float(r2_score(pooled[output], pooled[f"{output}_predicted"])),
         "samples": len(pooled)} for output in outputs])


def plot_verification(predictions: list[pd.DataFrame], metrics: pd.DataFrame,
                      path: str | Path, units: dict[str, str] | None = None) -> Path:
    """A PNG of measured against predicted perturbations, one panel per output, atomically."""
    outputs = list(metrics["output"])
    figure = Figure(figsize=(10, 2.2 * len(outputs)))
    axes = figure.subplots(len(outputs), 1, squeeze=False)
    pooled = pd.concat(predictions, ignore_index=True)
    sample = np.arange(len(pooled))
    for axis, row in zip(axes[:, 0], metrics.itertuples(), strict=True):
        axis.plot(sample, pooled[row.output], color="black", lw=1.0, label="measured")
        axis.plot(sample, pooled[f"{row.output}_predicted"], color="tab:red", lw=1.0,
                  label="predicted")
        unit = (units or {}).get(row.output, "")
        axis.set_ylabel(f"d{row.output} [{unit}]" if unit else f"d{row.output}")
        axis.set_title(f"{row.output}: Theil {row.theil:.3f}, R^2 {row.r2:.3f}", fontsize=9)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("sample in the verification segments")
    figure.tight_layout()
    path = Path(path)
    with atomic_output(path) as temporary:
        figure.savefig(temporary, format="png", dpi=100)
    return path
