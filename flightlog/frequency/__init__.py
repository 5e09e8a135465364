"""Frequency-domain identification from flight-test sweeps, in the manner of CIFER.

- :mod:`~flightlog.frequency.spectra` -- auto and cross spectra on a log-spaced grid from
  overlapped tapered windows, coherence, random error, conditioning on secondary inputs and
  the composite over several window lengths (numerics on arrays).
- :mod:`~flightlog.frequency.noise` -- the output noise the inputs do not explain (local
  rational method), behind the random error.
- :mod:`~flightlog.frequency.handling` -- ADS-33E-PRF bandwidth and phase delay.
- :mod:`~flightlog.frequency.cost` -- Tischler's cost J of a model against a measured response.
- :mod:`~flightlog.frequency.response` -- from a flight table and its sweep segments to the
  response table (``flightlog frequency-response``).
- :mod:`~flightlog.frequency.plot` -- Bode plots.

References
----------
[1] M. B. Tischler, R. K. Remple, *Aircraft and Rotorcraft System Identification*, 2nd ed.,
    AIAA, 2012, ch. 7-9.
"""
