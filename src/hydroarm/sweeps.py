"""Disturbance sweeps: grid and Monte Carlo runs of task files, stored as they finish.

A sweep spec (``tasks/sweep_*.toml``) names a base task file, axes, replicates and
controllers::

    [sweep]
    base = "line_disturbed.toml"   # task file, relative to the spec
    controllers = ["mrc", "pid"]   # default: both
    replicates = 3                 # seeds per grid point (default 1)
    seed = 1                       # the spec seed every episode seed derives from
    metrics = ["task_ise"]         # shown by sweep-report (default: a standard set)

    [set]                          # fixed overrides of the base (dotted task-file keys)
    "task.duration" = 10.0

    [axes]
    current_speed = [0.0, 0.5, 1.0]                     # a list of values (grid)
    current_direction = { start = 0.0, stop = 270.0, num = 4 }  # linspace (grid)
    payload = { distribution = "uniform", low = 0.0, high = 10.0, bins = 5 }  # Monte Carlo

An axis is an alias from :data:`ALIASES` or any dotted task-file key
(``"plant.payload"``, ``"controller.pid.K_P"``). List and linspace axes span a
full grid; a distribution axis draws a fresh value for every replicate
(distributions: :data:`DISTRIBUTIONS`). Episodes are the product grid point ×
replicate × controller.

Seeds: replicate r of a spec seeded s runs with the episode seed
``SeedSequence(s, spawn_key=(r, 0))`` (plant uncertainty, sensor noise and the
Gauss–Markov current) and draws distribution axis i from
``SeedSequence(s, spawn_key=(r, 1 + i))``. The same seed is used at every grid
point and for both controllers (common random numbers: differences between axis
values and controllers are not masked by different noise realisations). Results
depend only on the spec, never on the executor or the worker count.

Store: ``DIR/sweep.sqlite`` (WAL journal; one transaction per finished episode;
the episode key is the primary key, so a re-run skips what is stored) and
``DIR/episodes.csv`` (exported at the end, or with :func:`export_csv`). Schema::

    meta(key TEXT PRIMARY KEY, value TEXT)   -- spec, fingerprint, axes, metrics
    episodes(
        key TEXT PRIMARY KEY,  -- JSON {"controller", "replicate", axis: value...}
        idx INTEGER UNIQUE,    -- position in the expanded episode list
        controller TEXT, replicate INTEGER, seed INTEGER,
        params TEXT,           -- JSON {axis: value}
        status TEXT,           -- "ok" | "diverged" | "failed"
        reason TEXT,           -- why it diverged or failed ("" when ok)
        metrics TEXT,          -- JSON {metric: value} (hydroarm.metrics; {} unless ok)
        wall_s REAL, worker TEXT, finished_at TEXT)
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import hashlib
import json
import math
import multiprocessing
import os
import socket
import sqlite3
import time
import tomllib
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from hydroarm.params import ParameterError

#: Axis aliases → the task-file keys they set (all keys get the same value).
ALIASES: dict[str, tuple[str, ...]] = {
    "current_speed": ("plant.current.speed",),
    "current_direction": ("plant.current.sideslip",),
    "current_attack": ("plant.current.attack",),
    "current_tau": ("plant.current.gauss_markov.tau",),
    "current_sigma": ("plant.current.gauss_markov.sigma",),
    "payload": ("plant.payload",),
    "uncertainty": ("plant.uncertainty",),
    "delay": ("actuator.delay",),
    "noise": ("sensor.noise_mean", "sensor.noise_std"),
    "noise_std": ("sensor.noise_std",),
    "noise_mean": ("sensor.noise_mean",),
    "mode": ("plant.mode",),
    "trajectory": ("task.trajectory",),
}

#: Distributions of Monte Carlo axes and their parameters.
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "normal": ("mean", "std"),
    "choice": ("values",),
}

#: Metrics the report shows by default (hydroarm.metrics names).
DEFAULT_METRICS = ("task_ise", "task_rms_after_cut", "joint_ise", "motor_rms")

STATUSES = ("ok", "diverged", "failed")
_TOP = ("sweep", "set", "axes")
_SWEEP_KEYS = ("base", "controllers", "replicates", "seed", "metrics", "name")
CONTROLLERS = ("mrc", "pid")


class SweepError(ParameterError):
    """A sweep spec or output folder that cannot be used; the message names the key."""


@dataclasses.dataclass(frozen=True)
class Axis:
    """One sweep axis.

    Attributes:
        name: as written in the spec (an alias or a dotted task-file key).
        keys: the task-file keys it sets.
        values: grid values (empty for a distribution axis).
        distribution: the distribution's name ("" for a grid axis).
        params: the distribution's parameters.
        bins: report bins of a distribution axis.
    """

    name: str
    keys: tuple[str, ...]
    values: tuple[Any, ...] = ()
    distribution: str = ""
    params: tuple[tuple[str, Any], ...] = ()
    bins: int = 5

    def draw(self, rng: np.random.Generator) -> Any:
        """One value of a distribution axis."""
        p = dict(self.params)
        if self.distribution == "uniform":
            return float(rng.uniform(p["low"], p["high"]))
        if self.distribution == "loguniform":
            return float(math.exp(rng.uniform(math.log(p["low"]), math.log(p["high"]))))
        if self.distribution == "normal":
            return float(rng.normal(p["mean"], p["std"]))
        values = p["values"]
        return values[int(rng.integers(len(values)))]


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep spec.

    Attributes:
        base: the base task document (parsed TOML, with ``[set]`` applied).
        base_path: the base task file.
        axes: the axes, in spec order.
        controllers: controller names.
        replicates: replicates per grid point.
        seed: the spec seed.
        metrics: metrics for the report.
        name: a label (the spec's stem by default).
        text: the spec's source text.
    """

    base: Mapping[str, Any]
    base_path: str
    axes: tuple[Axis, ...]
    controllers: tuple[str, ...]
    replicates: int
    seed: int
    metrics: tuple[str, ...]
    name: str
    text: str = ""


