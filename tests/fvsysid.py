"""The ATTAS record of Jategaonkar's FVSysID data (shared/flight-data), as a CSV with unit headers.

Channel list and units from ``fvsysid/README.txt`` (ATTAS, 45 channels). Channels with a
flight-table meaning get its name; the others keep theirs.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
ATTAS_AIL_RUD = SHARED / "flight-data" / "fvsysid" / "fAttasAilRud1.asc"

# (header written to the CSV, channel in README.txt, unit there)
ATTAS_CHANNELS = [
    ("time [s]", "T", "s"), ("ax [m/s^2]", "AXCG", "M/S**2"), ("ay [m/s^2]", "AYCG", "M/S**2"),
    ("az [m/s^2]", "AZCG", "M/S**2"), ("AYCKP [m/s^2]", "AYCKP", "M/S**2"),
    ("AZCKP [m/s^2]", "AZCKP", "M/S**2"), ("p [deg/s]", "PRGX", "DEG/S"),
    ("q [deg/s]", "QRGY", "DEG/S"), ("r [deg/s]", "RRGZ", "DEG/S"), ("phi [deg]", "PHI", "DEG"),
    ("theta [deg]", "THE", "DEG"), ("psi [deg]", "PSI", "DEG"), ("alpha [deg]", "ALCG", "DEG"),
    ("beta [deg]", "BECG", "DEG"), ("VTAS [m/s]", "VTASCG", "M/S"), ("HQNH [ft]", "HQNH", "ft"),
    ("pdot [deg/s^2]", "PDOT", "DEG/S2"), ("qdot [deg/s^2]", "QDOT", "DEG/S2"),
    ("rdot [deg/s^2]", "RDOT", "DEG/S2"), ("HRADIO [m]", "HRADIO", "M"),
    ("VCAS [m/s]", "VCAS", "M/S"), ("DELV [deg]", "DELV", "DEG"), ("IHTRM [deg]", "IHTRM", "DEG"),
    ("N1T1L [percent]", "N1T1L", "%"), ("N1T2R [percent]", "N1T2R", "%"),
    ("DLC_L [deg]", "DLC_L", "DEG"), ("DLC_R [deg]", "DLC_R", "DEG"),
    ("DAIL_L [deg]", "DAIL_L", "DEG"), ("DAIL_R [deg]", "DAIL_R", "DEG"),
    ("DRUD [deg]", "DRUD", "DEG"), ("MACH [-]", "MACH", "-"), ("SAT [K]", "SAT", "K"),
    ("PSTAT [hPa]", "PSTAT", "hPa"), ("RHO [kg/m^3]", "RHO", "Kg/m3"),
    ("PHLAT [deg]", "PHLAT", "DEG"), ("LALON [deg]", "LALON", "DEG"), ("FN_L [N]", "FN_L", "N"),
    ("FN_R [N]", "FN_R", "N"), ("FUELUS [kg]", "FUELUS", "KG"),
    ("BEDOT [deg/s]", "BEDOT", "DEG/S"), ("FW [-]", "FW", "-"),
    ("ALDOT [deg/s]", "ALDOT", "DEG/S"), ("FLAP [deg]", "FLAP", "DEG"),
    ("DSPL_L [deg]", "DSPL_L", "DEG"), ("DSPL_R [deg]", "DSPL_R", "DEG"),
]


def require(path: Path) -> Path:
    """``path``, or skip the test where the shared data is absent (never on CI: fail there)."""
    if not path.is_file():
        if os.environ.get("CI"):
            pytest.fail(f"{path}: shared flight data missing on CI")
        pytest.skip(f"{path}: shared flight data not beside this checkout")
    return path


def attas_to_csv(source: Path, target: Path) -> np.ndarray:
    """Write the ATTAS ``.asc`` record as CSV with ``name [unit]`` headers; return its data."""
    data = np.loadtxt(source)
    assert data.shape[1] == len(ATTAS_CHANNELS), "ATTAS record has 45 channels"
    header = ",".join(h for h, _, _ in ATTAS_CHANNELS)
    np.savetxt(target, data, delimiter=",", header=header, comments="", fmt="%.9g")
    return data
