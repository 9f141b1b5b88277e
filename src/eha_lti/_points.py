"""What a study computes at one parameter point, and the rows it returns.

Private to the package (:mod:`eha_lti.studies`, :mod:`eha_lti.montecarlo`): the task sent to
the workers with every chunk, the columns of a row, the evaluation of one point (verdict,
margins per cut, predicted limit cycles, an optional simulation), and the tidy helpers of
the rows (exact equality, columns, CSV).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import limit_cycles as _limit_cycles
from . import loops, stability
from ._validation import UserInputError, check_memory, check_number, did_you_mean
from .configs import SIMULATED_CONFIGS
from .demand import as_demand
from .model import Nonlinearities
from .parameters import EHAParameters

__all__ = ["NON_FLOAT", "POINT_BYTES", "POINT_SECONDS", "SIM_DEFAULTS", "GridItems", "PointTask",
           "Rows", "blank_row", "check_simulate_options", "column_array", "csv_text",
           "evaluate_chunk", "evaluate_point", "failed_row", "check_points", "point_seconds",
           "rows_equal", "to_pandas", "write_csv"]

#: Estimated wall time of the parts of a point [s], for the time estimates and the default
#: executor's break-even: measured on the project's 2-core machine under load (load average
#: 4-6: verdict 0.1-0.2 ms; margins of one cut 1.3-1.7 ms; limit cycles on the default
#: grids 2-10 ms; the simulation adds its steps, :data:`eha_lti.simulate.STEP_SECONDS` each).
POINT_SECONDS = {"verdict": 1e-3, "cut": 3e-3, "limit_cycles": 2e-2, "simulation": 5e-3}
#: Memory of one point's row in the parent [bytes]: its columns (:class:`Rows`, 8 bytes a
#: value, about 40 values) and a margin for the words and the outputs.
POINT_BYTES = 1024

#: Options of a point's simulation and their defaults.
SIM_DEFAULTS: dict[str, Any] = {"demand": "step:1e-4", "duration": 1.0, "dt": 1e-5,
                                "output_dt": 1e-4, "nonlinearities": None, "window": None}


def check_simulate_options(simulate: Any, config: str) -> dict[str, Any] | None:
    """The simulation options of a study (None: no simulation), checked and completed."""
    if simulate is False or simulate is None:
        return None
    if simulate is True:
        options: dict[str, Any] = {}
    elif isinstance(simulate, Mapping):
        options = dict(simulate)
    else:
        raise UserInputError(f"simulate must be True, False or a mapping of options "
                         f"({', '.join(SIM_DEFAULTS)}); got {simulate!r}")
    for key in options:
        if key not in SIM_DEFAULTS:
            hint = did_you_mean(key, SIM_DEFAULTS, n=2)
            raise UserInputError(f"simulate: unknown option {key!r} (allowed: "
                             f"{', '.join(SIM_DEFAULTS)}){hint}")
    if config not in SIMULATED_CONFIGS:
        raise UserInputError(f"simulate=True needs config conventional or mil; got {config!r}")
    opts = {**SIM_DEFAULTS, **options}
    def number(name: str, value: Any) -> float:
        try:
            return check_number(name, value, low=0.0, low_open=True)
        except UserInputError as err:
            raise UserInputError(f"simulate: {err}") from None

    duration = number("duration [s]", opts["duration"])
    dt = number("dt [s]", opts["dt"])
    if dt > duration:
        raise UserInputError(f"simulate: dt [s] must satisfy 0 < dt <= duration = {duration:g}; "
                         f"got {dt!r}")
    if opts["output_dt"] is not None:
        output_dt = number("output_dt [s]", opts["output_dt"])
        if not dt * (1 - 1e-9) <= output_dt <= duration * (1 + 1e-9):
            raise UserInputError(f"simulate: output_dt [s] must satisfy dt = {dt:g} <= output_dt "
                             f"<= duration = {duration:g}; got {output_dt!r}")
    try:
        as_demand(opts["demand"])
    except UserInputError as err:
        raise UserInputError(f"simulate: {err}") from err
    if opts["nonlinearities"] is not None and not isinstance(opts["nonlinearities"],
                                                             Nonlinearities):
        raise UserInputError("simulate: nonlinearities must be None or a Nonlinearities; got "
                         f"{opts['nonlinearities']!r}")
    if opts["window"] is None:
        opts["window"] = (0.5 * duration, duration)
    else:
        try:
            t0, t1 = (float(t) for t in opts["window"])
        except (TypeError, ValueError) as err:
            raise UserInputError(f"simulate: window must be a pair (t_start, t_end) [s]; got "
                             f"{opts['window']!r}") from err
        if not 0 <= t0 < t1 <= duration:
            raise UserInputError(f"simulate: window [s] must satisfy 0 <= t_start < t_end <= "
                             f"duration = {duration:g}; got {opts['window']!r}")
        opts["window"] = (t0, t1)
    return opts



@dataclass(frozen=True)
class PointTask:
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
                     "sim_amplitude_over_b", "sim_omega", "sim_diverged_time",
                     "sim_diverged_state", "sim_diverged_value", "sim_diverged_bound"]
        return (*cols, "error")


class GridItems(Sequence[tuple[int, tuple]]):
    """The points ``(index, values)`` of a grid, in C order, made when asked for (a slice
    at a time: a task's chunk), not held.

    Examples
    --------
    >>> from eha_lti._points import GridItems
    >>> items = GridItems(((1.0, 2.0), ("a", "b", "c")))
    >>> len(items), items[4], items[1:3]
    (6, (4, (2.0, 'b')), [(1, (1.0, 'b')), (2, (1.0, 'c'))])
    """

    def __init__(self, axes: Sequence[Sequence[Any]]) -> None:
        self.axes = tuple(tuple(a) for a in axes)
        self.shape = tuple(len(a) for a in self.axes)
        self._n = math.prod(self.shape)

    def __len__(self) -> int:
        return self._n

    def _item(self, k: int) -> tuple[int, tuple]:
        idx = np.unravel_index(k, self.shape)
        return k, tuple(a[int(i)] for a, i in zip(self.axes, idx, strict=True))

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, slice):
            return [self._item(k) for k in range(*key.indices(self._n))]
        k = int(key) + (self._n if key < 0 else 0)
        if not 0 <= k < self._n:
            raise IndexError(key)
        return self._item(k)


class Rows(Sequence[dict[str, Any]]):
    """A study's rows, held as columns: 8 bytes a value (a float, an int64 index, or a
    reference to a shared word, flag or ``None``), against about 2.3 kB for a row as a dict.

    ``rows[i]`` (and iteration) builds the row's dict, keyed by ``columns``; the values are
    those the points computed (Python floats, words, flags, ``None``).  Filled through
    :meth:`put` while the study runs.

    Examples
    --------
    >>> from eha_lti._points import Rows
    >>> rows = Rows(("index", "x", "verdict"), 2, objects=("verdict",))
    >>> rows.put(0, {"index": 0, "x": 1.5, "verdict": "stable"})
    >>> rows.put(1, {"index": 1, "x": 2.5, "verdict": None})
    >>> rows[1], len(rows), rows.column("x").tolist()
    ({'index': 1, 'x': 2.5, 'verdict': None}, 2, [1.5, 2.5])
    """

    def __init__(self, columns: Sequence[str], n: int, objects: Iterable[str] | None = None
                 ) -> None:
        self.columns = tuple(columns)
        kept = set(NON_FLOAT if objects is None else objects)
        self._n = int(n)
        self._data: dict[str, np.ndarray] = {}
        for c in self.columns:
            if c == "index":
                self._data[c] = np.zeros(self._n, np.int64)
            elif c in kept:
                self._data[c] = np.full(self._n, None, dtype=object)
            else:
                self._data[c] = np.full(self._n, math.nan)
        self._words: dict[str, str] = {}  # one object per distinct word, not one per row

    def put(self, i: int, row: Mapping[str, Any]) -> None:
        """Store the row of position ``i``."""
        for c, column in self._data.items():
            v = row[c]
            if type(v) is str:
                v = self._words.setdefault(v, v)
            column[i] = v

    def __len__(self) -> int:
        return self._n

    def _column_values(self, c: str, start: int, stop: int) -> list[Any]:
        data = self._data[c][start:stop]
        values = data.tolist()
        if data.dtype == float and np.isnan(data).any():  # one NaN object, as computed rows
            values = [math.nan if v != v else v for v in values]  # hold (rows compare equal)
        return values

    def _rows(self, start: int, stop: int) -> list[dict[str, Any]]:
        values = [self._column_values(c, start, stop) for c in self.columns]
        return [dict(zip(self.columns, r, strict=True)) for r in zip(*values, strict=True)]

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, slice):
            start, stop, step = key.indices(self._n)
            return self._rows(start, stop)[::step] if step != 1 else self._rows(start, stop)
        k = int(key) + (self._n if key < 0 else 0)
        if not 0 <= k < self._n:
            raise IndexError(key)
        return self._rows(k, k + 1)[0]

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for start in range(0, self._n, 4096):
            yield from self._rows(start, min(start + 4096, self._n))

    def values(self, name: str) -> list[Any]:
        """One column's values as the rows hold them (floats, words, flags, ``None``)."""
        return self._column_values(name, 0, self._n)

    def column(self, name: str) -> np.ndarray:
        """One column, as :func:`column_array` gives it."""
        data = self._data[name]
        if data.dtype != object:
            return data.astype(float)
        return column_array([{name: v} for v in data.tolist()], name)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rows_from, (self.columns, self._n, self._data))


