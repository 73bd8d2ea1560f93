"""Run a study's networks into its results file, resumably: the one runner of every study.

What a network computes and how the file keeps it are the arguments of
:func:`run_ensemble` (``result``, ``store_type``): a study gives its
per-network function and its store (a :class:`~femnet.runs.store.LockedFile`
subclass); the runner names none.  Network ``i`` of a run with master seed
``s`` draws from ``numpy.random.SeedSequence(s, spawn_key=(i,))``
(:func:`network_seed`): it depends on ``(s, i)`` alone.

Workers (local processes, or Dask distributed workers) compute contiguous
blocks of indices; the parent adds the results strictly in increasing ``i``
(out-of-order blocks wait in memory), so every accumulator is the same
floating-point sum in the same order, bit for bit, whatever the number of
workers, the block size or the interruptions.  The file is rewritten
atomically every ``flush_interval`` seconds with the complete prefix
``0 .. n_done-1``; a kill loses only the networks computed since.
"""

import contextlib
import concurrent.futures as cf
import multiprocessing
import os
import signal
import sys
import time

import numpy as np

from femnet.errors import FemnetError, FloppyNetworkError, IllConditionedError
from femnet.runs.store import lock_path


def network_seed(seed, i):
    """The ``SeedSequence`` of network ``i`` of a run with master seed ``seed``."""
    return np.random.SeedSequence(int(seed), spawn_key=(int(i),))


def refused_as(solve):
    """``solve()``, or the :data:`~femnet.runs.store.FAIL_REASONS` name of
    the check that refused the network (floppy, ill-conditioned, other solve)."""
    try:
        return solve()
    except FloppyNetworkError:
        return "floppy"
    except IllConditionedError:
        return "ill_conditioned"
    except FemnetError:
        return "solve"


def run_block(params, start, stop, result):
    """``[result(params, i) for i in start .. stop-1]`` (the task shipped to
    workers), with single-threaded BLAS."""
    with single_threaded_blas():
        return [result(params, i) for i in range(start, stop)]


def _blas_thread_controls():
    """(get, set) pairs for every OpenBLAS loaded in this process (Linux; else [])."""
    import ctypes
    try:
        with open("/proc/self/maps") as f:
            paths = sorted({ln.split()[-1] for ln in f if "openblas" in ln.lower() and ".so" in ln})
    except OSError:
        return []
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for pre in ("", "scipy_"):
            for suf in ("", "64_"):
                g = getattr(lib, f"{pre}openblas_get_num_threads{suf}", None)
                st = getattr(lib, f"{pre}openblas_set_num_threads{suf}", None)
                if g is not None and st is not None:
                    out.append((g, st))
    return out


class single_threaded_blas:
    """Context manager: run OpenBLAS with one thread, then restore.

    The per-network solves must run with the same BLAS thread count
    everywhere (threaded reductions round differently), or the accumulators
    would depend on where a network was computed; one thread per process is
    also the fastest layout for many small solves.
    """

    def __enter__(self):
        self._saved = []
        for g, st in _blas_thread_controls():
            self._saved.append((st, g()))
            st(1)
        return self

    def __exit__(self, *exc):
        for st, n in self._saved:
            st(n)
        return False


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Progress:
    """A tqdm bar of networks on stderr, only when stderr is a terminal (and ``enabled``)."""

    def __init__(self, total, initial, enabled):
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, unit="net", file=sys.stderr,
                            dynamic_ncols=True, smoothing=0.05)

    def update(self, k):
        if self.bar is not None:
            self.bar.update(k)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _blocks(start, stop, size):
    for a in range(start, stop, size):
        yield a, min(a + size, stop)


