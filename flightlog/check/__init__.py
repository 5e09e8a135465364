"""Data compatibility: do a flight's accelerometers, rate gyros, velocities and attitude agree?

Flight-path reconstruction (Jategaonkar ch. 10, Klein & Morelli ch. 10): the kinematics driven
by the accelerometers and gyros are integrated and fitted to the measured velocities and
attitude, with every sensor's bias, scale factor and time shift estimated by output error
(:mod:`estimator.flight_path`). It catches what ingest cannot see in one signal alone: a rate
in deg/s labelled rad/s, a reversed axis, an accelerometer bias, a late sensor.

- :mod:`~flightlog.check.run` -- flight table to the CHECK table (``check_flight``), and its
  summary in the ingest report (``flightlog ingest --check``).
- :mod:`~flightlog.check.cli` -- ``flightlog check``.
"""
