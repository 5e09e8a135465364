"""Regenerate docs/sim: the level-1 BO 105 derivatives set beside Padfield's Helisim.

Usage::

    python tools/compare_helisim.py [--out docs/sim]

Writes ``helisim_comparison.md`` and one PNG per derivative group (force-state,
moment-state, force-control, moment-control). Moments are primed (Ixz folded in) on both
sides; Helisim's kinematic and gravity terms are removed first
(:func:`flightlog.sim.helisim.helisim_derivatives`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from flightlog.sim.config import load_bo105  # noqa: E402
from flightlog.sim.helisim import (  # noqa: E402
    HELISIM_SPEEDS_KT,
    helisim_derivatives,
    helisim_matrices,
    helisim_trim_attitude,
)
from flightlog.sim.linearize import (  # noqa: E402
    FORCE_NAMES,
    MOTION_NAMES,
    derivative_sweep,
    derivatives,
    system_matrices,
)
from flightlog.sim.rigid_body import CONTROL_NAMES  # noqa: E402
from flightlog.sim.trim import trim, trim_sweep  # noqa: E402

KNOT = 0.514444  # [m/s]
TARGETS = (
    "Z_w", "M_q", "L_p", "N_r", "Y_v", "Z_theta0", "M_theta1s", "L_theta1c", "N_theta0tr", "X_u",
)  # fmt: skip
TARGET_SPEEDS_KT = (40, 60, 80, 100, 120)
TOLERANCE = 0.25
GROUPS = {
    "force_state": (FORCE_NAMES[:3], MOTION_NAMES),
    "moment_state": (FORCE_NAMES[3:], MOTION_NAMES),
    "force_control": (FORCE_NAMES[:3], CONTROL_NAMES),
    "moment_control": (FORCE_NAMES[3:], CONTROL_NAMES),
}

NOTES = """\
## Where the level-1 model differs, and why

- **Model.** Padfield level 1 as in `flightlog.sim`: rigid centre-spring blades with
  quasi-steady multiblade flapping, uniform Glauert inflow, disc-averaged blade-element
  loads (all terms of the small-angle model kept), tail rotor without flapping, Padfield
  fuselage fits, tailplane and fin with the data's lift slopes, no fuselage downwash, no
  fin sidewash, no tail-rotor blockage.
- **Trim attitude above ~90 kt.** The model pitches further nose-down than Helisim
  (theta -6.6 deg here at 120 kt against -4.5, -10.7 against -6.6 deg at 140 kt, see the
  trim table). The fuselage fit's nose-down moment at zero incidence and its unstable slope
  (12752 N m/rad at 100 ft/s) must be balanced by aft hub moment, which tilts the thrust
  back and needs more nose-down attitude; the loop settles far nose-down at high speed.
  Helisim evidently carries less fuselage moment than the transcribed fits give (see the
  sensitivity section below).
- **Consequences: M_w, M_u, N_v.** The same fuselage slopes make M_w 3-4 times Helisim's at
  120-140 kt, a pitch divergence (the positive real eigenvalue in the table above), and the
  unstable fuselage yaw fit (-10028 N m/rad) leaves N_v at a fraction of Helisim's, so the
  Dutch roll is slower. M_u is small because the
  hingeless rotor's speed stability is offset by the fuselage moment change with dynamic
  pressure. For time simulations above ~100 kt prefer `simulate_linear` with the Helisim
  derivatives, or keep manoeuvres short.
- **L_r** is negative here at all speeds and small positive in Helisim. With the shaft tilted
  3 deg forward, a body yaw rate has a roll component of 0.05 r in shaft axes, and the
  rotor's roll damping acting on it outweighs the tail rotor's and fin's positive L_r.
- **Y_p, Y_r, X_q, Z_q** are small differences of large kinematic terms (W_e, U_e) in the
  Helisim tables and take Helisim's trim attitude; read them with that in mind.
- **N_r** is 4-13 % larger in magnitude than Helisim's at 40-140 kt and more near hover
  (-0.43 against -0.32), where the tail rotor dominates; the model has no fin blockage
  of the tail rotor and no tail-rotor flapping (delta-3), which Helisim may carry.
- **X_p** is negative here (-0.16 in hover) against Helisim's small positive value: the
  gyroscopic flap moment 2 p/Omega that a rolling shaft demands is carried by a cosine
  lift harmonic, and the coned disc tilts it into an aft in-plane force (about -400 N per
  rad/s in hover). Helisim's in-plane forces may not carry this coning term; we have not
  been able to check.
