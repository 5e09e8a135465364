"""Scoring segmentation against the truth of a schedule."""

from __future__ import annotations

import pandas as pd


def score(found: pd.DataFrame, truth: pd.DataFrame, min_iou: float = 0.8) -> dict:
    """Match detections to the truth: right kind and axis, intersection over union >= min_iou."""
    manoeuvres = found[found["kind"] != "trim"].reset_index(drop=True)
    used, matched = set(), 0
    for _, true in truth.iterrows():
        for index, row in manoeuvres.iterrows():
            if index in used or row["axis"] != true["axis"] or row["kind"] != true["kind"]:
                continue
            overlap = min(row["t_end"], true["t_end"]) - max(row["t_start"], true["t_start"])
            union = max(row["t_end"], true["t_end"]) - min(row["t_start"], true["t_start"])
            if overlap / union >= min_iou:
                used.add(index)
                matched += 1
                break
    return {"truth": len(truth), "found": matched, "detections": len(manoeuvres),
            "spurious": len(manoeuvres) - matched}
