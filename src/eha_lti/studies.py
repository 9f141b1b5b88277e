"""Parameter studies: stability maps over one or two parameters, and Monte Carlo tolerances.

:func:`grid_study` evaluates the actuator on a grid of one or two parameters (any field of
:class:`~eha_lti.parameters.EHAParameters`, the reading variants ``ginner``, ``inner_sign``,
``compliance`` included): at every point the closed-loop verdict and largest real pole
(:func:`eha_lti.loops.verdict` of :func:`eha_lti.loops.closed_loop_poles`), the margins of
each loop cut (:func:`eha_lti.loops.margins`), the predicted backlash limit cycles
(:func:`eha_lti.limit_cycles.limit_cycles`) and, on request, an oscillation measured in the
nonlinear simulation (:func:`eha_lti.simulate.simulate`,
:func:`eha_lti.simulate.measure_oscillation`).  :func:`map_plot` draws the stability
region of a two-parameter study.  :func:`monte_carlo` draws parameter sets within
tolerances and estimates the probability of instability and of a limit cycle, with Wilson
confidence intervals (:func:`wilson_interval`).

Parallel execution
------------------
Every study takes ``executor=``: any :class:`concurrent.futures.Executor` (or any object
with its ``submit`` method), ``"serial"`` (in-process), an ``int`` (a local process pool of
that size; ``1`` is in-process), or ``None`` (default: a local
:class:`~concurrent.futures.ProcessPoolExecutor` with ``os.cpu_count()`` workers, started
with the ``"spawn"`` method and shut down at the end; in-process when there is one point
or one CPU).  The points are sent in chunks of many points per task (``chunk_size``,
default up to 50), so that the per-task overhead is small beside what a point costs (on the
project's 2-core machine about 23 ms for the MIL loop's verdict and four cuts' margins,
35-43 ms with the limit cycles: ``python benchmarks/run.py``, case 7); every chunk returns
its rows with their indices and the result is reassembled by index, so it does not depend
on the executor or on the order in which tasks finish (a 100 × 100 study gives
bit-identical rows serially and on 2 workers).  Starting the default pool costs about 2 s
(each spawned worker imports python-control, scipy and numba): with 23 ms a point serially
and 12 ms on 2 workers, the pool pays off above about 200 linear points
(``python benchmarks/run.py --cases 7 --grid 10``: 3.2 s on 2 workers against 2.4 s
serially for 100 points).  A point whose computation raises is recorded with its error
message (column ``error``); a task that fails as a whole (a crashed worker) records its
error on each of its points: nothing is dropped.

Scale-out beyond one machine uses Dask ``distributed`` through its
``concurrent.futures`` interface::

    from dask.distributed import Client, LocalCluster   # or Client("scheduler:8786")
    with LocalCluster(n_workers=4, threads_per_worker=1) as cluster, \\
            Client(cluster) as client:
        study = grid_study(params, "mil", vary, executor=client.get_executor())

The workers must be able to import ``eha_lti``.  The default pool starts its workers with
the ``"spawn"`` method (``fork`` is unsafe in a process with threads, and is no longer
Python's default), so a script that runs a study must guard it with
``if __name__ == "__main__":``.  With ``progress=None`` a tqdm progress bar
is shown only when standard error is a terminal; ``True``/``False`` force it on/off.

Validation
----------
Every argument is checked before any work starts: an unknown parameter (answered with the
closest field names), an empty, non-finite or decreasing range, more than two varied
parameters, a value a field does not accept (each value is tried by constructing
:class:`~eha_lti.parameters.EHAParameters`), and, for Monte Carlo, every drawn sample is
constructed before any is submitted, the first invalid one being reported with its field
and value.  Errors are ``ValueError`` naming the argument and the allowed range.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME DSCC 2009, DSCC2009-2586.
.. [2] E. B. Wilson, "Probable inference, the law of succession, and statistical
   inference", J. American Statistical Association 22(158), 209-212, 1927.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import dataclasses
import difflib
import io
import math
import multiprocessing
import os
import statistics
import sys
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from . import limit_cycles as _limit_cycles
from . import loops
from .io import write_atomic
from .parameters import EHAParameters

__all__ = [
    "DEFAULT_TOLERANCES",
    "DISTRIBUTIONS",
    "GridStudy",
    "MonteCarloResult",
    "Proportion",
    "grid_study",
    "map_plot",
    "monte_carlo",
    "wilson_interval",
]

#: Default Monte Carlo tolerances: relative half-width (uniform) or 1-sigma (normal) [-].
DEFAULT_TOLERANCES: Mapping[str, float] = {"beta_e": 0.10, "L": 0.10, "xi": 0.10, "B": 0.10}
DISTRIBUTIONS = ("uniform", "normal")

_FIELDS = {f.name: f for f in dataclasses.fields(EHAParameters)}
_MAX_CHUNK = 50
_SIM_DEFAULTS: dict[str, Any] = {"demand": "step:1e-4", "duration": 1.0, "dt": 1e-5,
                                 "output_dt": 1e-4, "nonlinearities": None, "window": None}
# Controller fields that only the named configurations use (a questionable study otherwise).
_USED_BY = {"KposConv": ("conventional",), "KposMIL": ("mil",), "Kinner": ("mil",),
            "Pinner": ("mil",), "KB": ("mil",), "ginner": ("mil",), "inner_sign": ("mil",)}


# --------------------------------------------------------------------------- validation
def _field(name: Any, what: str) -> dataclasses.Field:
    """The EHAParameters field ``name``, or ValueError with the closest names."""
    if not isinstance(name, str) or name not in _FIELDS:
        close = difflib.get_close_matches(str(name), list(_FIELDS), n=3, cutoff=0.5)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise ValueError(f"{what}: unknown parameter {name!r}{hint}")
    return _FIELDS[name]


def _is_choice(name: str) -> bool:
    return _FIELDS[name].metadata["kind"] == "choice"


def _unit(name: str) -> str:
    return _FIELDS[name].metadata["unit"]


def _numeric_axis(name: str, values: Any, base: EHAParameters) -> tuple[float, ...]:
    what = f"vary[{name!r}] [{_unit(name)}]"
    if isinstance(values, (str, bytes)):
        values = [values]
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{what} must be a 1-D sequence of numbers; got {values!r}") from err
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise ValueError(f"{what} must be a 1-D sequence of numbers; got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{what} must hold at least 1 value; got an empty range")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{what} must hold finite numbers; got {float(arr[bad[0]])!r} at position "
                         f"{int(bad[0])}")
    step = np.diff(arr)
    if np.any(step <= 0):
        if np.all(step < 0):
            raise ValueError(f"{what} must be strictly increasing; got a reversed range from "
                             f"{arr[0]:g} down to {arr[-1]:g} (give it as {arr[-1]:g} ... "
                             f"{arr[0]:g})")
        k = int(np.flatnonzero(step <= 0)[0])
        raise ValueError(f"{what} must be strictly increasing; got {arr[k + 1]:g} after "
                         f"{arr[k]:g} at position {k + 1}")
    axis = tuple(float(v) for v in arr)
    for v in axis:
        try:
            dataclasses.replace(base, **cast(dict[str, Any], {name: v}))
        except ValueError as err:
            raise ValueError(f"vary[{name!r}]: {err}") from err
    return axis


def _choice_axis(name: str, values: Any, base: EHAParameters) -> tuple[Any, ...]:
    allowed = _FIELDS[name].metadata["allowed"]
    what = f"vary[{name!r}]"
    if isinstance(values, (str, bytes, int)) or not isinstance(values, Iterable):
        values = [values]
    axis = []
    for v in values:
        try:
            p = EHAParameters.from_mapping({name: v}, base=base)
        except ValueError as err:
            raise ValueError(f"{what}: {err}") from err
        value = getattr(p, name)
        if value in axis:
            raise ValueError(f"{what} must not repeat a value; got {value!r} twice "
                             f"(allowed: {', '.join(map(repr, allowed))})")
        axis.append(value)
    if not axis:
        raise ValueError(f"{what} must hold at least 1 of {', '.join(map(repr, allowed))}; "
                         "got none")
    return tuple(axis)


def _check_params(params: Any) -> EHAParameters:
    if not isinstance(params, EHAParameters):
        raise ValueError(f"params must be an EHAParameters; got {type(params).__name__}")
    return params


def _check_config(config: Any) -> str:
    if config not in loops.CONFIGS:
        raise ValueError(f"config must be one of {', '.join(loops.CONFIGS)}; got {config!r}")
    return config


def _check_vary(vary: Any, base: EHAParameters, config: str
                ) -> tuple[tuple[str, ...], tuple[tuple[Any, ...], ...]]:
    if not isinstance(vary, Mapping) or not vary:
        raise ValueError("vary must be a mapping of 1 or 2 parameter names to their values; "
                         f"got {vary!r}")
    if len(vary) > 2:
        raise ValueError(f"vary must name 1 or 2 parameters; got {len(vary)}: "
                         f"{', '.join(map(str, vary))}")
    names, axes = [], []
    for name, values in vary.items():
        _field(name, "vary")
        axes.append(_choice_axis(name, values, base) if _is_choice(name)
                    else _numeric_axis(name, values, base))
        names.append(name)
        if name in _USED_BY and config not in _USED_BY[name]:
            warnings.warn(f"vary: {name} is not used by the {config} loop (only by "
                          f"{', '.join(_USED_BY[name])}): the study will be flat along it",
                          UserWarning, stacklevel=3)
    return tuple(names), tuple(axes)


def _check_cuts(cuts: Any, config: str) -> tuple[str, ...]:
    allowed = loops.cuts_for(config)
    if cuts is None:
        return allowed
    if isinstance(cuts, str):
        cuts = (cuts,)
    cuts = tuple(cuts)
    for c in cuts:
        if c not in allowed:
            raise ValueError(f"cuts must be among {', '.join(allowed)} for config {config!r}; "
                             f"got {c!r}")
    if len(set(cuts)) != len(cuts):
        raise ValueError(f"cuts must not repeat a cut; got {', '.join(cuts)}")
    return cuts


def _check_count(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}; got {value!r}")
    return int(value)


def _check_simulate(simulate: Any, config: str) -> dict[str, Any] | None:
    if simulate is False or simulate is None:
        return None
    if simulate is True:
        options: dict[str, Any] = {}
    elif isinstance(simulate, Mapping):
        options = dict(simulate)
    else:
        raise ValueError(f"simulate must be True, False or a mapping of options "
                         f"({', '.join(_SIM_DEFAULTS)}); got {simulate!r}")
    for key in options:
        if key not in _SIM_DEFAULTS:
            close = difflib.get_close_matches(str(key), list(_SIM_DEFAULTS), n=2, cutoff=0.5)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ValueError(f"simulate: unknown option {key!r} (allowed: "
                             f"{', '.join(_SIM_DEFAULTS)}){hint}")
    if config not in ("conventional", "mil"):
        raise ValueError(f"simulate=True needs config conventional or mil; got {config!r}")
    opts = {**_SIM_DEFAULTS, **options}
    from . import simulate as _sim

    def number(name: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer,
                                                             np.floating)) or not (
                math.isfinite(value) and value > 0):
            raise ValueError(f"simulate: {name} must be a finite number > 0; got {value!r}")
        return float(value)

    duration = number("duration [s]", opts["duration"])
    dt = number("dt [s]", opts["dt"])
    if dt > duration:
        raise ValueError(f"simulate: dt [s] must satisfy 0 < dt <= duration = {duration:g}; "
                         f"got {dt!r}")
    if opts["output_dt"] is not None:
        output_dt = number("output_dt [s]", opts["output_dt"])
        if not dt * (1 - 1e-9) <= output_dt <= duration * (1 + 1e-9):
            raise ValueError(f"simulate: output_dt [s] must satisfy dt = {dt:g} <= output_dt "
                             f"<= duration = {duration:g}; got {output_dt!r}")
    try:
        _sim._as_demand(opts["demand"])
    except ValueError as err:
        raise ValueError(f"simulate: {err}") from err
    if opts["nonlinearities"] is not None and not isinstance(opts["nonlinearities"],
                                                             _sim.Nonlinearities):
        raise ValueError("simulate: nonlinearities must be None or a Nonlinearities; got "
                         f"{opts['nonlinearities']!r}")
    if opts["window"] is None:
        opts["window"] = (0.5 * duration, duration)
    else:
        try:
            t0, t1 = (float(t) for t in opts["window"])
        except (TypeError, ValueError) as err:
            raise ValueError(f"simulate: window must be a pair (t_start, t_end) [s]; got "
                             f"{opts['window']!r}") from err
        if not 0 <= t0 < t1 <= duration:
            raise ValueError(f"simulate: window [s] must satisfy 0 <= t_start < t_end <= "
                             f"duration = {duration:g}; got {opts['window']!r}")
        opts["window"] = (t0, t1)
    return opts


# --------------------------------------------------------------------------- executors
def _check_spawnable() -> None:
    """Refuse, before any work, a process pool that the ``spawn`` method cannot start.

    A spawned worker re-imports the parent's ``__main__`` from its file.  A program read from
    standard input (``python - <<EOF``) has ``__main__.__file__ == "<stdin>"``, which names no
    file, and every worker would die at start-up.  (Jupyter, ``python -c`` and the
    interactive prompt have no ``__file__`` and work.)
    """
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if path is not None and not os.path.exists(path):
        raise ValueError(
            f"executor: the default process pool cannot start here: its 'spawn' workers "
            f"re-import the main program from {path!r}, which is not a file (a program read "
            f"from standard input?); pass executor='serial', or run the study from a script "
            f"file or a notebook")


def _resolve_executor(executor: Any, n_items: int) -> tuple[Any, bool, int]:
    """``(executor or None for in-process, whether we own it, workers assumed)``."""
    cpus = os.cpu_count() or 1
    if executor is None or (isinstance(executor, (int, np.integer))
                            and not isinstance(executor, bool)):
        workers = cpus if executor is None else int(executor)
        if workers < 1:
            raise ValueError(f"executor as a worker count must be >= 1; got {executor!r}")
        if workers == 1 or n_items <= 1:
            return None, False, 1
        _check_spawnable()
        return "pool", True, workers
    if isinstance(executor, str):
        if executor == "serial":
            return None, False, 1
        raise ValueError(f"executor must be a concurrent.futures.Executor, 'serial', a worker "
                         f"count or None; got {executor!r}")
    if isinstance(executor, cf.Executor) or callable(getattr(executor, "submit", None)):
        return executor, False, int(getattr(executor, "_max_workers", 0) or cpus)
    raise ValueError(f"executor must be a concurrent.futures.Executor, 'serial', a worker count "
                     f"or None; got {type(executor).__name__}")


def _check_chunk_size(chunk_size: Any) -> int | None:
    if chunk_size is None:
        return None
    return _check_count("chunk_size", chunk_size, 1)


def _progress_bar(progress: Any, total: int, desc: str) -> Any:
    if progress is None:
        progress = bool(getattr(sys.stderr, "isatty", lambda: False)())
    if not isinstance(progress, bool):
        raise ValueError(f"progress must be True, False or None (auto); got {progress!r}")
    if not progress:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc=desc, unit="pt", file=sys.stderr, dynamic_ncols=True)


def _run(task: _PointTask, items: list[tuple[int, tuple]], executor: Any, progress: Any,
         chunk_size: int | None, desc: str) -> list[dict[str, Any]]:
    """Evaluate every item (index, values) and return the rows sorted by index."""
    pool, owned, workers = _resolve_executor(executor, len(items))
    bar = _progress_bar(progress, len(items), desc)
    size = chunk_size or max(1, min(_MAX_CHUNK, math.ceil(len(items) / (8 * workers))))
    chunks = [items[k:k + size] for k in range(0, len(items), size)]
    rows: dict[int, dict[str, Any]] = {}
    try:
        if pool is None:
            for chunk in chunks:
                rows.update(_evaluate_chunk(task, chunk))
                if bar is not None:
                    bar.update(len(chunk))
        else:
            if owned:
                pool = cf.ProcessPoolExecutor(max_workers=min(workers, len(chunks)),
                                              mp_context=multiprocessing.get_context("spawn"))
            futures: dict[Any, list[tuple[int, tuple]]] = {}
            try:
                for chunk in chunks:
                    futures[pool.submit(_evaluate_chunk, task, chunk)] = chunk
                for fut in cf.as_completed(futures):
                    chunk = futures[fut]
                    try:
                        rows.update(fut.result())
                    except Exception as err:  # the task failed as a whole: record each point
                        if isinstance(err, BrokenProcessPool):
                            err = BrokenProcessPool(
                                f"{err} (a worker process died: out of memory, killed, or a "
                                "script that starts a study without `if __name__ == "
                                "'__main__':`, which the 'spawn' start method needs)")
                        rows.update({i: _failed_row(task, i, values, err)
                                     for i, values in chunk})
                    if bar is not None:
                        bar.update(len(chunk))
            except BaseException:  # interrupted: drop the work not started
                for fut in futures:
                    fut.cancel()
                raise
            finally:
                if owned:
                    pool.shutdown(wait=True, cancel_futures=True)
    finally:
        if bar is not None:
            bar.close()
    return [rows[i] for i, _ in items]


# --------------------------------------------------------------------------- one point
@dataclass(frozen=True)
class _PointTask:
    """What to compute at each point (sent to the workers with every chunk)."""

    base: EHAParameters
    config: str
    names: tuple[str, ...]
    cuts: tuple[str, ...]
    limit_cycles: bool
    complex_df: bool
    n_amplitudes: int
    n_omega: int
    simulate: dict[str, Any] | None

    def columns(self) -> tuple[str, ...]:
        cols = ["index", *self.names, "verdict", "max_real_pole", "max_real_pole_excl_origin"]
        for cut in self.cuts:
            cols += [f"gm_{cut}", f"gm_db_{cut}", f"pm_deg_{cut}", f"sm_{cut}"]
        if self.limit_cycles:
            cols += ["lc_count", "lc_count_stable", "lc_amplitude", "lc_amplitude_over_b",
                     "lc_omega", "lc_stable"]
        if self.simulate is not None:
            cols += ["sim_diverged", "sim_oscillating", "sim_sustained", "sim_amplitude",
                     "sim_amplitude_over_b", "sim_omega"]
        return (*cols, "error")


# Blank value of each column before it is computed (floats NaN, the others None).
_NON_FLOAT = {"index", "verdict", "lc_count", "lc_count_stable", "lc_stable", "sim_diverged",
              "sim_oscillating", "sim_sustained", "error"}


def _blank_row(task: _PointTask, index: int, values: tuple) -> dict[str, Any]:
    row: dict[str, Any] = {c: (None if c in _NON_FLOAT else math.nan) for c in task.columns()}
    row["index"] = index
    row.update(zip(task.names, values, strict=True))
    return row


def _failed_row(task: _PointTask, index: int, values: tuple, err: BaseException
                ) -> dict[str, Any]:
    row = _blank_row(task, index, values)
    row["error"] = f"{type(err).__name__}: {err}"
    return row


def _linear_columns(params: EHAParameters, config: str, cuts: tuple[str, ...]
                    ) -> dict[str, Any]:
    poles = loops.closed_loop_poles(params, config)
    v = loops.verdict(poles)
    # Poles at the origin within the verdict's tolerance (the MIL loop's structural one).
    tol = 1e-9 * max(1.0, float(np.max(np.abs(poles)))) if poles.size else 0.0
    moving = poles[np.abs(poles) > tol]
    out: dict[str, Any] = {
        "verdict": v.verdict, "max_real_pole": v.max_real_pole,
        "max_real_pole_excl_origin": float(moving.real.max()) if moving.size else -math.inf,
    }
    for cut in cuts:
        m = loops.margins(params, config, cut)
        out.update({f"gm_{cut}": m.gm, f"gm_db_{cut}": m.gm_db, f"pm_deg_{cut}": m.pm_deg,
                    f"sm_{cut}": m.sm})
    return out


def _limit_cycle_columns(params: EHAParameters, task: _PointTask) -> dict[str, Any]:
    if params.b == 0:  # no backlash: no backlash limit cycle
        return {"lc_count": 0, "lc_count_stable": 0}
    cycles = _limit_cycles.limit_cycles(params, task.config, complex_df=task.complex_df,
                                        n_amplitudes=task.n_amplitudes, n_omega=task.n_omega)
    out: dict[str, Any] = {"lc_count": len(cycles),
                           "lc_count_stable": sum(1 for c in cycles if c.stable)}
    if cycles:
        c = max(cycles, key=lambda c: c.amplitude_over_b)
        out.update({"lc_amplitude": c.amplitude, "lc_amplitude_over_b": c.amplitude_over_b,
                    "lc_omega": c.omega, "lc_stable": bool(c.stable)})
    return out


def _simulation_columns(params: EHAParameters, task: _PointTask) -> dict[str, Any]:
    from . import simulate as _sim

    o = task.simulate
    assert o is not None
    try:
        result = _sim.simulate(params, task.config, o["demand"], duration=o["duration"],
                               dt=o["dt"], nonlinearities=o["nonlinearities"],
                               output_dt=o["output_dt"])
    except _sim.SimulationDiverged:
        return {"sim_diverged": True, "sim_oscillating": False, "sim_sustained": False}
    osc = _sim.measure_oscillation(result, "theta_m", o["window"])
    return {"sim_diverged": False, "sim_oscillating": osc.oscillating,
            "sim_sustained": osc.sustained, "sim_amplitude": osc.amplitude,
            "sim_amplitude_over_b": osc.amplitude / params.b if params.b > 0 else math.nan,
            "sim_omega": osc.omega}


def _evaluate_point(task: _PointTask, index: int, values: tuple) -> dict[str, Any]:
    row = _blank_row(task, index, values)
    try:
        params = dataclasses.replace(task.base, **dict(zip(task.names, values, strict=True)))
        row.update(_linear_columns(params, task.config, task.cuts))
        if task.limit_cycles:
            row.update(_limit_cycle_columns(params, task))
        if task.simulate is not None:
            row.update(_simulation_columns(params, task))
    except Exception as err:  # recorded with the point, never dropped
        row["error"] = f"{type(err).__name__}: {err}"
    return row


def _evaluate_chunk(task: _PointTask, items: Sequence[tuple[int, tuple]]
                    ) -> dict[int, dict[str, Any]]:
    """A worker's task: many points, returned with their indices."""
    return {i: _evaluate_point(task, i, values) for i, values in items}


