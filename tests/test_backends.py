"""Where a campaign's trials run: the process pool and a local Ray cluster each finish every
trial once, even when a worker dies mid-trial; Ray missing is one line saying how to get it."""

import os
import sys
from pathlib import Path

import pytest

from drake_bridge.task import backends


def dies_once(job):
    """A trial whose worker dies the first time it runs (a marker file says it did)."""
    name, marker_dir = job
    marker = Path(marker_dir) / f"{name}.started"
    if name == "doomed" and not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(1)   # the worker process dies: no exception, no result
    return {"name": name, "pid": os.getpid(),
            "threads": (os.environ.get("DRAKE_NUM_THREADS"), os.environ.get("OMP_NUM_THREADS"))}


def crashed(job, why):
    return {"name": job[0], "crash": why}


def _jobs(tmp_path):
    return [(name, str(tmp_path)) for name in ("a", "doomed", "b", "c")]


def _check_once(results, tmp_path):
    names = sorted(r["name"] for _, r in results)
    assert names == ["a", "b", "c", "doomed"]          # each once, none lost
    assert not any("crash" in r for _, r in results)
    assert (tmp_path / "doomed.started").exists()       # it did die once
    assert all(r["threads"] == ("1", "1") for _, r in results)


def test_the_pool_runs_a_trial_again_when_its_worker_dies(tmp_path):
    results = list(backends.run_pool(dies_once, _jobs(tmp_path), 2, crashed))
    _check_once(results, tmp_path)


def always_dies(job):
    os._exit(1)


def kills_when_named_killer(job):
    if job[0] == "killer":
        os._exit(1)
    return {"name": job[0]}


def test_a_trial_that_kills_every_worker_does_not_take_the_others_with_it():
    """Only the trials in flight when a worker dies are charged a try (the campaign that
    found this: a worker killed for memory made 83 trials 'crash' that never ran)."""
    jobs = [(name, "") for name in ("a", "b", "killer", "c", "d", "e", "f")]
    results = dict((job[0], r) for job, r in backends.run_pool(kills_when_named_killer,
                                                                jobs, 2, crashed))
    assert sorted(results) == sorted(name for name, _ in jobs)
    assert [n for n, r in results.items() if "crash" in r] == ["killer"]


def test_a_trial_that_always_kills_its_worker_is_reported_once():
    results = list(backends.run_pool(always_dies, [("x", "")], 1, crashed))
    assert results == [(("x", ""), {"name": "x", "crash": "its worker died 3 times"})]


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray", reason="the optional Ray extra is not installed")
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": dict(backends.THREAD_ENV)})
    yield ray
    ray.shutdown()


def test_a_pool_manager_that_outlives_the_stop_is_not_woken_at_exit(monkeypatch):
    """Ctrl-C beside a campaign (a loaded machine): the pool's manager thread was still
    alive after the 5 s join, Python woke it at exit through the pipe it was closing and
    printed an 'Exception ignored ... Bad file descriptor' traceback. Such a thread is
    taken off the list Python wakes at exit."""
    import concurrent.futures.process as cfp
    import threading
    import types

    release = threading.Event()
    manager = threading.Thread(target=release.wait, daemon=True)
    manager.start()
    monkeypatch.setitem(cfp._threads_wakeups, manager, cfp._ThreadWakeup())
    monkeypatch.setattr(manager, "join", lambda timeout=None: None)   # outlives the join
    pool = types.SimpleNamespace(_processes={}, _executor_manager_thread=manager,
                                 shutdown=lambda **kwargs: None)
    backends._stop_workers(pool)
    assert manager not in cfp._threads_wakeups
    release.set()


def test_a_local_ray_cluster_runs_a_trial_again_when_its_worker_dies(tmp_path, local_ray):
    results = list(backends.run_ray(dies_once, _jobs(tmp_path), 2, crashed))
    _check_once(results, tmp_path)
    assert local_ray.is_initialized()   # a cluster it did not start is left running


def test_ray_missing_is_one_line_saying_how_to_install_it(tmp_path, monkeypatch):
    from drake_bridge.errors import UsageError
    from drake_bridge.task import campaign

    monkeypatch.setattr(campaign, "ray_available", lambda: False)
    with pytest.raises(UsageError, match=r"pip install 'drake_bridge\[ray\]'"):
        campaign.run_campaign(1, ["lab"], workers=1, out_dir=tmp_path, backend="ray")
    with pytest.raises(UsageError, match="--backend must be one of pool, ray"):
        campaign.run_campaign(1, ["lab"], workers=1, out_dir=tmp_path, backend="spark")


THREE_STICKS = "name: three\nplacements:\n  - {level: 1, y_mm: 40}\n  - {level: 1, y_mm: -40}\n" \
    "  - {level: 2, y_mm: 0}\n"


@pytest.mark.slow
def test_ray_and_the_pool_give_the_same_outcome_per_seed(tmp_path, local_ray):
    """4 seeded builds of a 3-stick design on each backend: the same outcome per seed."""
    import io

    from drake_bridge.task.campaign import run_campaign

    design = tmp_path / "three.yaml"
    design.write_text(THREE_STICKS)
    runs = {}
    for backend in ("pool", "ray"):
        data = run_campaign(4, [str(design)], workers=2, out_dir=tmp_path / backend, stream=io.StringIO(),
                            backend=backend)
        assert data["complete"] and data["trials_done"] == 4
        runs[backend] = {t["seed"]: (t["stands"], t["levels"], round(t["span_mm"], 6),
                                     t["sticks_placed"], t["failure"], t["events"])
                         for t in data["trials"]}
    assert runs["pool"] == runs["ray"]
    assert sum(outcome[0] for outcome in runs["pool"].values()) >= 3


@pytest.mark.slow
def test_a_campaign_runs_across_the_nodes_of_a_ray_cluster(tmp_path, monkeypatch):
    """Two Ray nodes of one CPU each, here on one machine (ray.cluster_utils.Cluster, Ray's
    own way to test a cluster without machines), and `drake-bridge campaign --backend ray
    --address` run against them as a user runs it, in its own process (run inside this
    one, after the local-Ray tests, all its trials went to one node; cause not found):
    every trial runs once, and on both nodes."""
    import json
    import subprocess

    pytest.importorskip("ray", reason="the optional Ray extra is not installed")
    from ray.cluster_utils import Cluster

    design = tmp_path / "three.yaml"
    design.write_text(THREE_STICKS)
    monkeypatch.setenv("RAY_worker_niceness", "0")   # as the README's `ray start` line
    cluster = Cluster(initialize_head=True,
                      head_node_args={"num_cpus": 1, "include_dashboard": False})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        run = subprocess.run(
            [sys.executable, "-m", "drake_bridge.cli", "campaign", "--trials", "4", "--design",
             str(design), "--backend", "ray", "--address", cluster.address, "--workers", "2",
             "--out", str(tmp_path / "ray")], capture_output=True, text=True, timeout=600)
    finally:
        cluster.shutdown()
    assert run.returncode == 0, run.stderr
    data = json.loads((tmp_path / "ray" / "campaign.json").read_text())
    assert data["complete"] and sorted(t["seed"] for t in data["trials"]) == [0, 1, 2, 3]
    assert not any(t["failure"].startswith("crash") for t in data["trials"])
    assert len({t["ray_node"] for t in data["trials"]}) == 2
    assert sum(t["stands"] for t in data["trials"]) >= 3
