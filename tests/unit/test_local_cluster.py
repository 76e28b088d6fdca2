"""The local Dask cluster that scenario grids and studies run on."""
from distributed import Client

from dr_ugv_experiments.parallel import local_cluster


def _profiling(dask_worker) -> bool:
    return 'profile' in dask_worker.periodic_callbacks


def test_the_workers_run_without_the_statistical_profiler():
    """Dask's profiler samples every thread of a worker every 10 ms, beside the node graphs it runs."""
    with local_cluster(2) as cluster, Client(cluster) as client:
        assert list(client.run(_profiling).values()) == [False, False]