def run_ensemble(path, n, params, workers=None, scheduler=None, block=None,
                 flush_interval=5.0, progress=True, log=None, *, result, store_type):
    """Run (or resume, or extend) an ensemble of ``n`` networks into ``path``.

    The per-network work and the file are arguments: ``result(params, i)``
    (a module-level function, so that workers can unpickle it) returns what
    ``store_type.add(i, ...)`` accounts for; ``store_type`` has the interface
    of :class:`~femnet.runs.store.LockedFile` subclasses (``open_or_create``, ``lock``,
    ``unlock``, ``keys``, ``params``, ``n_done``, ``n_requested``, ``add``,
    ``save``).

    Parameters
    ----------
    path : str
        HDF5 results file; resumed if it exists (its parameters must match).
    n : int
        total number of networks wanted (indices ``0 .. n-1``).
    params : dict
        what ``store_type`` takes (e.g. :func:`femnet.ensemble.runner.make_params`).
    workers : int, optional
        local processes (default ``os.cpu_count()``); 1 runs in this process.
        Ignored with ``scheduler``.
    scheduler : str, optional
        address of a Dask distributed scheduler (``tcp://host:8786``).
    block : int, optional
        networks per task (default: chosen from ``n`` and the worker count;
        it does not change the results).
    flush_interval : float
        seconds between atomic rewrites of the file.
    progress : bool
        tqdm bar on stderr (only when stderr is a terminal).
    log : callable, optional
        ``log(str)`` for one-line status messages.

    Returns
    -------
    Store
    """
    n = int(n)
    if n < 0:
        raise FemnetError(f"number of networks must be >= 0 (got {n})")
    params = dict(params)
    existed = os.path.exists(path)
    store = store_type.open_or_create(path, params)
    store.lock()
    try:
        for k in store.keys:   # fill in what the caller left to the file / defaults
            params[k] = store.params[k]
        store.n_requested = max(n, store.n_requested)
        start = store.n_done
        if start >= n:
            if log:
                log(f"{path}: {store.n_done} networks already done (asked for {n})")
            store.save()
            return store
        if log and start:
            log(f"{path}: resuming at network {start} of {n}")
        bar = Progress(n, start, progress)
        try:
            if scheduler is None and (workers or os.cpu_count() or 1) == 1:
                _run_serial(store, params, start, n, flush_interval, bar, result)
            else:
                _run_parallel(store, params, start, n, workers, scheduler, block,
                              flush_interval, bar, result)
        finally:
            bar.close()
            if existed or store.n_done > start:   # a new run that failed before any network: no file
                store.save()
    finally:
        if not os.path.exists(path):            # nothing written: nor is the lock left
            with contextlib.suppress(OSError):
                os.unlink(lock_path(store.path))
        store.unlock()
    return store


def _run_serial(store, params, start, n, flush_interval, bar, result):
    last = time.monotonic()
    with single_threaded_blas():
        for i in range(start, n):
            store.add(i, result(params, i))
            bar.update(1)
            if time.monotonic() - last > flush_interval:
                store.save()
                last = time.monotonic()


def make_executor(workers, scheduler):
    """``(executor, number of parallel slots, cleanup)``: a process pool of ``workers``
    (default: all cores), or a Dask executor on ``scheduler``."""
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise FemnetError("scheduler needs dask distributed: pip install 'femnet[dask]'") from None
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise FemnetError(f"cannot connect to Dask scheduler {scheduler}: {exc}") from None
        slots = max(1, sum(client.nthreads().values()))
        ex = client.get_executor(pure=False)

        def close():
            client.close()
        return ex, slots, close
    workers = int(workers or os.cpu_count() or 1)
    if workers < 1:
        raise FemnetError(f"workers must be >= 1 (got {workers})")
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_ignore_sigint)

    def close():
        ex.shutdown(wait=True, cancel_futures=True)
    return ex, workers, close


def _run_parallel(store, params, start, n, workers, scheduler, block, flush_interval, bar, result):
    ex, slots, close = make_executor(workers, scheduler)
    if block is None:
        block = int(np.clip((n - start) // (8 * slots), 1, 16))
    blocks = _blocks(start, n, int(block))
    pending = {}          # future -> block start
    done = {}             # block start -> results, waiting for their turn
    nxt = start
    last = time.monotonic()
    try:
        def submit():
            for a, b in blocks:
                pending[ex.submit(run_block, params, a, b, result)] = a
                if len(pending) >= 2 * slots:
                    break
        submit()
        while pending:
            finished, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                a = pending.pop(fut)
                res = fut.result()
                done[a] = res
                bar.update(len(res))
            while nxt in done:
                res = done.pop(nxt)
                for k, r in enumerate(res):
                    store.add(nxt + k, r)
                nxt += len(res)
            submit()
            if time.monotonic() - last > flush_interval:
                store.save()
                last = time.monotonic()
    finally:
        for fut in pending:
            fut.cancel()
        close()
