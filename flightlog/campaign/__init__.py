"""Campaigns: many recordings to one dataset on Dask, and derivatives against flight condition.

:func:`batch` ingests, segments and estimates every recording of a campaign on a Dask cluster
(a ``LocalCluster`` or a running scheduler) into a hive-partitioned Parquet dataset with a
manifest; :mod:`flightlog.campaign.schedule` fits each derivative as a function of the flight
condition across the campaign.
"""

__all__ = ["batch"]


def __getattr__(name: str):
    # Dask, the estimator and pandas load on first use, not with the CLI's command list
    if name == "batch":
        from flightlog.campaign.run import batch

        return batch
    raise AttributeError(f"module 'flightlog.campaign' has no attribute {name!r}")