@dataclasses.dataclass(frozen=True)
class EpisodeTask:
    """One episode of a sweep: picklable, self-contained.

    Attributes:
        index: position in the expanded list.
        key: unique key (JSON of controller, replicate and axis values).
        controller: "mrc" or "pid".
        replicate: replicate number.
        seed: the episode seed (written into ``task.seed``).
        params: axis name → value.
        doc: the complete task document to run.
    """

    index: int
    key: str
    controller: str
    replicate: int
    seed: int
    params: Mapping[str, Any]
    doc: Mapping[str, Any]


# --- spec parsing ------------------------------------------------------------------


def _set_key(doc: dict[str, Any], dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    node = doc
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise SweepError(f"{dotted}: {part!r} is not a table in the task file")
        node = child
    node[parts[-1]] = value


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SweepError(f"{where}: must be a finite number, got {value!r}")
    return float(value)


def _axis(name: str, raw: Any, where: str) -> Axis:
    keys = ALIASES.get(name)
    if keys is None:
        if "." not in name:
            raise SweepError(
                f"{where}: unknown axis {name!r}; use one of {', '.join(sorted(ALIASES))} "
                'or a dotted task-file key such as "plant.payload"'
            )
        keys = (name,)
    if isinstance(raw, list):
        raw = {"values": raw}
    if not isinstance(raw, Mapping):
        raise SweepError(f"{where}: must be a list of values or a table, got {raw!r}")
    raw = dict(raw)
    bins = raw.pop("bins", 5)
    if isinstance(bins, bool) or not isinstance(bins, int) or bins < 1:
        raise SweepError(f"{where} bins: must be an integer >= 1, got {bins!r}")
    if "distribution" in raw:
        dist = raw.pop("distribution")
        if dist not in DISTRIBUTIONS:
            raise SweepError(
                f"{where}: unknown distribution {dist!r}; choose from {', '.join(DISTRIBUTIONS)}"
            )
        needed = DISTRIBUTIONS[dist]
        missing = [k for k in needed if k not in raw]
        extra = sorted(set(raw) - set(needed))
        if missing or extra:
            raise SweepError(
                f"{where}: distribution {dist!r} takes {', '.join(needed)}"
                + (f"; missing {', '.join(missing)}" if missing else "")
                + (f"; unknown {', '.join(extra)}" if extra else "")
            )
        if dist == "choice":
            values = raw["values"]
            if not isinstance(values, list) or not values:
                raise SweepError(f"{where} values: must be a non-empty list, got {values!r}")
            params: dict[str, Any] = {"values": tuple(values)}
        else:
            a, b = needed
            params = {k: _number(f"{where} {k}", raw[k]) for k in needed}
            if dist in ("uniform", "loguniform") and not params[a] < params[b]:
                raise SweepError(
                    f"{where}: empty range, low ({params[a]}) must be < high ({params[b]})"
                )
            if dist == "loguniform" and params[a] <= 0:
                raise SweepError(f"{where}: loguniform needs low > 0, got {params[a]}")
            if dist == "normal" and not params[b] > 0:
                raise SweepError(f"{where}: normal needs std > 0, got {params[b]}")
        return Axis(name, keys, (), dist, tuple(params.items()), bins)
    if "values" in raw:
        extra = sorted(set(raw) - {"values"})
        if extra:
            raise SweepError(f"{where}: unknown key {extra[0]!r} next to values")
        values = raw["values"]
        if not isinstance(values, list) or not values:
            raise SweepError(f"{where}: empty range (values must be a non-empty list)")
        if len({json.dumps(v, sort_keys=True) for v in values}) != len(values):
            raise SweepError(f"{where}: repeated values {values!r}")
        return Axis(name, keys, tuple(values), bins=bins)
    if {"start", "stop", "num"} <= set(raw):
        extra = sorted(set(raw) - {"start", "stop", "num"})
        if extra:
            raise SweepError(f"{where}: unknown key {extra[0]!r}")
        num = raw["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise SweepError(f"{where}: empty range (num must be an integer >= 1, got {num!r})")
        start, stop = _number(f"{where} start", raw["start"]), _number(f"{where} stop", raw["stop"])
        if num > 1 and start == stop:
            raise SweepError(f"{where}: empty range (start = stop = {start} with num = {num})")
        values = [float(v) for v in np.linspace(start, stop, num)]
        return Axis(name, keys, tuple(values), bins=bins)
    raise SweepError(
        f"{where}: give values = [...], start/stop/num, or distribution = "
        f"{'|'.join(DISTRIBUTIONS)} with its parameters; got keys {sorted(raw)}"
    )


def parse_spec(
    doc: Mapping[str, Any], *, spec_dir: Path = Path("."), source: str = ""
) -> SweepSpec:
    """Build a :class:`SweepSpec` from a parsed TOML document.

    Raises:
        SweepError: an unknown table, key, axis or distribution, an empty range, a
            bad value, or a base task file that does not parse with an axis value.
    """
    from hydroarm import taskfile

    at = f"{source}: " if source else ""
    extra = sorted(set(doc) - set(_TOP))
    if extra:
        raise SweepError(f"{at}unknown table {extra[0]!r}; known: {', '.join(_TOP)}")
    sweep = doc.get("sweep")
    if not isinstance(sweep, Mapping):
        raise SweepError(f"{at}missing [sweep] table (base, controllers, replicates, seed)")
    extra = sorted(set(sweep) - set(_SWEEP_KEYS))
    if extra:
        raise SweepError(
            f"{at}[sweep]: unknown key {extra[0]!r}; known keys: {', '.join(_SWEEP_KEYS)}"
        )
    if "base" not in sweep or not isinstance(sweep["base"], str):
        raise SweepError(f"{at}[sweep] base: the base task file (a string) is required")
    base_path = (spec_dir / sweep["base"]).resolve()
    try:
        base_doc = tomllib.loads(base_path.read_text())
    except OSError as exc:
        raise SweepError(f"{at}[sweep] base: cannot read {base_path}: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{at}[sweep] base: {base_path} is not valid TOML: {exc}") from exc
    controllers = sweep.get("controllers", list(CONTROLLERS))
    if isinstance(controllers, str):
        controllers = [controllers]
    if (
        not isinstance(controllers, list)
        or not controllers
        or any(c not in CONTROLLERS for c in controllers)
        or len(set(controllers)) != len(controllers)
    ):
        raise SweepError(
            f"{at}[sweep] controllers: a non-empty list of distinct names among "
            f"{CONTROLLERS}, got {controllers!r}"
        )
    replicates = sweep.get("replicates", 1)
    if isinstance(replicates, bool) or not isinstance(replicates, int) or replicates < 1:
        raise SweepError(f"{at}[sweep] replicates: must be an integer >= 1, got {replicates!r}")
    seed = sweep.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"{at}[sweep] seed: must be an integer >= 0, got {seed!r}")
    metrics = sweep.get("metrics", list(DEFAULT_METRICS))
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise SweepError(f"{at}[sweep] metrics: a non-empty list of metric names")
    name = sweep.get("name", Path(source).stem if source else "sweep")
    overrides = doc.get("set", {})
    if not isinstance(overrides, Mapping):
        raise SweepError(f"{at}[set]: must be a table of dotted task-file keys")
    base = copy.deepcopy(base_doc)
    for key, value in _flatten(overrides):
        _set_key(base, key, value)
    try:
        taskfile.parse(base, source=f"{base_path} with [set]")
    except taskfile.TaskFileError as exc:
        raise SweepError(f"{at}[set]: {exc}") from exc
    axes_doc = doc.get("axes", {})
    if not isinstance(axes_doc, Mapping):
        raise SweepError(f"{at}[axes]: must be a table")
    axes = tuple(_axis(n, raw, f"{at}[axes] {n}") for n, raw in axes_doc.items())
    # every value of every axis must make a valid task file (checked one axis at a time)
    for axis in axes:
        samples = axis.values or (axis.draw(np.random.default_rng(0)),)
        for value in samples:
            trial = copy.deepcopy(base)
            for key in axis.keys:
                _set_key(trial, key, value)
            try:
                taskfile.parse(trial)
            except taskfile.TaskFileError as exc:
                raise SweepError(f"{at}[axes] {axis.name} = {value!r}: {exc}") from exc
    return SweepSpec(
        base=base,
        base_path=str(base_path),
        axes=axes,
        controllers=tuple(controllers),
        replicates=replicates,
        seed=seed,
        metrics=tuple(metrics),
        name=str(name),
    )


def _flatten(table: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    for k, v in table.items():
        if isinstance(v, Mapping):
            yield from _flatten(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and parse a sweep spec (the base path is relative to the spec's folder).

    Raises:
        SweepError: the file is missing, not TOML, or not a valid spec.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SweepError(f"{path}: cannot read: {exc.strerror}") from exc
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: not valid TOML: {exc}") from exc
    spec = parse_spec(doc, spec_dir=path.parent, source=str(path))
    return dataclasses.replace(spec, text=text)


# --- expansion -----------------------------------------------------------------------


def episode_seed(spec_seed: int, replicate: int) -> int:
    """The episode seed of ``replicate`` (plant uncertainty, sensor noise, current)."""
    ss = np.random.SeedSequence(spec_seed, spawn_key=(replicate, 0))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def _axis_rng(spec_seed: int, replicate: int, axis_index: int) -> np.random.Generator:
    return np.random.default_rng(
        np.random.SeedSequence(spec_seed, spawn_key=(replicate, 1 + axis_index))
    )


def episode_key(controller: str, replicate: int, params: Mapping[str, Any]) -> str:
    """The unique key of an episode (canonical JSON)."""
    return json.dumps(
        {"controller": controller, "replicate": replicate, **params},
        sort_keys=True,
        separators=(",", ":"),
    )


def expand(spec: SweepSpec) -> list[EpisodeTask]:
    """Every episode of the sweep, in a fixed order (grid point, replicate, controller)."""
    grid = [ax for ax in spec.axes if not ax.distribution]
    points: list[dict[str, Any]] = [{}]
    for ax in grid:
        points = [{**p, ax.name: v} for p in points for v in ax.values]
    tasks: list[EpisodeTask] = []
    for point in points:
        for r in range(spec.replicates):
            params = {}
            for i, ax in enumerate(spec.axes):
                params[ax.name] = (
                    ax.draw(_axis_rng(spec.seed, r, i)) if ax.distribution else point[ax.name]
                )
            seed = episode_seed(spec.seed, r)
            doc = copy.deepcopy(dict(spec.base))
            for ax in spec.axes:
                for key in ax.keys:
                    _set_key(doc, key, params[ax.name])
            _set_key(doc, "task.seed", seed)
            for c in spec.controllers:
                tasks.append(
                    EpisodeTask(
                        index=len(tasks),
                        key=episode_key(c, r, params),
                        controller=c,
                        replicate=r,
                        seed=seed,
                        params=params,
                        doc=doc,
                    )
                )
    return tasks


def fingerprint(tasks: Sequence[EpisodeTask]) -> str:
    """SHA-256 of the expanded episodes (keys and task documents)."""
    h = hashlib.sha256()
    for t in tasks:
        h.update(t.key.encode())
        h.update(json.dumps(t.doc, sort_keys=True).encode())
    return h.hexdigest()


# --- one episode (runs in a worker) -------------------------------------------------------


def run_task(task: EpisodeTask) -> dict[str, Any]:
    """Run one episode; never raises for a diverged or failed episode.

    Returns:
        A dict with status ("ok" | "diverged" | "failed"), reason, metrics,
        wall_s [s] and worker (host:pid).
    """
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    from hydroarm import experiment, taskfile
    from hydroarm.episode import DivergedError, run_episode

    t0 = time.perf_counter()
    status, reason, metrics = "ok", "", {}
    try:
        exp = taskfile.parse(task.doc)
        ep, _ = run_episode(exp.env, experiment.make_policy(exp, task.controller))
        metrics = experiment.episode_metrics(exp.env, ep)
        bad = sorted(k for k, v in metrics.items() if not math.isfinite(v))
        if bad:
            status, reason = "diverged", f"non-finite metrics: {', '.join(bad)}"
    except DivergedError as exc:
        status, reason = "diverged", str(exc)
    except Exception as exc:  # noqa: BLE001 - recorded, the sweep goes on
        status, reason = "failed", f"{type(exc).__name__}: {exc}"
    return {
        "status": status,
        "reason": reason,
        "metrics": {k: float(v) for k, v in metrics.items()} if status == "ok" else {},
        "wall_s": time.perf_counter() - t0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


# --- executors -------------------------------------------------------------------


class Executor:
    """Runs a picklable function over items; results in completion or input order."""

    def imap_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple]:
        """Yield (item, fn(item)) as each finishes."""
        raise NotImplementedError

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
        """[fn(item) for item in items], computed by the workers, in input order."""
        items = list(items)
        out: dict[int, Any] = {}
        for (i, _), res in self.imap_unordered(_Indexed(fn), list(enumerate(items))):
            out[i] = res
        return [out[i] for i in range(len(items))]

    def __call__(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
        """A ``map``-like callable (for ``scipy.optimize.differential_evolution(workers=)``)."""
        return self.map(fn, items)

    def close(self) -> None:
        """Release the workers."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Indexed:
    """fn on the second element of (index, item) (picklable)."""

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        self.fn = fn

    def __call__(self, pair: tuple[int, Any]) -> Any:
        return self.fn(pair[1])


class LocalExecutor(Executor):
    """A process pool (spawn context: every worker imports hydroarm and builds its models).

    With ``workers == 1`` the episodes run in this process, one after another.

    Args:
        workers: number of worker processes, >= 1.
    """

    def __init__(self, workers: int = 1) -> None:
        if workers < 1:
            raise SweepError(f"--workers must be >= 1, got {workers}")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context("spawn")
        )

    def imap_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple]:
        """Yield (item, fn(item)) as each finishes; a dead worker's item is retried once."""
        if self.workers == 1:
            for item in items:
                yield item, fn(item)
            return
        if self._pool is None:
            self._pool = self._new_pool()
        attempts = [0] * len(items)
        pending = {self._pool.submit(fn, it): i for i, it in enumerate(items)}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = pending.pop(fut)
                    try:
                        res = fut.result()
                    except BrokenProcessPool:
                        # a worker died (segfault, OOM kill): new pool, resubmit what is left
                        attempts[i] += 1
                        redo = [i] + [j for j in pending.values()]
                        pending.clear()
                        self._pool.shutdown(wait=False, cancel_futures=True)
                        self._pool = self._new_pool()
                        for j in redo:
                            if attempts[j] > 1:
                                yield items[j], _WorkerDied()
                            else:
                                pending[self._pool.submit(fn, items[j])] = j
                        break
                    yield items[i], res
        finally:
            if pending and self._pool is not None:
                for fut in pending:
                    fut.cancel()

    def close(self) -> None:
        """Shut the pool down (cancelling what has not started)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class _WorkerDied:
    """Marker result: the worker process died (twice) on this item."""

    def __init__(self, reason: str = "the worker process died") -> None:
        self.reason = reason


class RayExecutor(Executor):
    """Ray tasks on an existing cluster (``address``) or a local one bound to 127.0.0.1.

    Args:
        workers: CPUs of the local cluster (ignored when joining one).
        address: a cluster address ("auto", "ray://host:10001", "host:6379").
    """

    def __init__(self, workers: int = 1, address: str | None = None) -> None:
        try:
            import ray
        except ImportError as exc:
            raise SweepError(
                "--executor ray needs Ray: pip install 'hydroarm[ray]' (or pip install ray)"
            ) from exc
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            env = {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "osmesa")}
            if os.environ.get("PYTHONPATH"):
                env["PYTHONPATH"] = os.environ["PYTHONPATH"]
            if address:
                ray.init(address=address, runtime_env={"env_vars": env}, log_to_driver=False)
            else:
                ray.init(
                    num_cpus=workers,
                    include_dashboard=False,
                    _node_ip_address="127.0.0.1",
                    runtime_env={"env_vars": env},
                    log_to_driver=False,
                    configure_logging=False,
                )
            self._started = True
        self._remote: dict[int, Any] = {}

    def imap_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple]:
        """Yield (item, fn(item)) as each Ray task finishes."""
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=1)(_call)
        fn_ref = ray.put(fn)
        refs = {remote.remote(fn_ref, it): i for i, it in enumerate(items)}
        try:
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                for ref in ready:
                    i = refs.pop(ref)
                    try:
                        res = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        res = _WorkerDied(repr(exc))
                    yield items[i], res
        finally:
            for ref in refs:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        """Shut down the local cluster if this executor started it."""
        if self._started:
            self._ray.shutdown()
            self._started = False


def _call(fn: Callable[[Any], Any], item: Any) -> Any:
    return fn(item)


def make_executor(kind: str = "local", workers: int = 1, address: str | None = None) -> Executor:
    """The executor ``kind`` ("local" or "ray").

    Raises:
        SweepError: unknown kind, workers < 1, or Ray missing.
    """
    if workers < 1:
        raise SweepError(f"--workers must be >= 1, got {workers}")
    if kind == "local":
        if address:
            raise SweepError("--address is for --executor ray")
        return LocalExecutor(workers)
    if kind == "ray":
        return RayExecutor(workers, address)
    raise SweepError(f"--executor must be 'local' or 'ray', got {kind!r}")


# --- the store --------------------------------------------------------------------------

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS episodes (
    key TEXT PRIMARY KEY,
    idx INTEGER NOT NULL UNIQUE,
    controller TEXT NOT NULL,
    replicate INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    params TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'diverged', 'failed')),
    reason TEXT NOT NULL,
    metrics TEXT NOT NULL,
    wall_s REAL NOT NULL,
    worker TEXT NOT NULL,
    finished_at TEXT NOT NULL
);
"""

STORE_NAME = "sweep.sqlite"
CSV_NAME = "episodes.csv"


class Store:
    """The SQLite store of a sweep folder (see the module docstring for the schema).

    Args:
        path: the database file.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.conn = sqlite3.connect(self.path, timeout=60.0)
        self.conn.execute("PRAGMA journal_mode=WAL")
        self.conn.execute("PRAGMA synchronous=FULL")
        with self.conn:
            self.conn.executescript(_SCHEMA)

    def meta(self) -> dict[str, str]:
        """The meta table."""
        return dict(self.conn.execute("SELECT key, value FROM meta"))

    def claim(self, spec: SweepSpec, tasks: Sequence[EpisodeTask]) -> None:
        """Record the sweep in ``meta``, or check that the folder holds this very sweep.

        Raises:
            SweepError: the folder holds results of a different sweep.
        """
        fp = fingerprint(tasks)
        old = self.meta().get("fingerprint")
        if old is not None and old != fp:
            raise SweepError(
                f"{self.path.parent} holds results of a different sweep (the spec, its base "
                "task file or hydroarm's expansion changed); use another --out or delete "
                f"{self.path}"
            )
        if old is None:
            axes = [
                {
                    "name": a.name,
                    "keys": list(a.keys),
                    "values": list(a.values),
                    "distribution": a.distribution,
                    "bins": a.bins,
                }
                for a in spec.axes
            ]
            with self.conn:
                self.conn.executemany(
                    "INSERT OR REPLACE INTO meta VALUES (?, ?)",
                    [
                        ("fingerprint", fp),
                        ("name", spec.name),
                        ("spec", spec.text),
                        ("base", spec.base_path),
                        ("axes", json.dumps(axes)),
                        ("controllers", json.dumps(list(spec.controllers))),
                        ("metrics", json.dumps(list(spec.metrics))),
                        ("episodes", str(len(tasks))),
                    ],
                )

    def done_keys(self) -> set[str]:
        """Keys of the stored episodes."""
        return {k for (k,) in self.conn.execute("SELECT key FROM episodes")}

    def forget_failed(self) -> int:
        """Delete the failed (not diverged) rows so that they run again; returns how many."""
        with self.conn:
            return self.conn.execute("DELETE FROM episodes WHERE status = 'failed'").rowcount

    def put(self, task: EpisodeTask, result: Mapping[str, Any]) -> None:
        """Store one finished episode (one transaction; a stored key is left as it is)."""
        with self.conn:
            self.conn.execute(
                "INSERT OR IGNORE INTO episodes VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    task.key,
                    task.index,
                    task.controller,
                    task.replicate,
                    task.seed,
                    json.dumps(dict(task.params), sort_keys=True),
                    result["status"],
                    result["reason"],
                    json.dumps(result["metrics"], sort_keys=True),
                    float(result["wall_s"]),
                    result["worker"],
                    time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                ),
            )

    def rows(self) -> list[dict[str, Any]]:
        """Every stored episode, by index, with params and metrics decoded."""
        cur = self.conn.execute("SELECT * FROM episodes ORDER BY idx")
        names = [d[0] for d in cur.description]
        out = []
        for row in cur:
            rec = dict(zip(names, row, strict=True))
            rec["params"] = json.loads(rec["params"])
            rec["metrics"] = json.loads(rec["metrics"])
            out.append(rec)
        return out

    def close(self) -> None:
        """Close the connection."""
        self.conn.close()


def open_store(out: str | os.PathLike[str], *, must_exist: bool = False) -> Store:
    """The store of the sweep folder ``out``.

    Raises:
        SweepError: ``must_exist`` and there is no store in ``out``.
    """
    path = Path(out) / STORE_NAME
    if must_exist and not path.exists():
        raise SweepError(f"{out}: no sweep results here ({STORE_NAME} is missing)")
    return Store(path)


def export_csv(store: Store, path: str | os.PathLike[str]) -> Path:
    """Write the episodes as CSV (one row each; axis and metric columns flattened).

    Columns: idx, controller, replicate, seed, one per axis, status, reason, wall_s,
    then one per metric (empty unless ok). Written atomically.
    """
    from hydroarm.outputs import atomic_path

    rows = store.rows()
    meta = store.meta()
    axes = [a["name"] for a in json.loads(meta.get("axes", "[]"))]
    metric_names = sorted({m for r in rows for m in r["metrics"]})
    header = ["idx", "controller", "replicate", "seed", *axes, "status", "reason", "wall_s"]
    header += metric_names
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            vals = [r["params"].get(a) for a in axes]
            vals = [json.dumps(v) if isinstance(v, list) else v for v in vals]
            w.writerow(
                [r["idx"], r["controller"], r["replicate"], r["seed"], *vals]
                + [r["status"], r["reason"], f"{r['wall_s']:.4f}"]
                + [repr(r["metrics"][m]) if m in r["metrics"] else "" for m in metric_names]
            )
    return path


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """What a sweep run did.

    Attributes:
        total: episodes in the sweep.
        skipped: already stored before this run.
        ran: run now.
        counts: status → number of stored episodes.
        csv: the exported CSV.
        wall_s: wall time of this run [s].
    """

    total: int
    skipped: int
    ran: int
    counts: dict[str, int]
    csv: Path
    wall_s: float


def run_sweep(
    spec: SweepSpec,
    out: str | os.PathLike[str],
    *,
    executor: Executor,
    progress: Callable[[int], None] | None = None,
    retry_failed: bool = False,
    on_total: Callable[[int], None] | None = None,
) -> SweepResult:
    """Run the episodes of ``spec`` not yet stored in ``out``; store each as it finishes.

    Args:
        spec: the sweep.
        out: the sweep folder (created).
        executor: where the episodes run.
        progress: called with 1 per stored episode.
        retry_failed: run "failed" episodes again (diverged ones are kept).
        on_total: called once with the number of episodes to run now.

    Returns:
        A :class:`SweepResult`.

    Raises:
        SweepError: ``out`` holds a different sweep.
    """
    t0 = time.perf_counter()
    tasks = expand(spec)
    store = open_store(out)
    try:
        store.claim(spec, tasks)
        if retry_failed:
            store.forget_failed()
        done = store.done_keys()
        todo = [t for t in tasks if t.key not in done]
        if on_total is not None:
            on_total(len(todo))
        for task, res in executor.imap_unordered(run_task, todo):
            if isinstance(res, _WorkerDied):
                res = {
                    "status": "failed",
                    "reason": res.reason,
                    "metrics": {},
                    "wall_s": 0.0,
                    "worker": "",
                }
            store.put(task, res)
            if progress is not None:
                progress(1)
        csv_path = export_csv(store, Path(out) / CSV_NAME)
        counts = dict(store.conn.execute("SELECT status, COUNT(*) FROM episodes GROUP BY status"))
    finally:
        store.close()
    return SweepResult(
        total=len(tasks),
        skipped=len(tasks) - len(todo),
        ran=len(todo),
        counts={s: counts.get(s, 0) for s in STATUSES},
        csv=csv_path,
        wall_s=time.perf_counter() - t0,
    )


# --- report ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ReportRow:
    """Statistics of one metric for one controller at one axis value (or bin).

    Attributes:
        metric: metric name.
        axis: axis name ("all" for the whole sweep).
        value: the axis value, or the bin "[lo, hi)" of a distribution axis.
        controller: controller name.
        summary: n, mean, std and 95 % CI (units of the metric).
        not_ok: episodes of this group that diverged or failed.
    """

    metric: str
    axis: str
    value: Any
    controller: str
    summary: Any
    not_ok: int


def _group_value(axis: Mapping[str, Any], value: Any, edges: np.ndarray | None) -> Any:
    if edges is None:
        return value
    k = int(np.clip(np.searchsorted(edges, value, side="right") - 1, 0, len(edges) - 2))
    return f"[{edges[k]:.4g}, {edges[k + 1]:.4g})"


def _label(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def report_rows(
    rows: Sequence[Mapping[str, Any]],
    axes: Sequence[Mapping[str, Any]],
    metrics: Sequence[str],
) -> list[ReportRow]:
    """Summaries per metric, axis value and controller (other axes pooled), and overall.

    Only episodes with status "ok" enter the statistics; ``not_ok`` counts the rest.
    """
    from hydroarm.stats import summarize

    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    out: list[ReportRow] = []
    groupings: list[tuple[str, Callable[[Mapping[str, Any]], Any], list[Any]]] = [
        ("all", lambda r: "all", ["all"])
    ]
    for ax in axes:
        name = ax["name"]
        edges = None
        if ax["distribution"]:
            vals = [r["params"][name] for r in rows if isinstance(r["params"].get(name), float)]
            if vals:
                edges = np.linspace(min(vals), max(vals), ax["bins"] + 1)
                edges[-1] = np.nextafter(edges[-1], np.inf)

        def key(r: Mapping[str, Any], name: str = name, ax: Any = ax, edges: Any = edges) -> Any:
            return _label(_group_value(ax, r["params"][name], edges))

        if edges is None:
            order = [_label(v) for v in ax["values"]]
        else:
            order = [_label(_group_value(ax, 0.5 * (a + b), edges)) for a, b in pairwise(edges)]
        groupings.append((name, key, order))
    for metric in metrics:
        for axis_name, key, order in groupings:
            for value in order:
                for c in controllers:
                    group = [r for r in rows if r["controller"] == c and key(r) == value]
                    if not group:
                        continue
                    ok = [r["metrics"].get(metric) for r in group if r["status"] == "ok"]
                    out.append(
                        ReportRow(
                            metric,
                            axis_name,
                            value,
                            c,
                            summarize([v for v in ok if v is not None]),
                            sum(r["status"] != "ok" for r in group),
                        )
                    )
    return out


def format_report(report: Sequence[ReportRow], header: str = "") -> str:
    """The report as a plain-text table (one block per metric)."""
    from hydroarm.metrics import UNITS

    lines = [header] if header else []
    metric = None
    for row in report:
        if row.metric != metric:
            metric = row.metric
            unit = UNITS.get(metric, "")
            lines += [
                "",
                f"{metric} [{unit}]" if unit else metric,
                f"{'axis':<22} {'value':>20} {'ctrl':>5} {'n':>4} {'bad':>4} "
                f"{'mean':>11} {'std':>11} {'95% CI low':>11} {'95% CI high':>11}",
            ]
        s = row.summary
        lines.append(
            f"{row.axis:<22} {str(row.value):>20} {row.controller:>5} {s.n:>4} "
            f"{row.not_ok:>4} {s.mean:>11.4g} {s.std:>11.4g} {s.ci_low:>11.4g} {s.ci_high:>11.4g}"
        )
    return "\n".join(lines) + "\n"


def load_results(out: str | os.PathLike[str]) -> tuple[dict[str, str], list[dict[str, Any]]]:
    """The meta table and the rows of the sweep folder ``out``.

    Raises:
        SweepError: no store in ``out``.
    """
    store = open_store(out, must_exist=True)
    try:
        return store.meta(), store.rows()
    finally:
        store.close()


def write_report(
    out: str | os.PathLike[str],
    *,
    metrics: Sequence[str] | None = None,
    plots_dir: str | os.PathLike[str] | None = None,
) -> tuple[str, list[Path]]:
    """The report of a sweep folder: the table text and the plots written.

    Writes ``report.txt`` and, in ``plots_dir`` (default ``out/plots``), one figure
    per axis (mean ± 95 % CI of each metric against the axis, per controller) and
    ``mrc_vs_pid.png`` (paired episodes: the same seed and axis values).

    Raises:
        SweepError: no store, or a metric no episode has.
    """
    from hydroarm.outputs import atomic_path

    meta, rows = load_results(out)
    axes = json.loads(meta.get("axes", "[]"))
    metrics = list(metrics or json.loads(meta.get("metrics", json.dumps(list(DEFAULT_METRICS)))))
    known = {m for r in rows for m in r["metrics"]}
    unknown = [m for m in metrics if known and m not in known]
    if unknown:
        raise SweepError(f"unknown metric {unknown[0]!r}; known: {', '.join(sorted(known))}")
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    total = meta.get("episodes", "?")
    header = (
        f"sweep {meta.get('name', '')}: {len(rows)} of {total} episodes stored "
        f"({', '.join(f'{k} {v}' for k, v in counts.items())}); statistics over ok episodes, "
        "other axes pooled; 95 % CI = mean ± t(0.975, n−1)·s/√n"
    )
    report = report_rows(rows, axes, metrics)
    text = format_report(report, header)
    for r in rows:
        if r["status"] != "ok":
            text += f"\n{r['status']}: {r['key']}: {r['reason']}"
    if any(r["status"] != "ok" for r in rows):
        text += "\n"
    with atomic_path(Path(out) / "report.txt") as tmp:
        tmp.write_text(text)
    pdir = Path(plots_dir) if plots_dir is not None else Path(out) / "plots"
    written = _report_plots(report, rows, axes, metrics, pdir)
    return text, written


def _report_plots(
    report: Sequence[ReportRow],
    rows: Sequence[Mapping[str, Any]],
    axes: Sequence[Mapping[str, Any]],
    metrics: Sequence[str],
    pdir: Path,
) -> list[Path]:
    from hydroarm import plots
    from hydroarm.metrics import UNITS

    plt = plots.plt
    written: list[Path] = []
    for ax_meta in axes:
        name = ax_meta["name"]
        fig, axs = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.6), squeeze=False)
        for m_i, metric in enumerate(metrics):
            ax = axs[0, m_i]
            sel = [r for r in report if r.metric == metric and r.axis == name]
            labels = list(dict.fromkeys(str(r.value) for r in sel))
            numeric = not ax_meta["distribution"] and all(
                isinstance(v, int | float) for v in ax_meta["values"]
            )
            for c in dict.fromkeys(r.controller for r in sel):
                pts = [r for r in sel if r.controller == c]
                x = (
                    [float(r.value) for r in pts]
                    if numeric
                    else [labels.index(str(r.value)) for r in pts]
                )
                y = np.array([r.summary.mean for r in pts])
                err = np.array([r.summary.half_width for r in pts])
                colour, label = plots._style(c)
                ax.errorbar(
                    x, y, yerr=np.nan_to_num(err), color=colour, label=label, marker="o", capsize=3
                )
            if not numeric:
                ax.set_xticks(range(len(labels)))
                ax.set_xticklabels(labels, rotation=30, fontsize=7)
            ax.set_xlabel(name)
            unit = UNITS.get(metric, "")
            ax.set_ylabel(f"{metric} [{unit}]" if unit else metric)
            ax.grid(alpha=0.3)
            if m_i == 0:
                ax.legend(fontsize=8)
        fig.suptitle(f"mean ± 95 % CI against {name} (other axes pooled)")
        path = pdir / f"axis_{name.replace('.', '_')}.png"
        plots.save(fig, path)
        written.append(path)
    controllers = {r["controller"] for r in rows}
    if {"mrc", "pid"} <= controllers:
        pairs: dict[tuple, dict[str, Mapping[str, Any]]] = {}
        for r in rows:
            if r["status"] == "ok":
                k = (r["replicate"], json.dumps(r["params"], sort_keys=True))
                pairs.setdefault(k, {})[r["controller"]] = r
        both = [p for p in pairs.values() if {"mrc", "pid"} <= set(p)]
        fig, axs = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 4), squeeze=False)
        for m_i, metric in enumerate(metrics):
            ax = axs[0, m_i]
            x = np.array([p["pid"]["metrics"].get(metric, np.nan) for p in both])
            y = np.array([p["mrc"]["metrics"].get(metric, np.nan) for p in both])
            ax.scatter(x, y, s=12, alpha=0.7)
            finite = np.isfinite(x) & np.isfinite(y)
            if finite.any():
                lo = min(x[finite].min(), y[finite].min())
                hi = max(x[finite].max(), y[finite].max())
                ax.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="equal")
                better = int(np.sum(y[finite] < x[finite]))
                ax.set_title(f"MRC lower in {better}/{int(finite.sum())}", fontsize=9)
            unit = UNITS.get(metric, "")
            ax.set_xlabel(f"PID {metric} [{unit}]")
            ax.set_ylabel(f"MRC {metric} [{unit}]")
            ax.grid(alpha=0.3)
        fig.suptitle("MRC against PID, paired episodes (same seed and axis values)")
        path = pdir / "mrc_vs_pid.png"
        plots.save(fig, path)
        written.append(path)
    return written
