"""Frequency responses in the review: each response table as its Bode plot and its summary.

Rerun plots only against a timeline, which cannot be logarithmic in frequency, so a response
is shown as the Bode picture ``flightlog frequency-response --plot`` draws (magnitude, phase
and coherence over log frequency, conditioned pairs marked), logged as an image, with a
markdown summary beside it: each pair's ratio unit, its coherent range and its coherence.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr

from flightlog.errors import ReviewError
from flightlog.review import paths


def check_responses(responses: Mapping[str, pd.DataFrame | str | Path] | None
                    ) -> dict[str, pd.DataFrame]:
    """Response tables by name (a file's stem where a path is given), read and checked.

    Raises
    ------
    ReviewError
        A table without the response columns, or without rows.
    """
    from flightlog.frequency.response import COLUMNS, read_response

    out = {}
    for name, response in (responses or {}).items():
        frame = read_response(response) if isinstance(response, (str, Path)) else response
        missing = [c for c in COLUMNS if c not in frame]
        if missing:
            raise ReviewError(f"response {name}: lacks column {', '.join(missing)}")
        if frame.empty:
            raise ReviewError(f"response {name}: has no rows")
        out[str(name)] = frame
    return out


def send_responses(recording: rr.RecordingStream, responses: dict[str, pd.DataFrame]
                   ) -> list[str]:
    """Log each response's Bode picture and summary (static); return their names."""
    from flightlog.frequency.plot import bode_plot

    for name, frame in responses.items():
        with tempfile.TemporaryDirectory() as folder:
            picture = bode_plot(frame, Path(folder) / "bode.png", title=name)
            png = picture.read_bytes()
        recording.log(paths.response(name), rr.EncodedImage(contents=png,
                                                            media_type="image/png"),
                      static=True, strict=True)
        recording.log(paths.response(name, "summary"),
                      rr.TextDocument(summary(name, frame), media_type=rr.MediaType.MARKDOWN),
                      static=True, strict=True)
    return list(responses)


def summary(name: str, frame: pd.DataFrame) -> str:
    """Markdown: per input-output pair its ratio unit, frequency range, the range where its
    coherence is at least 0.6, and its median coherence there."""
    from flightlog.frequency.cost import MIN_COHERENCE

    units = frame.attrs.get("ratio_units", {})
    lines = [f"# {name}", "",
             f"| input | output | unit | frequencies [rad/s] | coherence >= {MIN_COHERENCE} "
             "[rad/s] | median coherence there | conditioned |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for (source, output), rows in frame.groupby(["input", "output"], sort=False):
        omega = rows["frequency_rad_s"].to_numpy()
        coherence = rows["coherence"].to_numpy()
        coherent = coherence >= MIN_COHERENCE
        band = (f"{omega[coherent][0]:.3g}-{omega[coherent][-1]:.3g}" if coherent.any()
                else "none")
        median = f"{np.median(coherence[coherent]):.2f}" if coherent.any() else ""
        conditioned = "yes" if bool(rows["conditioned"].iloc[0]) else "no"
        lines.append(f"| {source} | {output} | {units.get(f'{source}->{output}', '?')} | "
                     f"{omega.min():.3g}-{omega.max():.3g} | {band} | {median} | "
                     f"{conditioned} |")
    return "\n".join(lines) + "\n"
