"""Regenerate the bundled fixtures in ``fixtures/`` deterministically.

``demo_flight.mcap`` (+ ``demo_flight.map.toml``): 30 s of a logger's recording at 80 kt, six
JSON topics at 50-200 Hz in degrees, knots and deg/s^2, with sensor noise.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flightlog.mcap_writer import LOGGER_TOPICS, write_mcap

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
SEED = 20261212


def logger_flight(duration: float = 30.0, seed: int = SEED) -> tuple[np.ndarray, dict]:
    """A smooth manoeuvring flight near 80 kt in SI units, with per-sensor noise, at 1 kHz."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 0.001)
    signals = {}
    for i, name in enumerate(("p", "q", "r")):
        omega = 2 * np.pi * (0.2 + 0.07 * i)
        signals[name] = 0.06 * np.sin(omega * t + i)
        signals[name + "dot"] = 0.06 * omega * np.cos(omega * t + i)
    for i, name in enumerate(("phi", "theta", "psi")):
        signals[name] = 0.05 * np.sin(2 * np.pi * 0.1 * (i + 1) * t) + (0.02, 0.04, 1.0)[i]
    for i, name in enumerate(("theta0", "theta1s", "theta1c", "theta0tr")):
        signals[name] = np.deg2rad((12.0, -4.0, 1.0, 6.0)[i]) + 0.01 * np.sin(0.7 * (i + 1) * t)
    for i, (name, mean) in enumerate((("u", 41.0), ("v", 0.3), ("w", 1.8))):
        signals[name] = mean + 0.6 * np.sin(2 * np.pi * 0.05 * (i + 1) * t)
    for i, (name, mean) in enumerate((("ax", 0.3), ("ay", 0.05), ("az", -9.81))):
        signals[name] = mean + 0.4 * np.sin(2 * np.pi * 0.25 * (i + 1) * t + i)
    noise = {"p": 1e-3, "q": 1e-3, "r": 1e-3, "phi": 4e-4, "theta": 4e-4, "psi": 4e-4,
             "u": 0.05, "v": 0.05, "w": 0.05, "ax": 0.02, "ay": 0.02, "az": 0.02,
             "pdot": 0.01, "qdot": 0.01, "rdot": 0.01,
             "theta0": 2e-4, "theta1s": 2e-4, "theta1c": 2e-4, "theta0tr": 2e-4}
    for name, sigma in noise.items():
        signals[name] = signals[name] + rng.normal(0.0, sigma, t.size)
    return t, signals


def main() -> None:
    FIXTURES.mkdir(exist_ok=True)
    t, signals = logger_flight()
    map_path = write_mcap(t, signals, FIXTURES / "demo_flight.mcap", LOGGER_TOPICS)
    for path in (FIXTURES / "demo_flight.mcap", map_path):
        print(f"wrote {path.relative_to(FIXTURES.parent)} ({path.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