def _rows_from(columns: tuple[str, ...], n: int, data: dict[str, np.ndarray]) -> Rows:
    rows = Rows(columns, n, ())
    rows._data = data
    return rows


def check_points(n_points: int, what: str, noun: str = "points", hint: str = "use fewer points"
                 ) -> None:
    """Refuse, before any work, more points than the memory holds (:data:`POINT_BYTES`)."""
    check_memory(f"{what} of {n_points} {noun}", float(n_points) * POINT_BYTES, hint)


def point_seconds(task: PointTask) -> float:
    """Estimated wall time of one point of ``task`` [s] (:data:`POINT_SECONDS`)."""
    cost = POINT_SECONDS["verdict"] + POINT_SECONDS["cut"] * len(task.cuts)
    if task.limit_cycles:
        cost += POINT_SECONDS["limit_cycles"]
    if task.simulate is not None:
        from .simulate import run_size

        o = task.simulate
        cost += POINT_SECONDS["simulation"] + run_size(o["duration"], o["dt"],
                                                       o["output_dt"]).seconds
    return cost


# Blank value of each column before it is computed (floats NaN, the others None).
NON_FLOAT = {"index", "verdict", "lc_count", "lc_count_stable", "lc_stable", "sim_diverged",
              "sim_oscillating", "sim_sustained", "sim_diverged_state", "error"}


