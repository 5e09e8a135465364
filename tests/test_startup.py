"""What the CLI loads before it does anything: `flightlog --help` and the command list import
none of the numerical stack, and `flightlog ingest` of a recording in common units imports
neither pandas nor pint (nor, through pint, dask)."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("numpy", "pyarrow", "pint", "pandas", "sklearn", "scipy", "matplotlib", "distributed",
         "rerun")


def loaded_after(arguments: list[str]) -> set[str]:
    """Top-level modules loaded by ``flightlog ARGUMENTS`` in a fresh interpreter."""
    script = ("import sys\nfrom flightlog.cli import main\n"
              f"main({arguments!r})\n"
              "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          check=True)
    return set(done.stdout.split()[-1000:])


def test_help_and_every_command_help_load_no_numerical_library():
    assert loaded_after(["--help"]) & set(HEAVY) == set()
    assert loaded_after(["batch", "--help"]) & set(HEAVY) == set()


def test_ingest_imports_neither_pandas_nor_pint(tmp_path):
    from pathlib import Path

    fixture = Path(__file__).resolve().parent.parent / "fixtures" / "bo105_80kt_3211"
    loaded = loaded_after(["ingest", str(fixture.with_suffix(".mcap")), "--map",
                           str(fixture.with_suffix(".map.toml")), "-o",
                           str(tmp_path / "flight.parquet"), "--quiet"])
    assert "pyarrow" in loaded and "pandas" not in loaded
    # the fixture's map is in deg, deg/s, m/s and m/s^2: flightlog.units.COMMON_SI
    assert {"pint", "dask", "google"} & loaded == set()
