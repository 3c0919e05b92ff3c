"""``car sweep SPEC --out DIR --executor ray [--address ADDR]``: the sweep's chunks of runs as Ray tasks.

Ray is an optional extra (``pip install '.[ray]'``, pinned in setup.py); this module imports it only
inside :func:`map_chunks`, and the default local executor of :mod:`car_tools.sweep` never imports
this module. The rows are the local executor's rows: a task runs the same function on the same runs
(:func:`car_tools.sweep._work`, the headless loop of :mod:`car_tools.headless`), so with the same
package and numpy on the workers every column but ``loop_seconds`` is equal
(test/test_sweep_ray.py).

Where the tasks run:

- ``address=None``: a new single-node Ray on this machine (``ray.init(address="local")``: never an
  existing instance, nor ``RAY_ADDRESS``), ``num_cpus`` worker processes, no dashboard, usage
  statistics off, every socket on the loopback interface (Ray's own switch for that,
  ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, which makes the node address 127.0.0.1), shut down when
  the map ends, fails or is interrupted. Ray >= 2.54 has no ``local_mode`` (the in-driver serial
  mode was removed; ``ray.init(local_mode=True)`` raises), so this small real cluster is "Ray's
  local mode" here: about 3-5 s to start on the 2-core machine, ~1.5 s to stop. The workers run the
  driver's interpreter and environment, so they import the installed (or editable) package.
- ``address="HOST:6379"`` (``ray start --head`` on the head node, ``ray start --address HOST:6379``
  on each worker node) or ``"auto"`` or ``"ray://HOST:10001"`` (Ray Client): that cluster. This
  driver's copy of the project's packages (:data:`PACKAGES`) is shipped to the job's workers as a
  ``runtime_env`` ``py_modules`` upload, so the cluster runs exactly the driver's code; their
  third-party requirements (numpy, pyyaml, osqp, ompl, ...: requirements.txt) and the same Ray and
  Python must be installed on every node (simplest: ``pip install '.[ray]'`` of the same checkout).
  The same numpy release on every node keeps the rows bit-identical to a local sweep. Checked with
  a head node run from a virtual environment without this package (only its requirements and Ray):
  the workers imported ``car_tools`` from the upload, and the rows equalled the local executor's.
  An address where no cluster answers: ``ray.init`` keeps retrying for minutes (Ctrl-C stops it).
  A cluster bound to the loopback (``ray start --head --node-ip-address 127.0.0.1`` with
  ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``) needs that variable in the driver's environment too, or
  ``ray.init`` rewrites ``127.0.0.1`` to this machine's network address and waits there.
- Ray already initialised by the caller: used as it is, and left running.
"""
from __future__ import annotations

import contextlib
import logging
import os
import time
from typing import Any, Callable, Iterable, Iterator, Sequence

#: How to install the optional dependency (setup.py ``extras_require``).
INSTALL_HINT = "pip install '.[ray]'"
#: The project's packages, shipped to a cluster's workers (``runtime_env`` ``py_modules``).
PACKAGES = ("car_common", "car_bag", "car_sim", "car_control", "car_tools")
#: Not uploaded with :data:`PACKAGES`.
EXCLUDES = ["__pycache__", "*.pyc"]
#: The environment of a Ray that :func:`map_chunks` starts on this machine, while it starts (the values
#: already in the environment win). The second keeps every Ray socket on 127.0.0.1.
LOCAL_ENV = {"RAY_USAGE_STATS_ENABLED": "0", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}

_END = object()
Chunk = Sequence[Any]
Rows = list  # list[dict[str, Any]]: a chunk's rows, in the chunk's order


class RayNotInstalledError(ImportError, ValueError):
    """``--executor ray`` without Ray installed (a ValueError too: ``car`` prints it as a usage error)."""


def import_ray() -> Any:
    """The ``ray`` module, or :class:`RayNotInstalledError` naming the extra to install."""
    try:
        import ray
    except ImportError as exc:
        raise RayNotInstalledError(f"--executor ray needs Ray, an optional extra of this package: "
                                   f"{INSTALL_HINT} (or: pip install -e '.[ray]' in a checkout); {exc}") from exc
    return ray


def project_modules() -> list[Any]:
    """The module objects of :data:`PACKAGES` (what ``py_modules`` uploads: each package's folder)."""
    import importlib

    return [importlib.import_module(name) for name in PACKAGES]


def cluster_runtime_env(runtime_env: dict[str, Any] | None = None) -> dict[str, Any]:
    """``runtime_env`` for a cluster job: the caller's, plus this driver's packages as ``py_modules``."""
    env = dict(runtime_env or {})
    env.setdefault("py_modules", project_modules())
    env.setdefault("excludes", list(EXCLUDES))
    return env