# --------------------------------------------------------------------------- tidy results
def _same(a: Any, b: Any) -> bool:
    """Equality with NaN equal to NaN (for rows computed in different processes)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def _rows_equal(r1: Sequence[Mapping], r2: Sequence[Mapping]) -> bool:
    return len(r1) == len(r2) and all(
        a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
        for a, b in zip(r1, r2, strict=True))


def _column(rows: Sequence[Mapping], name: str) -> np.ndarray:
    values = [r[name] for r in rows]
    numeric = all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
                  for v in values)
    if numeric:
        return np.array([math.nan if v is None else v for v in values], dtype=float)
    return np.array(values, dtype=object)


def _csv_text(columns: Sequence[str], rows: Iterable[Mapping]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for r in rows:
        writer.writerow(["" if r[c] is None else repr(r[c]) if isinstance(r[c], float)
                         else r[c] for c in columns])
    return buf.getvalue()


def _json_ready(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _json_ready(u) for k, u in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_ready(u) for u in v]
    if isinstance(v, np.ndarray):
        return _json_ready(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def _to_pandas(columns: Sequence[str], rows: Sequence[Mapping]) -> Any:
    try:
        import pandas as pd
    except ImportError as err:
        raise ImportError("to_pandas needs pandas, which is not installed (eha_lti does not "
                          "depend on it); the rows are in .rows and .to_csv writes them"
                          ) from err
    return pd.DataFrame.from_records(list(rows), columns=list(columns))


@dataclass(frozen=True, eq=False)
class GridStudy:
    """Result of :func:`grid_study`: one row per grid point, in grid order.

    Attributes
    ----------
    config : str
        Configuration studied.
    names : tuple of str
        The varied parameters (1 or 2), in the order of the grid's axes.
    axes : tuple of tuple
        The values of each varied parameter [its unit, see
        :func:`eha_lti.parameters.field_info`].
    cuts : tuple of str
        Loop cuts whose margins were computed.
    params : EHAParameters
        The parameters the varied values replace.
    columns : tuple of str
        Keys of every row, in order: ``index`` (flat C-order grid index), the varied names,
        ``verdict`` (``"stable"``, ``"marginal"``, ``"unstable"``), ``max_real_pole``
        [1/s], ``max_real_pole_excl_origin`` [1/s] (the same without poles at the origin,
        such as the MIL loop's structural one; ``-inf`` when none is left), per cut ``c``
        ``gm_c`` [-], ``gm_db_c`` [dB], ``pm_deg_c`` [deg], ``sm_c`` [-]; with limit cycles
        ``lc_count``, ``lc_count_stable``, and of the largest predicted cycle
        ``lc_amplitude`` (θm) [rad], ``lc_amplitude_over_b`` [-], ``lc_omega`` [rad/s],
        ``lc_stable``; with the simulation ``sim_diverged``, ``sim_oscillating``,
        ``sim_sustained``, ``sim_amplitude`` (θm) [rad], ``sim_amplitude_over_b`` [-],
        ``sim_omega`` [rad/s]; and ``error`` (``None``, or ``"Type: message"`` of the
        exception the point raised).  Values not computed are ``nan`` (numbers) or
        ``None``.
    rows : tuple of dict
        One dict per grid point, keyed by ``columns``.
    limit_cycles, simulate : bool
        Whether the limit cycles and the simulation were computed.
    wall_time : float
        Wall-clock time of the study [s] (not part of equality).

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.studies import grid_study
    >>> s = grid_study(EHAParameters(), "conventional", {"KposConv": [7.5e4, 3e5, 4e5]},
    ...                cuts=(), limit_cycles=False, executor="serial", progress=False)
    >>> s.shape, list(s.column("verdict"))
    ((3,), ['stable', 'stable', 'unstable'])
    """

    config: str
    names: tuple[str, ...]
    axes: tuple[tuple[Any, ...], ...]
    cuts: tuple[str, ...]
    params: EHAParameters = field(repr=False)
    columns: tuple[str, ...] = field(repr=False)
    rows: tuple[dict[str, Any], ...] = field(repr=False)
    limit_cycles: bool = True
    simulate: bool = False
    wall_time: float = math.nan

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GridStudy):
            return NotImplemented
        return ((self.config, self.names, self.axes, self.cuts, self.params, self.columns,
                 self.limit_cycles, self.simulate)
                == (other.config, other.names, other.axes, other.cuts, other.params,
                    other.columns, other.limit_cycles, other.simulate)
                and _rows_equal(self.rows, other.rows))

    __hash__ = None  # type: ignore[assignment]

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape, one entry per varied parameter."""
        return tuple(len(a) for a in self.axes)

    def column(self, name: str) -> np.ndarray:
        """The column ``name`` over all points (float, or object for words and flags)."""
        if name not in self.columns:
            raise ValueError(f"column must be one of {', '.join(self.columns)}; got {name!r}")
        return _column(self.rows, name)

    def grid(self, name: str) -> np.ndarray:
        """The column ``name`` shaped as the grid: ``grid(name)[i, j]`` is at
        ``axes[0][i], axes[1][j]``."""
        return self.column(name).reshape(self.shape)

    @property
    def errors(self) -> list[dict[str, Any]]:
        """The rows of the points that failed (their ``error`` is set)."""
        return [r for r in self.rows if r["error"] is not None]

    def verdict_counts(self) -> dict[str, int]:
        """Number of points per verdict, and ``failed`` (no verdict)."""
        counts = {"stable": 0, "marginal": 0, "unstable": 0, "failed": 0}
        for r in self.rows:
            counts[r["verdict"] if r["verdict"] is not None else "failed"] += 1
        return counts

    def to_records(self) -> list[dict[str, Any]]:
        """JSON-ready rows (non-finite numbers as ``None``)."""
        return _json_ready(list(self.rows))

    def to_pandas(self) -> Any:
        """The rows as a :class:`pandas.DataFrame` (needs pandas; not a dependency)."""
        return _to_pandas(self.columns, self.rows)

    def to_csv(self, path: Any) -> None:
        """Write the rows as CSV (header ``columns``), whole or not at all.

        Floats are written exactly (``repr``: ``nan``, ``inf``), ``None`` as an empty field.
        """
        write_atomic(path, _csv_text(self.columns, self.rows))


def grid_study(params: EHAParameters, config: str = "mil",
               vary: Mapping[str, Any] | None = None, cuts: Sequence[str] | None = None,
               limit_cycles: bool = True, simulate: bool | Mapping[str, Any] = False,
               executor: Any = None, progress: bool | None = None, *,
               complex_df: bool = True, n_amplitudes: int = 300, n_omega: int = 1500,
               chunk_size: int | None = None) -> GridStudy:
    """Closed-loop verdict, margins and limit cycles over a grid of one or two parameters.

    Parameters
    ----------
    params : EHAParameters
        Parameters the varied values replace.
    config : {"speed", "conventional", "mil"}
        Configuration (:mod:`eha_lti.loops`).
    vary : mapping
        One or two field names of :class:`EHAParameters` to their values: an increasing
        1-D array of numbers in the field's unit (e.g. ``{"KposMIL": np.linspace(1e4, 5e5,
        50)}`` [(rad/s)/m]), or, for the reading variants (``ginner``, ``inner_sign``,
        ``compliance``, ``B_time_domain``), a list of allowed values (``["printed", "pi",
        "gain"]``).  The first name is the grid's first axis.
    cuts : sequence of str, optional
        Loop cuts whose margins to compute (default: all of
        :func:`eha_lti.loops.cuts_for`; ``()`` for the verdict alone).
    limit_cycles : bool
        Predict the backlash limit cycles at each point
        (:func:`eha_lti.limit_cycles.limit_cycles` on ``n_amplitudes`` × ``n_omega`` grids;
        ``b = 0`` counts as none).
    simulate : bool or mapping
        Measure θm's oscillation in the nonlinear simulation at each point (small grids
        only: about 0.05 s a point for one simulated second, plus the first compilation).
        A mapping sets ``demand`` (default ``"step:1e-4"``), ``duration`` [s] (1.0), ``dt``
        [s] (1e-5), ``output_dt`` [s] (1e-4), ``nonlinearities`` (all on) and ``window``
        [s] (the second half of the run).  A diverged run gives ``sim_diverged=True``.
    executor : Executor, "serial", int or None
        Where to compute (module docstring): default a local process pool of
        ``os.cpu_count()`` workers.
    progress : bool or None
        tqdm progress bar on standard error; ``None``: only if it is a terminal.
    complex_df : bool
        Complex backlash describing function (default) or the paper's real Eq. (4).
    n_amplitudes, n_omega : int
        Sizes of the limit-cycle search grids (where to look; Newton sets the accuracy).
    chunk_size : int, optional
        Points per task (default ``ceil(points/(8·workers))``, at most 50).

    Returns
    -------
    GridStudy
        One row per point, in grid order; failed points carry their ``error``.

    Raises
    ------
    ValueError
        Before any work: unknown config, cut or parameter (with the closest names), more
        than two varied parameters, an empty, non-finite or not strictly increasing range,
        a value the field refuses, or a bad option.

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.studies import grid_study
    >>> s = grid_study(EHAParameters(), "conventional",
    ...                {"KposConv": np.array([5e4, 2e5, 4e5])}, cuts=["position"],
    ...                limit_cycles=False, executor="serial")
    >>> [r["verdict"] for r in s.rows]
    ['stable', 'stable', 'unstable']
    """
    start = time.perf_counter()
    base = _check_params(params)
    config = _check_config(config)
    names, axes = _check_vary(vary, base, config)
    task = _PointTask(base=base, config=config, names=names, cuts=_check_cuts(cuts, config),
                      limit_cycles=bool(limit_cycles), complex_df=bool(complex_df),
                      n_amplitudes=_check_count("n_amplitudes", n_amplitudes, 2),
                      n_omega=_check_count("n_omega", n_omega, 2),
                      simulate=_check_simulate(simulate, config))
    chunk_size = _check_chunk_size(chunk_size)
    grid = np.indices(tuple(len(a) for a in axes)).reshape(len(axes), -1).T
    items = [(k, tuple(axes[d][i] for d, i in enumerate(idx))) for k, idx in enumerate(grid)]
    desc = f"{config} study " + " × ".join(names)
    rows = _run(task, items, executor, progress, chunk_size, desc)
    return GridStudy(config=config, names=names, axes=axes, cuts=task.cuts, params=base,
                     columns=task.columns(), rows=tuple(rows), limit_cycles=task.limit_cycles,
                     simulate=task.simulate is not None,
                     wall_time=time.perf_counter() - start)


# --------------------------------------------------------------------------- map plot
_VERDICT_CODES = {"stable": 0.0, "marginal": 1.0, "unstable": 2.0}
_VERDICT_COLOURS = ("#4daf4a", "#ffbf00", "#e41a1c")
_DEFAULT_CONTOURS = "lc_amplitude_over_b"  # skipped quietly when the study has no cycles


def _plot_axis(study: GridStudy, d: int) -> tuple[np.ndarray, list[str] | None]:
    values = study.axes[d]
    if _is_choice(study.names[d]):
        return np.arange(len(values), dtype=float), [str(v) for v in values]
    return np.asarray(values, float), None


def map_plot(study: GridStudy, ax: Any = None, color: str = "verdict",
             contours: str | None = _DEFAULT_CONTOURS, levels: Any = None,
             cmap: str | None = None) -> dict[str, Any]:
    """Stability map of a grid study: the first varied parameter along x, the second along y.

    Cells are coloured by verdict (stable green, marginal amber, unstable red, failed grey)
    or by a numeric column (``color="max_real_pole"`` or ``"max_real_pole_excl_origin"``
    [1/s], on a scale centred at 0); the line ``max_real_pole_excl_origin = 0`` (where the
    poles off the origin cross into the right half-plane) is drawn in black, and the
    predicted limit-cycle amplitude ``θm/b`` as labelled contours.  A one-parameter study is
    drawn as a single strip.

    Parameters
    ----------
    study : GridStudy
    ax : matplotlib.axes.Axes, optional
        Axes to draw in; a new figure when omitted.
    color : str
        ``"verdict"`` or the name of a numeric column.
    contours : str or None
        Numeric column drawn as contour lines (default the limit-cycle amplitude θm/b;
        ``None`` for none).  Skipped where it has fewer than two distinct finite values.
    levels : int or array_like, optional
        Contour levels (matplotlib's default when omitted).
    cmap : str, optional
        Colour map for a numeric ``color`` (default ``"RdYlGn_r"``).

    Returns
    -------
    dict
        ``figure``, ``ax``, ``mesh`` (the QuadMesh), ``colorbar``, ``boundary`` (the
        QuadContourSet of the stability boundary, or None) and ``contours`` (that of
        ``contours``, or None).

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.studies import grid_study, map_plot
    >>> s = grid_study(EHAParameters(), "conventional",
    ...                {"KposConv": [7.5e4, 4e5], "b": [0.005, 0.01]}, cuts=(),
    ...                limit_cycles=False, executor="serial", progress=False)
    >>> sorted(map_plot(s))
    ['ax', 'boundary', 'colorbar', 'contours', 'figure', 'mesh']
    """
    if not isinstance(study, GridStudy):
        raise ValueError(f"study must be a GridStudy; got {type(study).__name__}")
    if color != "verdict" and color not in study.columns:
        raise ValueError(f"color must be 'verdict' or one of {', '.join(study.columns)}; got "
                         f"{color!r}")
    if contours is not None and contours not in study.columns and contours != _DEFAULT_CONTOURS:
        raise ValueError(f"contours must be None or one of {', '.join(study.columns)}; got "
                         f"{contours!r}")
    import matplotlib
    from matplotlib.colors import BoundaryNorm, ListedColormap, Normalize, TwoSlopeNorm

    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(7, 5))
    fig = ax.figure
    x, xlabels = _plot_axis(study, 0)
    two_d = len(study.names) == 2
    y, ylabels = _plot_axis(study, 1) if two_d else (np.array([0.0]), None)

    def shaped(name: str) -> np.ndarray:  # (len(y), len(x)) for pcolormesh
        values = study.column(name)
        return values.reshape(study.shape).T if two_d else values.reshape(1, -1)

    if color == "verdict":
        verdicts = shaped("verdict")
        C = np.array([[_VERDICT_CODES.get(v, math.nan) if v is not None else math.nan
                       for v in row] for row in verdicts])
        cm: Any = ListedColormap(list(_VERDICT_COLOURS))
        norm: Normalize = BoundaryNorm([-0.5, 0.5, 1.5, 2.5], cm.N)
    else:
        if study.column(color).dtype == object:
            raise ValueError(f"color must be 'verdict' or a numeric column; {color!r} is not "
                             "numeric")
        C = np.asarray(shaped(color), float)
        try:
            cm = matplotlib.colormaps[cmap or "RdYlGn_r"]
        except KeyError as err:
            raise ValueError(f"cmap must be a matplotlib colour map name; got {cmap!r}") from err
        finite = C[np.isfinite(C)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (-1.0, 1.0)
        norm = (TwoSlopeNorm(0.0, lo, hi) if lo < 0 < hi
                else Normalize(lo, hi if hi > lo else lo + 1.0))
    cm = cm.with_extremes(bad="#bdbdbd")
    mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(C), cmap=cm, norm=norm, shading="nearest")
    if color == "verdict":
        cb = fig.colorbar(mesh, ax=ax, ticks=[0, 1, 2])
        cb.ax.set_yticklabels(["stable", "marginal", "unstable"])
        cb.set_label("closed-loop verdict (grey: failed)")
    else:
        cb = fig.colorbar(mesh, ax=ax)
        cb.set_label(f"{color}" + (" [1/s]" if "real_pole" in color else ""))
    boundary = contour_set = None
    numeric_2d = two_d and xlabels is None and ylabels is None and len(x) > 1 and len(y) > 1
    if numeric_2d:
        Z = shaped("max_real_pole_excl_origin").astype(float)
        Z = np.where(np.isfinite(Z), Z, np.nan)
        if np.nanmin(Z, initial=np.inf) < 0 < np.nanmax(Z, initial=-np.inf):
            boundary = ax.contour(x, y, np.ma.masked_invalid(Z), levels=[0.0], colors="k",
                                  linewidths=1.5)
        if contours is not None and contours in study.columns:
            if study.column(contours).dtype == object:
                raise ValueError(f"contours must be None or a numeric column; {contours!r} is "
                                 "not numeric")
            W = np.asarray(shaped(contours), float)
            finite = W[np.isfinite(W)]
            if finite.size >= 2 and finite.min() < finite.max():
                contour_set = ax.contour(x, y, np.ma.masked_invalid(W), levels=levels,
                                         colors="k", linestyles="dashed", linewidths=0.8)
                if len(contour_set.levels):
                    ax.clabel(contour_set, fmt="%.3g", fontsize=8)
    ax.set_xlabel(f"{study.names[0]} [{_unit(study.names[0])}]")
    if xlabels is not None:
        ax.set_xticks(x, xlabels)
    if two_d:
        ax.set_ylabel(f"{study.names[1]} [{_unit(study.names[1])}]")
        if ylabels is not None:
            ax.set_yticks(y, ylabels)
    else:
        ax.set_yticks([])
    title = f"{study.config} loop: {color}"
    if contour_set is not None:
        title += f"; dashed: {contours}"
    ax.set_title(title, fontsize=10)
    return {"figure": fig, "ax": ax, "mesh": mesh, "colorbar": cb, "boundary": boundary,
            "contours": contour_set}


