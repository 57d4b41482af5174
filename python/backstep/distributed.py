"""Sweeps on a Dask cluster: one shard of the candidates per task, merged into the rows of
the unsharded sweep.

A sweep's candidates are independent, and ``explore(scenario, shard=(k, n))`` runs exactly
those whose index is k mod n, so n tasks on n workers cover the sweep once, and
:func:`backstep.merge` joins their rows into what one process computes, bit for bit::

    from dask.distributed import Client
    import backstep, backstep.distributed

    client = Client("tcp://scheduler:8786")          # or LocalCluster(n_workers=4)
    scenario = backstep.Scenario.from_file("scenarios/paper_tracking_explore.toml")
    rows = backstep.distributed.explore(client, scenario, shards=4 * len(client.nthreads()))

The scenario travels to the workers as its text and path and is read again there, so the
spec file it names must be at the same path on every worker (a shared file system, or the
same checkout). Needs ``dask[distributed]`` (``pip install ./python[dask]``).
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional

from . import Scenario, explore as _explore, merge

__all__ = ["explore"]


def _shard(scenario: Scenario, k: int, n: int, jobs: Optional[int]) -> List[Dict[str, Any]]:
    return _explore(scenario, jobs=jobs, shard=(k, n))


def explore(
    client: Any,
    scenario: Scenario,
    shards: Optional[int] = None,
    *,
    jobs_per_task: Optional[int] = 1,
) -> List[Dict[str, Any]]:
    """Runs the scenario's sweep on a ``dask.distributed`` client: ``shards`` tasks (default:
    one per worker thread), each ``backstep.explore(scenario, shard=(k, shards))`` with
    ``jobs_per_task`` threads, gathered and merged; the rows of the unsharded sweep.

    One thread per task (the default) lets Dask's own threads carry the parallelism; a
    worker's failure is Dask's to retry, and a task that raises raises here."""
    if shards is None:
        shards = max(1, sum(client.nthreads().values()))
    if shards < 1:
        raise ValueError(f"shards = {shards}: give at least one")
    futures = [
        client.submit(_shard, scenario, k, shards, jobs_per_task, pure=False) for k in range(shards)
    ]
    parts = client.gather(futures)
    return merge(parts, scenario=scenario)
