"""Where a campaign's trials run: a local process pool (the default) or a Ray cluster.

Both take plain jobs (tuples of names, seeds and file paths: nothing of pydrake crosses a
process boundary; each trial builds its own diagram in its worker) and a trial function
importable by reference, and yield (job, result) as trials finish. A trial whose worker
dies is run again (at most MAX_RETRIES times) and yielded once; past that, `on_crash`
makes its result. Closing the generator (the caller's Ctrl-C) stops every trial in
progress. Drake's and OpenMP's threads are pinned to one per worker (THREAD_ENV).
"""

from __future__ import annotations

import concurrent.futures.process
import ctypes
import logging
import os
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from drake_bridge.errors import UsageError

MAX_RETRIES = 2
THREAD_ENV = {"DRAKE_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
RAY_MISSING = ("--backend ray needs Ray, an optional extra: pip install 'drake_bridge[ray]' "
               "(or pip install 'ray>=2.9')")


def _worker_init() -> None:
    """Each pool worker: Ctrl-C is the main process's to handle (it stops the workers).
    The thread variables reach what the worker starts; pydrake, imported before the
    fork, may have latched its own thread count already (not measured here)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.environ.update(THREAD_ENV)
    _end_with_parent(os.getppid())


def _end_with_parent(parent: int) -> None:
    """A worker ends when the campaign that started it does, even by kill -9 (which runs
    no clean-up): on Linux the kernel sends it SIGKILL (PR_SET_PDEATHSIG); elsewhere, and
    in case the parent died before that was set, a thread checks the parent every second."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, 9, 0, 0, 0)   # PR_SET_PDEATHSIG, SIGKILL
    except (OSError, AttributeError):
        pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, name="end-with-parent", daemon=True).start()


def _stop_workers(pool) -> None:
    """End every worker now (a trial in progress is lost; finished ones are kept)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)
        if p.is_alive():
            p.kill()
    # The pool's manager thread sees its workers gone and closes its wake-up pipe; at exit,
    # Python wakes it through that pipe, and if the two race it prints an "Exception
    # ignored ... Bad file descriptor" traceback after Ctrl-C (seen in CI, 1 in many). Let
    # it finish first.
    # On a loaded machine the join can time out and the race still prints (a Ctrl-C test
    # beside a campaign): then Python is not to wake that thread at exit at all.
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout=5)
        wakeups = getattr(concurrent.futures.process, "_threads_wakeups", None)
        if manager.is_alive() and wakeups is not None:
            wakeups.pop(manager, None)


def run_pool(fn, jobs, workers: int, on_crash):
    """The local process pool, `workers` trials in flight. A worker that dies breaks the
    whole pool (Python's ProcessPoolExecutor): the trials in flight then are charged a try
    and run again in a new pool; the ones not started yet are not charged."""
    waiting = list(jobs)
    tries = dict.fromkeys(waiting, 0)
    while waiting:
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)
        in_flight: dict = {}
        broken = False
        try:
            while waiting or in_flight:
                while waiting and len(in_flight) < workers and not broken:
                    job = waiting.pop(0)
                    in_flight[pool.submit(fn, job)] = job
                if not in_flight:
                    break
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                for future in done:
                    job = in_flight.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken = True
                        tries[job] += 1
                        if tries[job] > MAX_RETRIES:
                            yield job, on_crash(job, f"its worker died {tries[job]} times")
                        else:
                            waiting.append(job)
                        continue
                    yield job, result
                if broken and not in_flight:
                    break
            if not broken:
                pool.shutdown(wait=True)
        finally:
            _stop_workers(pool)


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def run_ray(fn, jobs, workers: int, on_crash, address: str | None = None):
    """A Ray cluster: the one at `address` ("auto": the one this machine has joined;
    HOST:PORT), or a local one of `workers` CPUs started here and shut down after. One
    CPU per trial; Ray runs a trial again when its worker dies (max_retries)."""
    try:
        import ray
    except ImportError:
        raise UsageError(RAY_MISSING) from None
    started = not ray.is_initialized()
    if started:
        env = {"env_vars": dict(THREAD_ENV)}
        try:
            if address:
                ray.init(address=address, runtime_env=env, log_to_driver=False,
                         logging_level=logging.WARNING)
            else:
                # Ray starts its workers at niceness 15: beside any other work on the
                # machine they starve (measured: 4 % of a core each next to a running
                # campaign). The pool's workers run at normal priority; so do these.
                os.environ.setdefault("RAY_worker_niceness", "0")
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                         runtime_env=env, logging_level=logging.WARNING)
        except ConnectionError as e:
            raise UsageError(f"--address {address}: no Ray cluster there ({e})") from None
    # SPREAD: trials go to every node of a cluster in turn. Ray's default packs a node
    # before it spills to the next, and with a queue of trials waiting on the first node a
    # second one joined by --address sat idle (seen in CI: 4 trials, 2 nodes, all on one).
    remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES,
                        scheduling_strategy="SPREAD")(fn)
    pending = {}
    try:
        pending = {remote.remote(job): job for job in jobs}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                job = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except (ray.exceptions.WorkerCrashedError,
                        ray.exceptions.RayTaskError) as e:
                    result = on_crash(job, f"{type(e).__name__} after {MAX_RETRIES} retries")
                yield job, result
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