# --------------------------------------------------------------------------- Monte Carlo
@dataclass(frozen=True)
class Proportion:
    """An estimated probability with its Wilson score interval [2].

    Attributes
    ----------
    count : int
        Samples with the property.
    n : int
        Samples counted (those that did not fail).
    estimate : float
        ``count/n`` [-] (``nan`` when ``n = 0``).
    low, high : float
        Wilson score interval at ``confidence`` [-].
    confidence : float
        Confidence level of the interval [-], e.g. 0.95.

    Examples
    --------
    >>> from eha_lti.studies import wilson_interval
    >>> p = wilson_interval(3, 10)
    >>> p.estimate, round(p.low, 4), round(p.high, 4)
    (0.3, 0.1078, 0.6032)
    """

    count: int
    n: int
    estimate: float
    low: float
    high: float
    confidence: float

    def as_record(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return _json_ready(dataclasses.asdict(self))


def wilson_interval(count: int, n: int, confidence: float = 0.95) -> Proportion:
    """Wilson score interval of a binomial proportion [2].

    ``(p̂ + z²/(2n) ± z·sqrt(p̂(1-p̂)/n + z²/(4n²))) / (1 + z²/n)`` with ``p̂ = count/n``
    and ``z`` the two-sided normal quantile of ``confidence``.  Unlike the normal
    approximation it stays within [0, 1] and is not degenerate at ``count = 0`` or ``n``.

    Raises
    ------
    ValueError
        ``n < 0``, ``count`` outside ``[0, n]``, or ``confidence`` outside (0, 1).

    Examples
    --------
    >>> from eha_lti.studies import wilson_interval
    >>> round(wilson_interval(0, 8).high, 4)  # no event in 8 draws: still up to 32 %
    0.3244
    """
    n = _check_count("n", n, 0)
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not (
            0 <= count <= n):
        raise ValueError(f"count must be an integer in [0, n = {n}]; got {count!r}")
    if isinstance(confidence, bool) or not isinstance(confidence, (int, float)) or not (
            0 < confidence < 1):
        raise ValueError(f"confidence must be a number in (0, 1); got {confidence!r}")
    if n == 0:
        return Proportion(0, 0, math.nan, 0.0, 1.0, float(confidence))
    z = statistics.NormalDist().inv_cdf(0.5 + confidence / 2)
    p = count / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    low = 0.0 if count == 0 else max(0.0, centre - half)  # exact ends (no rounding residue)
    high = 1.0 if count == n else min(1.0, centre + half)
    return Proportion(int(count), n, p, low, high, float(confidence))


@dataclass(frozen=True, eq=False)
class MonteCarloResult:
    """Result of :func:`monte_carlo`.

    Attributes
    ----------
    config : str
    n : int
        Number of samples.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    distribution : {"uniform", "normal"}
    tol : dict
        Field -> relative tolerance [-] (half-width or 1-sigma), in sampling order.
    names : tuple of str
        The sampled fields, sorted (columns of ``samples``).
    nominal : dict
        Field -> nominal value [its unit].
    samples : numpy.ndarray
        Shape ``(n, len(names))``: the sampled values [each field's unit].
    verdicts : numpy.ndarray
        ``"stable"``, ``"marginal"``, ``"unstable"`` or ``"failed"`` per sample.
    max_real_pole : numpy.ndarray
        Largest real part of the closed-loop poles per sample [1/s] (``nan`` if failed).
    lc_count : numpy.ndarray
        Predicted limit cycles per sample (``nan`` if failed or not computed).
    lc_amplitude_over_b : numpy.ndarray
        θm/b of the largest predicted cycle (``nan`` when none) [-].
    lc_stable : numpy.ndarray
        Stability of the largest predicted cycle (object: True, False or None).
    errors : tuple
        Per sample ``None`` or the message of the exception its computation raised.
    p_unstable : Proportion
        Probability that the closed loop is unstable (verdict ``"unstable"``).
    p_not_stable : Proportion
        Probability that it is unstable or marginal.
    p_limit_cycle, p_stable_limit_cycle : Proportion or None
        Probability of at least one predicted limit cycle, and of at least one stable one
        (None without the limit-cycle analysis).
    rows : tuple of dict
        The per-sample rows (``index``, the sampled fields, the :class:`GridStudy` columns).
    columns : tuple of str
    wall_time : float
        [s] (not part of equality).

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.studies import monte_carlo
    >>> mc = monte_carlo(EHAParameters(), "conventional", n=8, seed=1, executor="serial")
    >>> mc.verdict_counts()
    {'stable': 8, 'marginal': 0, 'unstable': 0, 'failed': 0}
    """

    config: str
    n: int
    seed: int
    distribution: str
    tol: dict[str, float]
    names: tuple[str, ...]
    nominal: dict[str, float]
    samples: np.ndarray = field(repr=False)
    verdicts: np.ndarray = field(repr=False)
    max_real_pole: np.ndarray = field(repr=False)
    lc_count: np.ndarray = field(repr=False)
    lc_amplitude_over_b: np.ndarray = field(repr=False)
    lc_stable: np.ndarray = field(repr=False)
    errors: tuple[str | None, ...] = field(repr=False)
    p_unstable: Proportion
    p_not_stable: Proportion
    p_limit_cycle: Proportion | None
    p_stable_limit_cycle: Proportion | None
    rows: tuple[dict[str, Any], ...] = field(repr=False)
    columns: tuple[str, ...] = field(repr=False)
    wall_time: float = math.nan

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MonteCarloResult):
            return NotImplemented
        return ((self.config, self.n, self.seed, self.distribution, self.tol, self.names,
                 self.columns) == (other.config, other.n, other.seed, other.distribution,
                                   other.tol, other.names, other.columns)
                and _rows_equal(self.rows, other.rows))

    __hash__ = None  # type: ignore[assignment]

    def verdict_counts(self) -> dict[str, int]:
        """Number of samples per verdict, and ``failed``."""
        words = ("stable", "marginal", "unstable", "failed")
        return {w: int(np.count_nonzero(self.verdicts == w)) for w in words}

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: settings, verdict counts and the probabilities."""
        return _json_ready({
            "config": self.config, "n": self.n, "seed": self.seed,
            "distribution": self.distribution, "tol": self.tol, "nominal": self.nominal,
            "verdicts": self.verdict_counts(),
            "p_unstable": self.p_unstable.as_record(),
            "p_not_stable": self.p_not_stable.as_record(),
            "p_limit_cycle": None if self.p_limit_cycle is None
            else self.p_limit_cycle.as_record(),
            "p_stable_limit_cycle": None if self.p_stable_limit_cycle is None
            else self.p_stable_limit_cycle.as_record(),
            "failed": [{"index": i, "error": e} for i, e in enumerate(self.errors)
                       if e is not None],
        })

    def to_records(self) -> list[dict[str, Any]]:
        """JSON-ready per-sample rows."""
        return _json_ready(list(self.rows))

    def to_pandas(self) -> Any:
        """The per-sample rows as a :class:`pandas.DataFrame` (needs pandas)."""
        return _to_pandas(self.columns, self.rows)

    def to_csv(self, path: Any) -> None:
        """Write the per-sample rows as CSV, whole or not at all."""
        write_atomic(path, _csv_text(self.columns, self.rows))


def _check_tol(tol: Any, base: EHAParameters) -> dict[str, float]:
    if not isinstance(tol, Mapping) or not tol:
        raise ValueError("tol must be a non-empty mapping of parameter names to relative "
                         f"tolerances (e.g. {{'beta_e': 0.10}}); got {tol!r}")
    out = {}
    for name in sorted(tol):
        _field(name, "tol")
        if _is_choice(name):
            raise ValueError(f"tol: {name} is a reading variant, not a number; tolerances apply "
                             "to numeric fields only")
        value = tol[name]
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not (
                math.isfinite(value) and value >= 0):
            raise ValueError(f"tol[{name!r}] must be a finite relative tolerance >= 0 "
                             f"(0.10 for ±10 %); got {value!r}")
        if getattr(base, name) == 0 and value > 0:
            warnings.warn(f"tol: the nominal {name} is 0, so a relative tolerance leaves it 0",
                          UserWarning, stacklevel=3)
        out[name] = float(value)
    return out


def monte_carlo(params: EHAParameters, config: str = "mil", n: int = 1000, seed: int = 0,
                tol: Mapping[str, float] | None = None, distribution: str = "uniform",
                executor: Any = None, progress: bool | None = None, *,
                limit_cycles: bool = True, complex_df: bool = True, n_amplitudes: int = 300,
                n_omega: int = 1500, confidence: float = 0.95,
                chunk_size: int | None = None) -> MonteCarloResult:
    """Probability of instability and of a limit cycle under parameter tolerances.

    Each sample multiplies the nominal value of every field in ``tol`` by ``1 + t·u``, with
    ``u`` uniform on [-1, 1] (``distribution="uniform"``: ``±t``) or standard normal
    (``"normal"``: ``t`` is the relative 1-sigma), drawn from
    ``numpy.random.default_rng(seed)`` as one ``(n, k)`` array with the fields in sorted
    order, so a seed reproduces the samples whatever the executor or the order of ``tol``.
    At each sample: the closed-loop verdict (:func:`eha_lti.loops.verdict`) and the
    predicted backlash limit cycles (as in :func:`grid_study`).

    Parameters
    ----------
    params : EHAParameters
        Nominal parameters.
    config : {"speed", "conventional", "mil"}
    n : int
        Number of samples, >= 1.
    seed : int
        Seed, >= 0.
    tol : mapping, optional
        Field name -> relative tolerance [-], finite and >= 0 (default
        :data:`DEFAULT_TOLERANCES`: ±10 % on ``beta_e``, ``L``, ``xi`` and ``B``).
    distribution : {"uniform", "normal"}
    executor, progress, chunk_size
        As in :func:`grid_study`.
    limit_cycles, complex_df, n_amplitudes, n_omega
        The limit-cycle analysis, as in :func:`grid_study`.
    confidence : float
        Level of the Wilson intervals, in (0, 1).

    Returns
    -------
    MonteCarloResult
        Samples, verdicts, and ``p_unstable``, ``p_not_stable``, ``p_limit_cycle``,
        ``p_stable_limit_cycle`` as :class:`Proportion` over the samples that did not fail.

    Raises
    ------
    ValueError
        Before any work: a bad argument, or a drawn sample that is not a valid parameter
        set (e.g. a tolerance of 100 % or more driving a positive field to <= 0); the
        message names the first such sample, its field and its value.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.studies import monte_carlo
    >>> mc = monte_carlo(EHAParameters(), "conventional", n=8, seed=1, executor="serial")
    >>> mc.p_unstable.count, mc.p_unstable.n
    (0, 8)
    """
    start = time.perf_counter()
    base = _check_params(params)
    config = _check_config(config)
    n = _check_count("n", n, 1)
    seed = _check_count("seed", seed, 0)
    tol_ = _check_tol(DEFAULT_TOLERANCES if tol is None else tol, base)
    if distribution not in DISTRIBUTIONS:
        raise ValueError(f"distribution must be one of {', '.join(DISTRIBUTIONS)}; got "
                         f"{distribution!r}")
    wilson_interval(0, 1, confidence)  # validates confidence
    task = _PointTask(base=base, config=config, names=tuple(tol_), cuts=(),
                      limit_cycles=bool(limit_cycles), complex_df=bool(complex_df),
                      n_amplitudes=_check_count("n_amplitudes", n_amplitudes, 2),
                      n_omega=_check_count("n_omega", n_omega, 2), simulate=None)
    chunk_size = _check_chunk_size(chunk_size)
    rng = np.random.default_rng(seed)
    k = len(tol_)
    u = rng.uniform(-1.0, 1.0, (n, k)) if distribution == "uniform" else rng.standard_normal(
        (n, k))
    nominal = np.array([float(getattr(base, name)) for name in tol_])
    samples = nominal * (1.0 + np.array(list(tol_.values())) * u)
    items = [(i, tuple(float(v) for v in samples[i])) for i in range(n)]
    for i, values in items:  # every sample must be a valid parameter set before any work
        try:
            dataclasses.replace(base, **cast(dict[str, Any],
                                             dict(zip(task.names, values, strict=True))))
        except ValueError as err:
            raise ValueError(
                f"tol: sample {i} of {n} (seed {seed}, {distribution}) is not a valid "
                f"parameter set: {err}; reduce the tolerances "
                f"({', '.join(f'{a}={t:.0%}' for a, t in tol_.items())})") from err
    rows = _run(task, items, executor, progress, chunk_size,
                f"{config} Monte Carlo ({distribution})")
    verdicts = np.array([r["verdict"] if r["verdict"] is not None else "failed" for r in rows],
                        dtype=object)
    ok = np.array([r["verdict"] is not None for r in rows])
    n_ok = int(np.count_nonzero(ok))
    p_unstable = wilson_interval(int(np.count_nonzero(verdicts == "unstable")), n_ok,
                                 confidence)
    p_not_stable = wilson_interval(
        int(np.count_nonzero((verdicts == "unstable") | (verdicts == "marginal"))), n_ok,
        confidence)
    if task.limit_cycles:
        lc_ok = [r for r in rows if r["lc_count"] is not None]
        p_lc: Proportion | None = wilson_interval(sum(1 for r in lc_ok if r["lc_count"] > 0),
                                                  len(lc_ok), confidence)
        p_slc: Proportion | None = wilson_interval(
            sum(1 for r in lc_ok if r["lc_count_stable"] > 0), len(lc_ok), confidence)
        lc_count = _column(rows, "lc_count")
        lc_amp = _column(rows, "lc_amplitude_over_b")
        lc_stable = _column(rows, "lc_stable")
    else:
        p_lc = p_slc = None
        lc_count = lc_amp = np.full(n, math.nan)
        lc_stable = np.full(n, None, dtype=object)
    return MonteCarloResult(
        config=config, n=n, seed=seed, distribution=distribution, tol=tol_,
        names=task.names, nominal={a: float(getattr(base, a)) for a in tol_},
        samples=samples, verdicts=verdicts, max_real_pole=_column(rows, "max_real_pole"),
        lc_count=lc_count, lc_amplitude_over_b=lc_amp, lc_stable=lc_stable,
        errors=tuple(r["error"] for r in rows), p_unstable=p_unstable,
        p_not_stable=p_not_stable, p_limit_cycle=p_lc, p_stable_limit_cycle=p_slc,
        rows=tuple(rows), columns=task.columns(), wall_time=time.perf_counter() - start)
