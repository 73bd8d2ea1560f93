"""Run an ensemble of disc networks into a results file, resumably.

Network ``i`` of a run with master seed ``s`` is generated from
``numpy.random.SeedSequence(s, spawn_key=(i,))``: it depends on ``(s, i)``
alone, not on the worker that builds it or on earlier interruptions.

Workers (local processes, or Dask distributed workers) compute the
per-network accumulators of contiguous blocks of indices; the parent adds them
into batch ``i % B`` strictly in increasing ``i`` (out-of-order blocks wait in
memory), so every accumulator is the same floating-point sum in the same
order, bit for bit, whatever the number of workers, the block size or the
interruptions.  The file is rewritten atomically every ``flush_interval``
seconds with the contiguous prefix ``0 .. n_done-1`` that is complete; a kill
loses only the networks computed after the last flush.

What a network computes and how the file keeps it are arguments of
:func:`run_ensemble` (``result``, ``store_type``); the defaults are the disc
ensemble's :func:`network_result` and :class:`~femnet.ensemble.store.Store`.
``femnet greens`` passes its own per-network function
(:func:`femnet.greens.runner.greens_result`), ``femnet shear -o run.h5`` its
own function and store (:mod:`femnet.nonlinear.shear_store`: every network's
curve, added in the same strict order).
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
from femnet.ensemble.grid import LOADS, Grid, bin_response
from femnet.ensemble.store import DEFAULT_BATCHES, Store, lock_path
from femnet.solvers.base import DEFAULT_SOLVER


def make_params(L_over_lc, R, seed, lam=None, l_b=None, L=1.0, mu=1.0, min_segment=None,
                nr=20, nt=64, nc=24, n_batches=DEFAULT_BATCHES, solver=DEFAULT_SOLVER[0]):
    """The parameter dict of an ensemble (the keys of :data:`~femnet.ensemble.store.PARAM_KEYS`).

    Exactly one of ``lam`` and ``l_b``.  Grid entries may be None to mean
    "whatever the existing file has" (or the default for a new file).
    """
    from femnet.network.disc import MIN_SEGMENT, check_positive
    if (lam is None) == (l_b is None):
        raise FemnetError("give exactly one of lambda and l_b")
    check_positive(L_over_lc=L_over_lc, R=R, L=L, mu=mu, l_b=l_b, lam=lam)
    seed = int(seed)
    if not 0 <= seed < 2 ** 63:
        raise FemnetError(f"seed must be an integer in [0, 2^63) (got {seed})")
    for name, v, lo in (("radial bins", nr, 1), ("angular bins", nt, 4),
                        ("Cartesian bins", nc, 1), ("batches", n_batches, 2)):
        if v is not None and int(v) < lo:
            raise FemnetError(f"number of {name} must be at least {lo} (got {v})")
    ms = MIN_SEGMENT if min_segment is None else float(min_segment)
    if ms < 0:
        raise FemnetError(f"min_segment must be >= 0 (got {ms})")
    return dict(L_over_lc=float(L_over_lc), L=float(L), mu=float(mu), R=float(R),
                stiffness_kind="lam" if lam is not None else "l_b",
                stiffness_value=float(lam if lam is not None else l_b),
                min_segment=ms, seed=seed,
                n_batches=None if n_batches is None else int(n_batches),
                nr=None if nr is None else int(nr), nt=None if nt is None else int(nt),
                nc=None if nc is None else int(nc), solver=str(solver))


def network_seed(seed, i):
    return np.random.SeedSequence(int(seed), spawn_key=(int(i),))


def make_network(params, i):
    """Network ``i`` of an ensemble (deterministic in ``params`` and ``i``)."""
    from femnet.network import make_disc_network
    return make_disc_network(
        params["L_over_lc"], R=params["R"], seed=network_seed(params["seed"], i),
        L=params["L"], mu=params["mu"], min_segment=params["min_segment"],
        **{params["stiffness_kind"]: params["stiffness_value"]})


def solve_network(params, net):
    from femnet.frame.response import solve
    return solve(net, list(LOADS), solver=(params["solver"], {}))


def network_result(params, i, grid=None):
    """Accumulators of disc network ``i`` or the reason it is excluded (str):
    the default per-network function of :func:`run_ensemble`.

    Other studies pass their own to :func:`run_ensemble` (e.g.
    :func:`femnet.greens.runner.greens_result`) and share everything else:
    batching, order, files, workers.
    """
    grid = grid or Grid.of(params)
    try:
        net = make_network(params, i)
    except FemnetError:
        return "generation"
    return refused_as(lambda: bin_response(net, solve_network(params, net), grid))


def refused_as(solve):
    """``solve()``, or the :data:`~femnet.ensemble.store.FAIL_REASONS` name of
    the check that refused the network (floppy, ill-conditioned, other solve)."""
    try:
        return solve()
    except FloppyNetworkError:
        return "floppy"
    except IllConditionedError:
        return "ill_conditioned"
    except FemnetError:
        return "solve"


def run_block(params, start, stop, result=network_result):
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
                 flush_interval=5.0, progress=True, log=None, result=network_result, store_type=Store):
    """Run (or resume, or extend) an ensemble of ``n`` networks into ``path``.

    The per-network work and the file are arguments: ``result(params, i)``
    (a module-level function, so that workers can unpickle it) returns what
    ``store_type.add(i, ...)`` accounts for; ``store_type`` has the interface
    of :class:`~femnet.ensemble.store.Store` (``open_or_create``, ``lock``,
    ``unlock``, ``keys``, ``params``, ``n_done``, ``n_requested``, ``add``,
    ``save``).  Defaults: the disc ensemble of :func:`make_params`.

    Parameters
    ----------
    path : str
        HDF5 results file; resumed if it exists (its parameters must match).
    n : int
        total number of networks wanted (indices ``0 .. n-1``).
    params : dict
        from :func:`make_params` (or what ``store_type`` takes).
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