"""


def _fmt(value: float) -> str:
    return f"{value:.4g}"


def target_table(model: pd.DataFrame, helisim: dict[int, dict[str, float]]) -> str:
    lines = [
        "| derivative | " + " | ".join(f"{kt} kt" for kt in HELISIM_SPEEDS_KT) + " | 40-120 kt |",
        "| --- | " + " | ".join("---" for _ in HELISIM_SPEEDS_KT) + " | --- |",
    ]
    for name in TARGETS:
        cells, worst = [], 0.0
        for kt in HELISIM_SPEEDS_KT:
            ours = float(model.loc[kt, name])
            ref = helisim[kt][name]
            error = (ours - ref) / abs(ref)
            if kt in TARGET_SPEEDS_KT:
                worst = max(worst, abs(error))
            cells.append(f"{_fmt(ours)} / {_fmt(ref)} ({100 * error:+.0f} %)")
        verdict = "met" if worst <= TOLERANCE else "missed"
        lines.append(
            f"| {name} | " + " | ".join(cells) + f" | {verdict} (worst {100 * worst:.0f} %) |"
        )
    return "\n".join(lines)


def full_table(model: pd.DataFrame, helisim: dict[int, dict[str, float]], kt: int) -> str:
    lines = ["| derivative | model | Helisim | model - Helisim |", "| --- | --- | --- | --- |"]
    for loads, variables in GROUPS.values():
        for load in loads:
            for variable in variables:
                name = f"{load}_{variable}"
                ours, ref = float(model.loc[kt, name]), helisim[kt][name]
                lines.append(f"| {name} | {_fmt(ours)} | {_fmt(ref)} | {_fmt(ours - ref)} |")
    return "\n".join(lines)


def trim_table(trims: pd.DataFrame) -> str:
    lines = [
        "| speed [kt] | theta0 [deg] | theta1s [deg] | theta1c [deg] | theta0tr [deg] "
        "| theta [deg] | Helisim theta [deg] | phi [deg] | Helisim phi [deg] | power [kW] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for kt in HELISIM_SPEEDS_KT:
        row = trims.loc[kt]
        theta_h, phi_h = helisim_trim_attitude(helisim_matrices(kt)[0])
        angles = [row[name] for name in CONTROL_NAMES] + [row["theta"], theta_h]
        angles += [row["phi"], phi_h]
        cells = " | ".join(f"{np.rad2deg(a):.2f}" for a in angles)
        lines.append(f"| {kt} | {cells} | {row['power'] / 1e3:.0f} |")
    return "\n".join(lines)


def eigenvalue_table(config) -> str:
    lines = ["| speed [kt] | model | Helisim |", "| --- | --- | --- |"]
    for kt in HELISIM_SPEEDS_KT:
        a_model, _ = system_matrices(trim(kt * KNOT, config), config)
        a_helisim = helisim_matrices(kt)[0]
        cells = []
        for a in (a_model, a_helisim):
            values = np.linalg.eigvals(a.to_numpy())
            values = values[np.argsort(values.real)]
            cells.append(
                ", ".join(
                    f"{v.real:.3g}{v.imag:+.3g}j" if abs(v.imag) > 1e-9 else f"{v.real:.3g}"
                    for v in values
                    if v.imag >= 0
                )
            )
        lines.append(f"| {kt} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def fuselage_sensitivity_table(config, scale: float) -> str:
    """Trim attitude and the fuselage-dominated derivatives with the moment fits scaled."""
    names = ("M_w", "M_u", "N_v", "L_v")
    lines = [
        "| speed [kt] | theta [deg] | " + " | ".join(names) + " | Dutch roll [rad/s] "
        "| largest real part [1/s] |",
        "| --- | --- | " + " | ".join("---" for _ in names) + " | --- | --- |",
    ]
    scaled = config.with_fuselage_moment_scale(scale)
    for kt in HELISIM_SPEEDS_KT[2:]:
        a_h = helisim_matrices(kt)[0]
        ref = helisim_derivatives(kt)
        cells = {}
        for label, cfg in (("1", config), (f"{scale:g}", scaled)):
            point = trim(kt * KNOT, cfg)
            ours = derivatives(point, cfg)
            a, _ = system_matrices(point, cfg)
            cells[label] = (np.rad2deg(point.state[7]), ours, a.to_numpy())
        cells["Helisim"] = (np.rad2deg(helisim_trim_attitude(a_h)[0]), ref, a_h.to_numpy())

        def column(values):
            return " / ".join(f"{v:.3g}" for v in values)

        modes = {k: np.linalg.eigvals(v[2]) for k, v in cells.items()}
        dutch = [np.abs(m.imag).max() for m in modes.values()]
        largest = [m.real.max() for m in modes.values()]
        row = [column([v[0] for v in cells.values()])]
        row += [column([v[1][n] for v in cells.values()]) for n in names]
        row += [column(dutch), column(largest)]
        lines.append(f"| {kt} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def plot_group(name, curve, helisim, path: Path) -> None:
    loads, variables = GROUPS[name]
    fig, axes = plt.subplots(
        len(loads), len(variables), figsize=(2.6 * len(variables), 2.3 * len(loads)),
        sharex=True, squeeze=False,
    )  # fmt: skip
    for i, load in enumerate(loads):
        for j, variable in enumerate(variables):
            key = f"{load}_{variable}"
            ax = axes[i, j]
            ax.plot(curve["speed"] / KNOT, curve[key], "-", label="level-1 model")
            ax.plot(HELISIM_SPEEDS_KT, [helisim[kt][key] for kt in HELISIM_SPEEDS_KT], "o",
                    label="Helisim")  # fmt: skip
            ax.set_title(key + ("  (target)" if key in TARGETS else ""), fontsize=9)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if i == len(loads) - 1:
                ax.set_xlabel("speed [kt]", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"BO 105 {name.replace('_', '-')} derivatives (moments primed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(out: Path) -> None:
    config = load_bo105()
    out.mkdir(parents=True, exist_ok=True)
    curve = derivative_sweep(np.arange(0.0, 72.5, 1.0), config)
    speeds = np.array(HELISIM_SPEEDS_KT) * KNOT
    model = derivative_sweep(speeds, config).set_index(pd.Index(HELISIM_SPEEDS_KT))
    trims = trim_sweep(speeds, config).set_index(pd.Index(HELISIM_SPEEDS_KT))
    helisim = {kt: helisim_derivatives(kt) for kt in HELISIM_SPEEDS_KT}
    for name in GROUPS:
        plot_group(name, curve, helisim, out / f"helisim_{name}.png")
    text = (
        f"""# Level-1 BO 105 against Padfield's Helisim

