"""Where a sweep's runs execute: ``local`` (forked processes) or ``ray`` (Ray tasks).

Both run :func:`~arm_clac.sweep.task.execute_run` on each run's config text and call
``on_done(run, outcome)`` in this process as each run ends, in the order they end (the
table is sorted by the plan afterwards, so it does not depend on that order).

- ``local``: :func:`arm_clac.workers.run_tasks`, one forked child per run, ``jobs`` at a
  time; a child that dies is a ``"failed"`` run with the signal or status.
- ``ray``: ``ray.init(address=...)`` (``None``: a local Ray started for the sweep with
  ``jobs`` CPUs and no dashboard), one task of one CPU per run, no retries. The task
  receives the config text only; the worker loads the arm from the paths in it (on a
  cluster, arm_clac and any user model file must exist on every node), and the folders
  this process found the configs' plugins in (:func:`arm_clac.plugins.search_path`), which
  it puts on its ``sys.path`` before reading the config.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Sequence
from typing import Any

from arm_clac.errors import ConfigError
from arm_clac.plugins import search_path
from arm_clac.sweep.plan import PlannedRun
from arm_clac.sweep.task import RunOutcome, execute_run, failed, warm_up
from arm_clac.workers import Failure, run_tasks

BACKENDS = ("local", "ray")
"""Values of ``--backend``."""

RAY_HINT = "pip install 'arm_clac[ray]'"
"""How to get Ray."""

OnDone = Callable[[PlannedRun, RunOutcome], None]


def check_backend(backend: str) -> None:
    """Refuse an unknown backend, or ``ray`` when Ray is not installed (before any work)."""
    if backend not in BACKENDS:
        raise ConfigError(f"unknown --backend {backend!r}; choose one of: {', '.join(BACKENDS)}")
    if backend == "ray" and importlib.util.find_spec("ray") is None:
        raise ConfigError(f"--backend ray needs Ray, which is not installed: {RAY_HINT}")


class Backend:
    """A started backend: :meth:`run` as many batches as needed, then :meth:`close`."""

    def run(self, runs: Sequence[PlannedRun], on_done: OnDone) -> None:
        """Execute ``runs``, calling ``on_done`` as each ends."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the workers."""


class LocalBackend(Backend):
    """Forked worker processes, ``jobs`` at a time."""

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs

    def run(self, runs: Sequence[PlannedRun], on_done: OnDone) -> None:
        """Each run in its own forked child (:func:`~arm_clac.workers.run_tasks`)."""

        def done(run: PlannedRun, outcome: RunOutcome | Failure) -> None:
            on_done(run, failed(outcome.reason) if isinstance(outcome, Failure) else outcome)

        if self.jobs > 1 and len(runs) > 1:
            warm_up([r.config_text for r in runs])
        run_tasks(lambda r: execute_run(r.config_text), runs, self.jobs, done)


class RayBackend(Backend):
    """One Ray task per run on a local or remote Ray cluster."""

    def __init__(self, jobs: int, address: str | None) -> None:
        import ray

        self.ray: Any = ray
        try:
            if address is None:
                ray.init(
                    num_cpus=jobs, include_dashboard=False, log_to_driver=False,
                    configure_logging=False,
                )  # fmt: skip
            else:
                ray.init(address=address, log_to_driver=False, configure_logging=False)
        except Exception as exc:  # a wrong address, a cluster that refuses: one line
            where = f"--address {address}" if address else "a local Ray"
            message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ConfigError(f"--backend ray: cannot start or reach {where}: {message}") from None
        self.task: Any = ray.remote(num_cpus=1, max_retries=0)(execute_run)

    def run(self, runs: Sequence[PlannedRun], on_done: OnDone) -> None:
        """Submit every run; collect them as they finish (a crashed worker: failed run)."""
        ray = self.ray
        folders = search_path()  # where this process found the configs' plugins
        pending = {self.task.remote(r.config_text, folders): r for r in runs}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    run = pending.pop(ref)
                    try:
                        outcome = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        outcome = failed(f"ray: {type(exc).__name__}: {str(exc)[:200]}")
                    on_done(run, outcome)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        """Disconnect (and stop the local Ray this sweep started)."""
        self.ray.shutdown()


def start_backend(backend: str, jobs: int, address: str | None) -> Backend:
    """The started backend (:func:`check_backend` first)."""
    if backend == "ray":
        return RayBackend(jobs, address)
    if address is not None:
        raise ConfigError("--address applies to --backend ray only")
    return LocalBackend(jobs)
