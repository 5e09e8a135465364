"""Reading back what a Rerun recording's saved blueprint shows."""

from __future__ import annotations

from pathlib import Path

from rerun.chunk import RrdReader


def blueprint_views(path: Path) -> tuple[dict[str, dict], list[str]]:
    """The views of the recording's blueprint by name (origin, kind, and the properties the
    blueprint sets: time ranges, legend, axes), and the time panel's timelines. Of several
    blueprints (a live session sends one whenever its layout grows), the last sent, which the
    viewer shows."""
    reader = RrdReader(path)
    blueprint = max(reader.blueprints(), key=lambda store: _first_row_id(reader, store))
    assert blueprint.application_id == "flightlog"
    parts: dict[str, dict] = {}
    timelines: list[str] = []
    for chunk in reader.stream(store=blueprint).to_chunks():
        batch = chunk.to_record_batch()
        entity = str(chunk.entity_path)
        if "TimePanelBlueprint:timeline" in batch.schema.names:
            timelines += batch.column("TimePanelBlueprint:timeline").to_pylist()[0]
        if not entity.startswith("/view/"):
            continue
        view = parts.setdefault(entity.split("/")[2], {})
        for name in batch.schema.names:
            if ":" in name and not name.startswith("rerun."):
                view[name.split(":", 1)[1] if "ViewBlueprint" in name else name] = \
                    batch.column(name).to_pylist()[0]
    return {v["display_name"][0]: v for v in parts.values() if "display_name" in v}, timelines


def _first_row_id(reader: RrdReader, store) -> bytes:
    """The first row id of ``store``: a time-ordered id, big-endian, so later sorts higher."""
    first = next(iter(reader.stream(store=store).to_chunks())).to_record_batch()
    return first.column("rerun.controls.RowId")[0].as_py()
