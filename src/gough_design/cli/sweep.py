"""The ``sweep`` command: one correct region per grid point, on dask.distributed.

::

    gough-design sweep PROBLEM -o DIR [--scheduler ADDRESS] [--workers N] [--resume]
                       [--tolerance T]

dask, pyarrow and geopandas are imported here, when the command runs: no
other command's start-up pays for them.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from ..errors import ArgumentError, UsageError
from ..io.atomic import check_output_path
from ..io.fmt import significant
from .shared import (
    OPTIONS,
    PROG,
    Command,
    add_output_argument,
    add_problem_argument,
    add_tolerance_argument,
)

if TYPE_CHECKING:
    from pathlib import Path

__all__ = ["COMMANDS", "check_address", "cluster_client", "local_client"]


def _arguments(parser: argparse.ArgumentParser) -> None:
    add_problem_argument(parser)
    add_output_argument(
        parser,
        metavar="DIR",
        help="directory for slices.csv, slices.parquet, sweep.png, best.json "
        "(and slices/, one file per finished grid point)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running dask scheduler (tcp://host:8786); default: a local cluster "
        "of --workers processes on this machine",
    )
    parser.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="the local cluster's worker processes, one thread each (default: the machine's cores)",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="keep the grid points DIR/slices already holds and compute only the missing ones",
    )
    add_tolerance_argument(parser)


@contextlib.contextmanager
def local_client(workers: int) -> Iterator[Any]:
    """A dask client of a local cluster: ``workers`` processes of one thread, on 127.0.0.1.

    No dashboard (the scheduler's HTTP routes on a free port of 127.0.0.1), nor the
    periodic work that serves it (:data:`LOCAL_CONFIG`); dask's
    logs quiet below CRITICAL (a lost worker's recovery logs ERROR lines,
    "Couldn't gather keys", though nothing is wrong: the sweep itself says
    when a grid point fails); the cluster is closed on the way out, whatever
    happens.
    """
    import logging

    import dask
    from distributed import Client, LocalCluster

    with dask.config.set(LOCAL_CONFIG):  # read as the scheduler, workers and client start
        cluster = LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # The scheduler serves its HTTP routes (health, metrics) even without a
            # dashboard, on port 8787 unless told: on a port of the system's choosing,
            # no "Port 8787 is already in use" warning when another cluster holds it.
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.CRITICAL,
        )
        try:
            client = Client(cluster)  # type: ignore[no-untyped-call]
        except BaseException:
            cluster.close()
            raise
    try:
        with client:
            yield client
    finally:
        cluster.close()


#: dask settings of the local cluster: without a dashboard nothing reads the workers'
#: statistical profiles (a stack sample every 10 ms of the computing thread), and the
#: event loops' health checks, system monitors and work stealing need not run 10-50 times
#: a second.  Measured idle: this process (client and scheduler) 0.058 -> 0.010 s of CPU a
#: second; a 100-point sweep (bench_sweep.py), this process 0.47-0.84 -> 0.25 s.
#: The workers' environment is dask's without ``MALLOC_TRIM_THRESHOLD_=65536``: set at all,
#: it turns off glibc's dynamic mmap threshold, so every array over 128 KiB the engine
#: makes is a fresh mmap (page faults), and a region costs twice the CPU on a worker
#: (CHANGELOG; bench/bench_split.py).  The thread counts stay one per worker process.
LOCAL_CONFIG: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.scheduler.work-stealing-interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.nanny.pre-spawn-environ": {
        "OMP_NUM_THREADS": 1,
        "MKL_NUM_THREADS": 1,
        "OPENBLAS_NUM_THREADS": 1,
    },
}


@contextlib.contextmanager
def cluster_client(args: argparse.Namespace) -> Iterator[Any]:
    """The client of ``--scheduler``, else of a local cluster of ``--workers`` (default: cores).

    Raises
    ------
    UsageError
        dask.distributed is not installed, ``--workers`` is out of range or
        given with ``--scheduler``, or the scheduler cannot be reached.
    """
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise UsageError(
            "--scheduler" if args.scheduler else "--workers",
            "needs dask.distributed: pip install 'gough-design[sweep]'",
        ) from None
    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise UsageError("--workers", "must be between 1 and 1024")
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers", "is for the local cluster; --scheduler names another")
    if args.scheduler:
        from distributed import Client

        check_address(args.scheduler)
        try:
            client = Client(args.scheduler, timeout="10s")  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError) as exc:
            raise UsageError("--scheduler", f"cannot reach {args.scheduler}: {exc}") from None
        try:
            yield client
        finally:
            client.close()  # type: ignore[no-untyped-call]
        return
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    with local_client(workers) as client:
        yield client


def check_address(address: str) -> None:
    """Refuse (one line) an address dask cannot parse, before a client is made of it.

    Raises
    ------
    UsageError
        ``--scheduler``: no port, a port that is not a number or out of
        range, an unknown scheme.
    """
    from distributed.comm.addressing import get_address_host_port

    try:
        _, port = get_address_host_port(address)
    except (ValueError, TypeError) as exc:
        raise UsageError(
            "--scheduler",
            f"{address!r} is not a scheduler address ({exc}); expected tcp://HOST:PORT",
        ) from None
    if not 0 < port < 65536:
        raise UsageError(
            "--scheduler", f"{address!r}: port {port} out of range; expected tcp://HOST:PORT"
        )


def _run(args: argparse.Namespace) -> int:
    try:
        import distributed  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError as exc:
        raise UsageError(
            "sweep",
            f"needs dask.distributed and pyarrow ({exc.name} is missing): "
            "pip install 'gough-design[sweep]'",
        ) from None
    from ..sweep import read_sweep, run_sweep, singular_warning, validate

    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise UsageError("--workers", "must be between 1 and 1024")
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers", "is for the local cluster; --scheduler names another")
    from pathlib import Path

    target = Path(args.output)
    if target.exists() and not target.is_dir():
        raise UsageError("--output", f"{target} exists and is not a directory")
    if target.is_dir():
        check_output_path(target / "slices.csv")
    from .shared import STDIN, STDIN_NAME, problem_bytes

    if args.problem == STDIN:  # trajectory files then relative to the working directory
        sweep = read_sweep(STDIN_NAME, problem_bytes(args))
    else:
        sweep = read_sweep(args.problem)
    from ..progress import ProgressBar

    with ProgressBar("load") as bar:  # a large grid takes a while
        validate(sweep, progress=bar)  # every grid point, before a cluster starts or DIR is touched
    from .shared import headless

    headless()

    try:
        with cluster_client(args) as client, ProgressBar("sweep") as bar:
            summary = run_sweep(
                sweep,
                target,
                tolerance=args.tolerance,
                client=client,
                resume=args.resume,
                progress=bar,
                validated=True,
                note=lambda text: print(f"{PROG}: note: {text}", file=sys.stderr),
            )
    except ArgumentError as exc:
        if exc.field != "resume":
            raise
        raise UsageError(
            OPTIONS[exc.field],
            f"{target} holds the slices of another sweep (another problem file, "
            "trajectory file, sweep or --tolerance); run without --resume to start again",
        ) from None
    best = summary.best
    warning = singular_warning(sweep, best)
    if warning is not None:
        print(f"{PROG}: warning: {warning}", file=sys.stderr)
    if best.get("index") is None:
        print(f"{PROG}: note: {best['note']}", file=sys.stderr)
    else:
        values = ", ".join(f"{k} = {v}" for k, v in best["values"].items())
        print(
            f"best: grid point {best['index']} ({values}), margin {significant(best['margin'])}",
            file=sys.stderr,
        )
        _warn_if_margin_is_the_rectangles(sweep, target, best)
    reused = f", {summary.reused} found done" if summary.reused else ""
    print(
        f"{summary.size} grid points ({summary.computed} computed{reused}); "
        f"{summary.seconds:.2f} s -> {target}",
        file=sys.stderr,
    )
    return 0


def _warn_if_margin_is_the_rectangles(sweep: Any, target: Path, best: dict[str, Any]) -> None:
    """One line on stderr if the best design's margin is its distance to an edge that cuts
    its region (as ``choose`` says it): the best design then depends on ``[plane]``."""
    import shapely

    from ..edges import cut_edges
    from ..sweep import read_slice

    index = best["index"]
    problem = sweep.problem(index)
    planes = read_slice(target, index)["planes"]
    regions = {p["leg"]: shapely.from_wkb(bytes.fromhex(p["wkb"])) for p in planes}
    x0, y0, x1, y1 = problem.plane.bounds
    at = {f"R1 = {x0:g}": ("R1", x0), f"R1 = {x1:g}": ("R1", x1)}
    at.update({f"r1 = {y0:g}": ("r1", y0), f"r1 = {y1:g}": ("r1", y1)})
    margin = float(best["margin"])
    tol = 1e-9 * problem.plane.diagonal + 1e-9 * abs(margin)
    by_leg = {p["leg"]: p for p in planes}
    for key, edges in cut_edges(problem, regions).items():
        node = by_leg[key]
        for edge in edges:
            name, value = at[edge]
            if abs(abs(node[name] - value) - node["margin"]) <= tol and node["margin"] <= (
                margin + tol
            ):
                print(
                    f"{PROG}: warning: the best design's margin ({margin:.4g}) is its distance "
                    f"to the rectangle's edge {edge}, which cuts the region of grid point "
                    f"{index}: the best design depends on [plane]; enlarge it",
                    file=sys.stderr,
                )
                return


#: The sweep command.
COMMANDS: list[Command] = [
    Command(
        "sweep",
        "correct regions over a grid of [[sweep]] values, on dask.distributed",
        _arguments,
        _run,
        "Compute one correct region per point of the grid the problem's [[sweep]] tables "
        "define, on a dask.distributed cluster (a local one by default), and write "
        "slices.csv, slices.parquet, sweep.png and best.json to DIR.",
    )
]