Generated by `python tools/compare_helisim.py`; do not edit by hand.

Quasi-static derivatives of `flightlog.sim` (central differences of the nonlinear model at
straight and level trim, `flightlog.sim.linearize.derivatives`) against the BO 105 Helisim
tables of Padfield, *Helicopter Flight Dynamics*, 2nd ed. (2007), pp. 287-291. Forces per
unit mass; moments in the primed (Ixz-coupled) form L', M/Iyy, N' on both sides; Helisim's
kinematic and gravity terms removed. Sea level, 2200 kg.

## Target derivatives: model / Helisim ((model - Helisim) / abs(Helisim))

Target: within {100 * TOLERANCE:.0f} % of Helisim at 40-120 kt.

{target_table(model, helisim)}

## Trim

{trim_table(trims)}

Helisim's attitude is recovered from the gravity terms of its system matrix.

## Eigenvalues of the 8-state system (u w q theta v p phi r) [1/s]

{eigenvalue_table(config)}

{NOTES}
## Sensitivity: fuselage moment fits scaled by 1/4

Each cell: model with the fits as transcribed / model with `moment_scale = 0.25`
(`load_bo105().with_fuselage_moment_scale(0.25)`) / Helisim. The Dutch roll column is the
largest imaginary part of the 8-state eigenvalues.

{fuselage_sensitivity_table(config, 0.25)}

With the fuselage M and N fits scaled by 1/4 the trim attitude, N_v, L_v, M_u and the Dutch
roll frequency fall onto Helisim's and the high-speed pitch divergence disappears, while
the forces (X_u, Z_w, Y_v) do not change. M_w then overshoots to the stable side at
60-100 kt (-0.06 to -0.08 against +0.02), which merges the pitch subsidence and heave
modes into a complex pair at 80 kt; a quarter may be right for the yaw fit and too little
for the pitch fit, and the tailplane's wake-edge model also shapes M_w there. The evidence
suggests the transcribed moment fits are several times what Helisim uses (a reference area,
length or unit slip in the transcription), but the default stays 1 (the data as shipped)
until the source is checked; the scale is one argument away for simulations that need
Helisim-like lateral-directional dynamics or no pitch divergence above 90 kt.

## All derivatives at 80 kt

{full_table(model, helisim, 80)}

## Plots

"""
        + "\n".join(f"![{name}](helisim_{name}.png)" for name in GROUPS)
        + "\n"
    )
    (out / "helisim_comparison.md").write_text(text)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parents[1] / "docs" / "sim")
    main(parser.parse_args().out)
