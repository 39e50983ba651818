"""ehdfem.cases.parallel: the task runner shared by the sweep and the studies, and the LPT
speed-up (the dask path itself: tests/test_sweep.py and tests/test_study_testrig_running_in.py)."""

import os

import pytest

from ehdfem.cases.parallel import SERIAL, dask_client, ideal_speedup, lpt_makespan, run_tasks


def test_lpt_schedule_known_cases():
    # Graham's example of LPT above the optimum: 3, 3, 2, 2, 2 on 2 workers gives 3+2+2 | 3+2
    # = 7 (the optimum 3+3 | 2+2+2 = 6); exact arithmetic on these floats
    assert lpt_makespan([2.0, 3.0, 2.0, 3.0, 2.0], 2) == 7.0
    assert ideal_speedup([2.0, 3.0, 2.0, 3.0, 2.0], 2) == 12.0 / 7.0
    # one worker: the sum; as many workers as tasks or more: the longest task
    assert lpt_makespan([1.0, 5.0, 2.0], 1) == 8.0
    assert lpt_makespan([1.0, 5.0, 2.0], 3) == lpt_makespan([1.0, 5.0, 2.0], 50) == 5.0
    # equal tasks: ceil(n / W) rounds of them
    assert lpt_makespan([4.0] * 10, 4) == 12.0
    assert ideal_speedup([], 4) == 1.0 and lpt_makespan([], 4) == 0.0


@pytest.mark.parametrize("times, workers, named", [
    ([1.0], 0, "workers"), ([1.0], 2.0, "workers"), ([1.0], True, "workers"),
    ([1.0, -1.0], 2, "times"), ([float("nan")], 2, "times"),
])
def test_lpt_bad_input_names_the_parameter(times, workers, named):
    with pytest.raises(ValueError, match=named):
        lpt_makespan(times, workers)


def test_serial_runs_in_order_and_raises_plainly():
    seen = []
    run_tasks(pow, [("a", (2, 3)), ("b", (3, 2))], lambda i, r, e: seen.append((i, r, e)),
              scheduler=SERIAL)
    assert seen == [("a", 8, None), ("b", 9, None)]
    with pytest.raises(ZeroDivisionError):
        run_tasks(divmod, [("x", (1, 0))], lambda *a: None, scheduler=SERIAL)


def test_bad_scheduler_and_workers():
    with pytest.raises(TypeError, match="scheduler"), dask_client(42):
        pass
    with pytest.raises(TypeError, match="serial"), dask_client(SERIAL):
        pass
    with pytest.raises(ValueError, match="n_workers"):
        run_tasks(pow, [("a", (2, 3))], lambda *a: None, scheduler=SERIAL, n_workers=0)


def test_local_cluster_workers_get_the_tuned_allocator(monkeypatch):
    """dask's nanny would start the workers with MALLOC_TRIM_THRESHOLD_=65536 (every freed
    block above 64 KB back to the kernel): a rig load cycle then ran 2.4 times slower on a
    worker (89 000 minor page faults per second). The workers of dask_client's LocalCluster
    get the settings of ``tune_allocator`` (as ``ehdfem run``) when the starting process's
    environment has none, and inherit the user's where it has."""
    pytest.importorskip("distributed")
    from ehdfem.linalg import memory

    for name in memory.ALLOCATOR_ENVIRON:
        monkeypatch.delenv(name, raising=False)
    tasks = [("trim", ("MALLOC_TRIM_THRESHOLD_",)), ("mmap", ("MALLOC_MMAP_THRESHOLD_",)),
             ("blas", ("OMP_NUM_THREADS",))]
    seen = []
    run_tasks(os.getenv, tasks, lambda i, r, e: seen.append((i, r, e)), n_workers=1)
    assert sorted(seen) == [("blas", "1", None),  # one BLAS thread kept
                            ("mmap", str(memory.ALLOCATOR_MMAP_THRESHOLD), None),
                            ("trim", str(memory.ALLOCATOR_TRIM_THRESHOLD), None)]
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "268435456")
    seen.clear()
    run_tasks(os.getenv, tasks[:2], lambda i, r, e: seen.append((i, r, e)), n_workers=1)
    assert sorted(seen) == [("mmap", None, None), ("trim", "268435456", None)]
    # the nanny writes them into this process's environment; closed, it is as it was
    assert "MALLOC_MMAP_THRESHOLD_" not in os.environ
    assert os.environ["MALLOC_TRIM_THRESHOLD_"] == "268435456"