def blank_row(task: PointTask, index: int, values: tuple) -> dict[str, Any]:
    row: dict[str, Any] = {c: (None if c in NON_FLOAT else math.nan) for c in task.columns()}
    row["index"] = index
    row.update(zip(task.names, values, strict=True))
    return row


def failed_row(task: PointTask, index: int, values: tuple, err: BaseException
                ) -> dict[str, Any]:
    row = blank_row(task, index, values)
    row["error"] = f"{type(err).__name__}: {err}"
    return row


def _linear_columns(params: EHAParameters, config: str, cuts: tuple[str, ...]
                    ) -> dict[str, Any]:
    # the margins carry the verdict of the closed-loop poles (computed once)
    table = stability.cut_margins(params, config, cuts, compiled=True) if cuts else ()
    poles = loops.closed_loop_poles(params, config)
    if table:
        word, max_real = table[0].verdict, table[0].max_real_pole
    else:
        v = stability.verdict(poles)
        word, max_real = v.verdict, v.max_real_pole
    # Poles at the origin within the verdict's tolerance (the MIL loop's structural one).
    magnitude = np.abs(poles)
    tol = 1e-9 * max(1.0, float(magnitude.max())) if poles.size else 0.0
    moving = poles[magnitude > tol]
    out: dict[str, Any] = {
        "verdict": word, "max_real_pole": max_real,
        "max_real_pole_excl_origin": float(moving.real.max()) if moving.size else -math.inf,
    }
    for cut, m in zip(cuts, table, strict=True):
        out.update({f"gm_{cut}": m.gm, f"gm_db_{cut}": m.gm_db, f"pm_deg_{cut}": m.pm_deg,
                    f"sm_{cut}": m.sm})
    return out


