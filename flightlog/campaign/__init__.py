"""Campaigns: many recordings to one dataset on Dask, and derivatives against flight condition.

:func:`batch` ingests, segments and estimates every recording of a campaign on a Dask cluster
(a ``LocalCluster`` or a running scheduler) into a hive-partitioned Parquet dataset with a
manifest; :mod:`flightlog.campaign.schedule` fits each derivative as a function of the flight
condition across the campaign.
"""

from flightlog.campaign.batch import batch

__all__ = ["batch"]
