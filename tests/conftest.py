"""Test-session set-up: under ``pytest -n`` (``make test``), one BLAS thread per worker.

``make test`` runs a worker per core; each worker's BLAS would otherwise start a thread per
core too, and the threads of the workers would contend for the same cores.
"""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _one_blas_thread_per_worker():
    if "PYTEST_XDIST_WORKER" not in os.environ:
        yield
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
