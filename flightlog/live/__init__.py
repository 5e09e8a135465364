"""Live: derivatives while the aircraft is still flying.

:class:`flightlog.live.session.LiveSession` follows an MCAP file a logger is writing
(:mod:`flightlog.live.follow`), keeps its flight table, estimates each manoeuvre as soon as its
analysis window closes and a recursive estimate all along; :mod:`flightlog.live.sinks` writes
what it finds to a CSV log and to Rerun (a viewer, a gRPC server, or a recording).
"""