def _limit_cycle_columns(params: EHAParameters, task: PointTask) -> dict[str, Any]:
    if params.b == 0:  # no backlash: no backlash limit cycle
        return {"lc_count": 0, "lc_count_stable": 0}
    cycles = _limit_cycles.limit_cycles(params, task.config, complex_df=task.complex_df,
                                        n_amplitudes=task.n_amplitudes, n_omega=task.n_omega,
                                        compiled=True)
    out: dict[str, Any] = {"lc_count": len(cycles),
                           "lc_count_stable": sum(1 for c in cycles if c.stable)}
    if cycles:
        c = max(cycles, key=lambda c: c.amplitude_over_b)
        out.update({"lc_amplitude": c.amplitude, "lc_amplitude_over_b": c.amplitude_over_b,
                    "lc_omega": c.omega, "lc_stable": bool(c.stable)})
    return out


def _simulation_columns(params: EHAParameters, task: PointTask) -> dict[str, Any]:
    from . import oscillation, simulate

    o = task.simulate
    assert o is not None
    try:
        result = simulate.simulate(params, task.config, o["demand"], duration=o["duration"],
                               dt=o["dt"], nonlinearities=o["nonlinearities"],
                               output_dt=o["output_dt"])
    except simulate.SimulationDiverged as err:
        return {"sim_diverged": True, "sim_oscillating": False, "sim_sustained": False,
                "sim_diverged_time": err.time, "sim_diverged_state": err.state,
                "sim_diverged_value": err.value, "sim_diverged_bound": err.bound}
    osc = oscillation.measure_oscillation(result, "theta_m", o["window"])
    return {"sim_diverged": False, "sim_oscillating": osc.oscillating,
            "sim_sustained": osc.sustained, "sim_amplitude": osc.amplitude,
            "sim_amplitude_over_b": osc.amplitude / params.b if params.b > 0 else math.nan,
            "sim_omega": osc.omega}


def evaluate_point(task: PointTask, index: int, values: tuple) -> dict[str, Any]:
    row = blank_row(task, index, values)
    try:
        params = task.base.replace(**dict(zip(task.names, values, strict=True)))
        row.update(_linear_columns(params, task.config, task.cuts))
        if task.limit_cycles:
            row.update(_limit_cycle_columns(params, task))
        if task.simulate is not None:
            row.update(_simulation_columns(params, task))
    except Exception as err:  # recorded with the point, never dropped
        row["error"] = f"{type(err).__name__}: {err}"
    return row


def evaluate_chunk(task: PointTask, items: Sequence[tuple[int, tuple]]
                    ) -> dict[int, dict[str, Any]]:
    """A worker's task: many points, returned with their indices."""
    return {i: evaluate_point(task, i, values) for i, values in items}



def _same(a: Any, b: Any) -> bool:
    """Equality with NaN equal to NaN (for rows computed in different processes)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def rows_equal(r1: Sequence[Mapping], r2: Sequence[Mapping]) -> bool:
    """Rows equal key by key, NaN equal to NaN."""
    return len(r1) == len(r2) and all(
        a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
        for a, b in zip(r1, r2, strict=True))


def column_array(rows: Sequence[Mapping], name: str) -> np.ndarray:
    """One column of the rows: float (None as NaN), or object for words and flags."""
    values = [r[name] for r in rows]
    numeric = all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
                  for v in values)
    if numeric:
        return np.array([math.nan if v is None else v for v in values], dtype=float)
    return np.array(values, dtype=object)


def csv_text(columns: Sequence[str], rows: Iterable[Mapping]) -> str:
    """The rows as CSV text: floats exactly (``repr``), None as an empty field."""
    buf = io.StringIO()
    write_csv(buf, columns, rows)
    return buf.getvalue()


def write_csv(stream: Any, columns: Sequence[str], rows: Iterable[Mapping]) -> None:
    """The rows as CSV to an open text ``stream``, a row at a time (:func:`csv_text`)."""
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(columns)
    for r in rows:
        writer.writerow(["" if r[c] is None else repr(r[c]) if isinstance(r[c], float)
                         else r[c] for c in columns])


def to_pandas(columns: Sequence[str], rows: Sequence[Mapping]) -> Any:
    """The rows as a pandas DataFrame (pandas is not a dependency)."""
    try:
        import pandas as pd
    except ImportError as err:
        raise ImportError("to_pandas needs pandas, which is not installed (eha_lti does not "
                          "depend on it); the rows are in .rows and .to_csv writes them"
                          ) from err
    return pd.DataFrame.from_records(list(rows), columns=list(columns))