def map_chunks(fn: Callable[[Chunk], Rows], chunks: Iterable[Chunk], address: str | None = None,
               num_cpus: int | None = None, *, runtime_env: dict[str, Any] | None = None,
               max_in_flight: int | None = None, log: Callable[[str], None] | None = None
               ) -> Iterator[Rows]:
    """``fn(chunk)`` for every chunk as a Ray task (one CPU each); yields each result as its task
    finishes (``ray.wait``: completion order, not the chunks' order).

    ``address``: None starts a local Ray of ``num_cpus`` CPUs (default: all) and stops it at the
    end; otherwise the cluster to connect to (``num_cpus`` is then refused: the cluster has its own).
    ``max_in_flight``: tasks submitted ahead (default: twice the cluster's CPUs), so ``chunks`` may be
    a lazy iterable. ``log``: gets one line when Ray is up (its start-up time and CPUs).
    Ray is imported here (:class:`RayNotInstalledError` if it is missing), before the first chunk is
    asked for; Ray is started on the first ``next()``. On an error in a task (re-raised as Ray's
    ``RayTaskError``, an instance of the task's exception class), on ``KeyboardInterrupt`` or when
    the caller closes the generator, the tasks not finished are cancelled and the Ray this call
    started is shut down.
    """
    if num_cpus is not None and num_cpus < 1:
        raise ValueError(f"num_cpus must be >= 1, got {num_cpus}")
    if address is not None and num_cpus is not None:
        raise ValueError("num_cpus is for the local Ray only: a cluster (address) has its own CPUs")
    ray = import_ray()
    return _map(ray, fn, chunks, address, num_cpus, runtime_env, max_in_flight, log)


@contextlib.contextmanager
def _local_environment(ray: Any) -> Iterator[None]:
    """:data:`LOCAL_ENV` while a local Ray starts (its processes inherit it), then the old values.
    Ray reads the loopback switch when ``ray`` is imported (``ray_constants.ENABLE_RAY_CLUSTER``), so
    that constant follows the switch for the start too (the process may connect to a cluster later)."""
    old = {key: os.environ.get(key) for key in LOCAL_ENV}
    for key, value in LOCAL_ENV.items():
        os.environ.setdefault(key, value)
    constants = getattr(getattr(ray, "_private", None), "ray_constants", None)
    saved = getattr(constants, "ENABLE_RAY_CLUSTER", None)
    if saved is not None:
        constants.ENABLE_RAY_CLUSTER = os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"].lower() in ("1", "true")
    try:
        yield
    finally:
        if saved is not None:
            constants.ENABLE_RAY_CLUSTER = saved
        for key, value in old.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _init(ray: Any, address: str | None, num_cpus: int | None, runtime_env: dict[str, Any] | None) -> None:
    common = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
    if address is None:
        with _local_environment(ray):
            ray.init(address="local", num_cpus=num_cpus, runtime_env=runtime_env, **common)
    else:
        try:
            ray.init(address=address, runtime_env=cluster_runtime_env(runtime_env), **common)
        except ConnectionError as exc:
            raise ValueError(f"--address {address}: no Ray cluster there ({' '.join(str(exc).split())[:300]})"
                             ) from exc


def _map(ray: Any, fn: Callable[[Chunk], Rows], chunks: Iterable[Chunk], address: str | None,
         num_cpus: int | None, runtime_env: dict[str, Any] | None, max_in_flight: int | None,
         log: Callable[[str], None] | None) -> Iterator[Rows]:
    started = False
    pending: list[Any] = []
    try:
        if not ray.is_initialized():
            t0 = time.perf_counter()
            started = True  # even if init fails half-way: shutdown() what it left
            _init(ray, address, num_cpus, runtime_env)
            cpus = int(ray.cluster_resources().get("CPU", 1))
            if log is not None:
                where = "local" if address is None else f"cluster {address}"
                log(f"car sweep: Ray {ray.__version__} ({where}, {cpus} CPUs) up in {time.perf_counter() - t0:.1f} s")
        else:
            cpus = int(ray.cluster_resources().get("CPU", 1))
        ahead = max_in_flight if max_in_flight is not None else max(2, 2 * cpus)
        task = ray.remote(num_cpus=1)(fn)
        source = iter(chunks)
        exhausted = False
        while True:
            while not exhausted and len(pending) < ahead:
                chunk = next(source, _END)
                if chunk is _END:
                    exhausted = True
                else:
                    pending.append(task.remote(list(chunk)))
            if not pending:
                return
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        for ref in pending:
            try:
                ray.cancel(ref, force=True)
            except Exception:  # noqa: BLE001,S110 - best effort: shutdown() ends them anyway
                pass
        if started:
            ray.shutdown()
