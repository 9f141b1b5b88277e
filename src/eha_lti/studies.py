"""Parameter studies: stability maps over one or two parameters.

One concern, one module: the grid study, its result (rows as columns, CSV, JSON, the map)
and its bounded-memory streaming; the point evaluation is :mod:`eha_lti._points`, the
executors :mod:`eha_lti._executors`, the Monte Carlo :mod:`eha_lti.montecarlo`.

:func:`grid_study` evaluates the actuator on a grid of one or two parameters (any field of
:class:`~eha_lti.parameters.EHAParameters`, the reading variants ``ginner``, ``inner_sign``,
``compliance`` included): at every point the closed-loop verdict and largest real pole
(:func:`eha_lti.stability.verdict` of :func:`eha_lti.loops.closed_loop_poles`), the margins of
each loop cut (:func:`eha_lti.stability.margins`), the predicted backlash limit cycles
(:func:`eha_lti.limit_cycles.limit_cycles`) and, on request, an oscillation measured in the
nonlinear simulation (:func:`eha_lti.simulate.simulate`,
:func:`eha_lti.oscillation.measure_oscillation`).  :meth:`GridStudy.plot`
(:func:`eha_lti.plots.map_plot`) draws the stability region of a two-parameter study.
:func:`eha_lti.montecarlo.monte_carlo` draws parameter sets within tolerances on the same
machinery.

Parallel execution
------------------
Every study takes ``executor=``: any :class:`concurrent.futures.Executor` (or any object
with its ``submit`` method), ``"serial"`` (in-process), an ``int`` (a local process pool of
that size, at most the CPUs the process may use; ``1`` is in-process), or ``None``
(default: a local :class:`~concurrent.futures.ProcessPoolExecutor` with a worker per
available CPU (``os.sched_getaffinity``), started with the ``"spawn"`` method and shut down
at the end; in-process when there is one point or one CPU, or when the study's estimated
serial time ``T`` would not pay for the pool: ``T·(1 - 1/workers) <=``
:data:`eha_lti._executors.POOL_STARTUP_SECONDS`, the measured 8 s start-up).  The pool's
workers die with their parent (``SIGTERM``, ``SIGKILL``, Ctrl-C).  The points are sent in
chunks of many points per task (``chunk_size``, default up to 50), so that the per-task
overhead is small beside what a point costs (``python benchmarks/run.py``, case 7); every
chunk returns its rows with their indices and the result is reassembled by index, so it
does not depend on the executor or on the order in which tasks finish (a 100 × 100 study gives
bit-identical rows serially and on 2 workers).  Starting the default pool costs seconds
(each spawned worker imports python-control, scipy and numba), so it pays off only above a
few hundred linear points (``python benchmarks/estimates.py`` measures the start-up and
the cost of a point).  The points run the compiled route of the margins and limit cycles
(:func:`eha_lti.stability.cut_margins` with ``compiled=True``): numba compiles its kernels
once per install (15.6-21.0 s on the project's 2-core machine, on the first points) and loads
them from its cache in 0.65-0.92 s per process after that.  A point whose computation
raises is recorded with its error message (column ``error``); a task that fails as a whole
(a crashed worker) records its error on each of its points: nothing is dropped.

Scale-out beyond one machine uses Dask ``distributed`` through its
``concurrent.futures`` interface::

    from dask.distributed import Client, LocalCluster   # or Client("scheduler:8786")
    with LocalCluster(n_workers=4, threads_per_worker=1) as cluster, \\
            Client(cluster) as client:
        study = grid_study(params, "mil", vary, executor=client.get_executor())

The workers must be able to import ``eha_lti``.  The default pool starts its workers with
the ``"spawn"`` method (``fork`` is unsafe in a process with threads), so a script that runs
a study must guard it with ``if __name__ == "__main__":``.  With ``progress=None`` a tqdm
progress bar is shown only when standard error is a terminal; ``True``/``False`` force it
on/off.

Validation
----------
Every argument is checked before any work starts: an unknown parameter (answered with the
closest field names), an empty, non-finite or decreasing range, more than two varied
parameters, a value a field does not accept (each value is tried by constructing
:class:`~eha_lti.parameters.EHAParameters`).  Errors are :class:`~eha_lti.UserInputError`
naming the argument and the allowed range.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME DSCC 2009, DSCC2009-2586.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from ._executors import check_chunk_size, check_time, run_points
from ._points import (
    NON_FLOAT,
    GridItems,
    PointTask,
    Rows,
    check_points,
    check_simulate_options,
    column_array,
    evaluate_chunk,
    failed_row,
    point_seconds,
    rows_equal,
    to_pandas,
    write_csv,
)
from ._validation import (
    UserInputError,
    check_bool,
    check_int,
    check_number,
    json_ready,
    short_repr,
)
from .configs import CONFIGS, CONTROLLER_FIELDS, check_config, cuts_for
from .io import write_atomic_with
from .loops import closed_loop_poles
from .parameters import EHAParameters, check_params, invalid_values, parameter_field

__all__ = ["BandEnd", "GridStudy", "StableBand", "grid_study", "stable_band"]


def _numeric_axis(name: str, values: Any, base: EHAParameters) -> np.ndarray:
    what = f"vary[{name!r}] [{parameter_field(name).metadata['unit']}]"
    if isinstance(values, (str, bytes)):
        values = [values]
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as err:
        raise UserInputError(f"{what} must be a 1-D sequence of numbers; got "
                             f"{short_repr(values)}") from err
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise UserInputError(f"{what} must be a 1-D sequence of numbers; got shape {arr.shape}")
    if arr.size == 0:
        raise UserInputError(f"{what} must hold at least 1 value; got an empty range")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise UserInputError(f"{what} must hold finite numbers; got {float(arr[bad[0]])!r} at "
                             "position "
                         f"{int(bad[0])}")
    step = np.diff(arr)
    if np.any(step <= 0):
        if np.all(step < 0):
            raise UserInputError(f"{what} must be strictly increasing; got a reversed range from "
                             f"{arr[0]:g} down to {arr[-1]:g} (give it as {arr[-1]:g} ... "
                             f"{arr[0]:g})")
        k = int(np.flatnonzero(step <= 0)[0])
        raise UserInputError(f"{what} must be strictly increasing; got {arr[k + 1]:g} after "
                         f"{arr[k]:g} at position {k + 1}")
    refused = invalid_values(name, arr)  # every value at once; the first one's own message
    if refused.size:
        try:
            dataclasses.replace(base, **cast(dict[str, Any], {name: float(arr[refused[0]])}))
        except UserInputError as err:
            raise UserInputError(f"vary[{name!r}]: {err}") from err
    return arr


def _choice_axis(name: str, values: Any, base: EHAParameters) -> tuple[Any, ...]:
    allowed = parameter_field(name).metadata["allowed"]
    what = f"vary[{name!r}]"
    if isinstance(values, (str, bytes, int)) or not isinstance(values, Iterable):
        values = [values]
    axis = []
    for v in values:
        try:
            p = EHAParameters.from_mapping({name: v}, base=base)
        except UserInputError as err:
            raise UserInputError(f"{what}: {err}") from err
        value = getattr(p, name)
        if value in axis:
            raise UserInputError(f"{what} must not repeat a value; got {value!r} twice "
                             f"(allowed: {', '.join(map(repr, allowed))})")
        axis.append(value)
    if not axis:
        raise UserInputError(f"{what} must hold at least 1 of {', '.join(map(repr, allowed))}; "
                         "got none")
    return tuple(axis)




def _check_vary(vary: Any, base: EHAParameters, config: str
                ) -> tuple[tuple[str, ...], tuple[tuple[Any, ...], ...]]:
    if not isinstance(vary, Mapping) or not vary:
        raise UserInputError("vary must be a mapping of 1 or 2 parameter names to their values; "
                         f"got {vary!r}")
    if len(vary) > 2:
        raise UserInputError(f"vary must name 1 or 2 parameters; got {len(vary)}: "
                         f"{', '.join(map(str, vary))}")
    names, axes = [], []
    for name, values in vary.items():
        is_choice = parameter_field(name, "vary").metadata["kind"] == "choice"
        axes.append(_choice_axis(name, values, base) if is_choice
                    else _numeric_axis(name, values, base))
        names.append(name)
        check_points(math.prod(len(a) for a in axes), "a study", "points",
                     "use fewer points (vary, --vary)")
        if name in CONTROLLER_FIELDS and config not in CONTROLLER_FIELDS[name]:
            warnings.warn(f"vary: {name} is not used by the {config} loop (only by "
                          f"{', '.join(CONTROLLER_FIELDS[name])}): the study will be flat "
                          "along it",
                          UserWarning, stacklevel=3)
    return tuple(names), tuple(tuple(float(v) for v in a) if isinstance(a, np.ndarray) else a
                               for a in axes)


def _check_cuts(cuts: Any, config: str) -> tuple[str, ...]:
    allowed = cuts_for(config, linear=False)
    if cuts is None:
        return cuts_for(config)
    if isinstance(cuts, str):
        cuts = (cuts,)
    cuts = tuple(cuts)
    for c in cuts:
        if c not in allowed:
            raise UserInputError(f"cuts must be among {', '.join(allowed)} for config "
                                 f"{config!r}; got {c!r}")
    if len(set(cuts)) != len(cuts):
        raise UserInputError(f"cuts must not repeat a cut; got {', '.join(cuts)}")
    return cuts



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
        ``sim_omega`` [rad/s], and for a diverged run ``sim_diverged_time`` [s],
        ``sim_diverged_state`` (its name), ``sim_diverged_value`` and ``sim_diverged_bound``
        (in the state's unit, :data:`eha_lti.model.STATE_UNITS`); and ``error`` (``None``,
        or ``"Type: message"`` of the exception the point raised).  Values not computed are
        ``nan`` (numbers) or ``None``.
    rows : sequence of dict
        One dict per grid point, keyed by ``columns`` (held as columns, 8 bytes a value, and
        made into a dict when read: ``rows[i]``, iteration).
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
    rows: Sequence[dict[str, Any]] = field(repr=False)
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
                and rows_equal(self.rows, other.rows))

    __hash__ = None  # type: ignore[assignment]

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape, one entry per varied parameter."""
        return tuple(len(a) for a in self.axes)

    def column(self, name: str) -> np.ndarray:
        """The column ``name`` over all points (float, or object for words and flags)."""
        if name not in self.columns:
            raise UserInputError(f"column must be one of {', '.join(self.columns)}; got "
                                 f"{name!r}")
        if isinstance(self.rows, Rows):
            return self.rows.column(name)
        return column_array(self.rows, name)

    def grid(self, name: str) -> np.ndarray:
        """The column ``name`` shaped as the grid: ``grid(name)[i, j]`` is at
        ``axes[0][i], axes[1][j]``."""
        return self.column(name).reshape(self.shape)

    @property
    def errors(self) -> list[dict[str, Any]]:
        """The rows of the points that failed (their ``error`` is set)."""
        if not isinstance(self.rows, Rows):
            return [r for r in self.rows if r["error"] is not None]
        return [self.rows[i] for i, e in enumerate(self.rows.values("error")) if e is not None]

    def verdict_counts(self) -> dict[str, int]:
        """Number of points per verdict, and ``failed`` (no verdict)."""
        counts = {"stable": 0, "marginal": 0, "unstable": 0, "failed": 0}
        verdicts = self.rows.values("verdict") if isinstance(self.rows, Rows) else [
            r["verdict"] for r in self.rows]
        for v in verdicts:
            counts[v if v is not None else "failed"] += 1
        return counts

    def to_records(self) -> list[dict[str, Any]]:
        """JSON-ready rows (non-finite numbers as ``None``)."""
        return json_ready(list(self.rows))

    def to_pandas(self) -> Any:
        """The rows as a :class:`pandas.DataFrame` (needs pandas; not a dependency)."""
        return to_pandas(self.columns, self.rows)

    def to_csv(self, path: Any) -> None:
        """Write the rows as CSV (header ``columns``), whole or not at all, a row at a time.

        Floats are written exactly (``repr``: ``nan``, ``inf``), ``None`` as an empty field.
        """
        def writer(tmp: str) -> None:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                write_csv(fh, self.columns, self.rows)

        write_atomic_with(path, writer)

    def plot(self, ax: Any = None, **options: Any) -> Any:
        """The stability map of the study (:func:`eha_lti.plots.map_plot`); a Figure.

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.studies import grid_study
        >>> s = grid_study(EHAParameters(), "conventional", {"KposConv": [7.5e4, 4e5]},
        ...                cuts=(), limit_cycles=False, executor="serial", progress=False)
        >>> type(s.plot()).__name__
        'Figure'
        """
        from .plots import map_plot

        return map_plot(self, ax=ax, **options)



def grid_study(params: EHAParameters, config: str = "mil",
               vary: Mapping[str, Any] | None = None, cuts: Sequence[str] | None = None,
               limit_cycles: bool = True, simulate: bool | Mapping[str, Any] = False,
               executor: Any = None, progress: bool | None = None, *,
               complex_df: bool = True, n_amplitudes: int = 300, n_omega: int = 1500,
               chunk_size: int | None = None, max_time: float | None = None) -> GridStudy:
    """Closed-loop verdict, margins and limit cycles over a grid of one or two parameters.

    Parameters
    ----------
    params : EHAParameters
        Parameters the varied values replace.
    config : {"speed", "conventional", "mil"}
        Configuration (:mod:`eha_lti.configs`).
    vary : mapping
        One or two field names of :class:`EHAParameters` to their values: an increasing
        1-D array of numbers in the field's unit (e.g. ``{"KposMIL": np.linspace(1e4, 5e5,
        50)}`` [(rad/s)/m]), or, for the reading variants (``ginner``, ``inner_sign``,
        ``compliance``, ``B_time_domain``), a list of allowed values (``["printed", "pi",
        "gain"]``).  The first name is the grid's first axis.
    cuts : sequence of str, optional
        Loop cuts whose margins to compute (default: all of
        :func:`eha_lti.configs.cuts_for`; ``()`` for the verdict alone).
    limit_cycles : bool
        Predict the backlash limit cycles at each point
        (:func:`eha_lti.limit_cycles.limit_cycles` on ``n_amplitudes`` × ``n_omega`` grids;
        ``b = 0`` counts as none).
    simulate : bool or mapping
        Measure θm's oscillation in the nonlinear simulation at each point (small grids
        only: a simulated second costs about as much as several linear points).
        A mapping sets ``demand`` (default ``"step:1e-4"``), ``duration`` [s] (1.0), ``dt``
        [s] (1e-5), ``output_dt`` [s] (1e-4), ``nonlinearities`` (all on) and ``window``
        [s] (the second half of the run).  A diverged run gives ``sim_diverged=True``.
    executor : Executor, "serial", int or None
        Where to compute (module docstring): default a local process pool of every
        available CPU when the study pays for its start-up, else in-process.
    progress : bool or None
        tqdm progress bar on standard error; ``None``: only if it is a terminal.
    complex_df : bool
        Complex backlash describing function (default) or the paper's real Eq. (4).
    n_amplitudes, n_omega : int
        Sizes of the limit-cycle search grids (where to look; Newton sets the accuracy).
    chunk_size : int, optional
        Points per task (default ``ceil(points/(8·workers))``, at most 50).
    max_time : float, optional
        Refuse, before any work, a study whose estimated wall time exceeds ``max_time`` [s]
        (the estimate: :data:`eha_lti._points.POINT_SECONDS` a point, divided among the
        workers, plus the pool's start-up).  Without it only the memory is checked.

    Returns
    -------
    GridStudy
        One row per point, in grid order; failed points carry their ``error``.

    Raises
    ------
    UserInputError
        Before any work: unknown config, cut or parameter (with the closest names), more
        than two varied parameters, an empty, non-finite or not strictly increasing range,
        a value the field refuses, a bad option, a grid whose rows would not fit in the
        available memory, or (with ``max_time``) a study estimated to take longer.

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
    base = check_params(params)
    config = check_config(config, CONFIGS)
    names, axes = _check_vary(vary, base, config)
    task = PointTask(base=base, config=config, names=names, cuts=_check_cuts(cuts, config),
                     limit_cycles=check_bool("limit_cycles", limit_cycles),
                     complex_df=check_bool("complex_df", complex_df),
                     n_amplitudes=check_int("n_amplitudes", n_amplitudes, 2),
                     n_omega=check_int("n_omega", n_omega, 2),
                     simulate=check_simulate_options(simulate, config))
    chunk_size = check_chunk_size(chunk_size)
    n_points = math.prod(len(a) for a in axes)
    cost = point_seconds(task)
    check_time(max_time, n_points, cost, executor, "the study", "points",
               "use fewer points, fewer cuts, no limit cycles or a shorter simulation")
    items = GridItems(axes)  # made a chunk at a time
    desc = f"{config} study " + " × ".join(names)
    choice = {n for n in names if parameter_field(n).metadata["kind"] == "choice"}
    rows = Rows(task.columns(), n_points, objects=NON_FLOAT | choice)
    run_points(evaluate_chunk, failed_row, task, items, executor, progress, chunk_size, desc,
               cost, collect=rows.put)
    return GridStudy(config=config, names=names, axes=axes, cuts=task.cuts, params=base,
                     columns=task.columns(), rows=rows, limit_cycles=task.limit_cycles,
                     simulate=task.simulate is not None,
                     wall_time=time.perf_counter() - start)


# --------------------------------------------------------------------------- stable band
def _max_real_excl_origin(params: EHAParameters, config: str) -> float:
    """Largest real part of the closed-loop poles other than a root at the origin [1/s]."""
    poles = closed_loop_poles(params, config)
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    moving = poles[np.abs(poles) > 1e-9 * scale]
    return float(moving.real.max()) if moving.size else -math.inf


@dataclass(frozen=True)
class BandEnd:
    """One end of a stable interval: where the closed-loop poles cross the imaginary axis.

    Attributes
    ----------
    value : float
        The field's value there [its unit], located to ``rtol`` by Brent's method.
    omega : float
        ``|Im p|`` of the crossing pole there [rad/s] (0 for a real pole through the origin).
    side : {"lower", "upper"}
        Which end of the interval it is.

    Examples
    --------
    >>> from eha_lti.studies import BandEnd
    >>> BandEnd(1978.6, 180.7, "lower").as_record()
    {'value': 1978.6, 'omega': 180.7, 'side': 'lower'}
    """

    value: float
    omega: float
    side: str

    def as_record(self) -> dict[str, Any]:
        """JSON-ready.

        Examples
        --------
        >>> from eha_lti.studies import BandEnd
        >>> BandEnd(2.0, 0.0, "upper").as_record()["side"]
        'upper'
        """
        return json_ready(dataclasses.asdict(self))


@dataclass(frozen=True, eq=False)
class StableBand:
    """The intervals of one field over which a closed loop is stable.

    "Stable" counts every closed-loop pole but a root at the origin, which the MIL loop with
    an integrating Ginner has for every parameter value (its best verdict is marginal).

    Attributes
    ----------
    config, field : str
        Configuration and the varied field of :class:`~eha_lti.parameters.EHAParameters`.
    unit : str
        The field's unit.
    nominal : float
        Its value in the parameters the band was computed from.
    span : tuple of float
        The range searched [unit].
    intervals : tuple of tuple of BandEnd or None
        Each stable interval as ``(lower end, upper end)``; an end is ``None`` where the
        interval runs to the end of ``span`` (no crossing found there).
    nominal_stable : bool
        Whether the nominal value lies inside a stable interval.
    values, max_real_pole : numpy.ndarray
        The scan: field values and the largest real part of the poles off the origin [1/s].
    rtol : float
        Relative accuracy of each end.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.studies import stable_band
    >>> band = stable_band(EHAParameters(), "mil", "B", span=(1000.0, 4000.0), points=40)
    >>> [(round(lo.value, 1), hi) for lo, hi in band.intervals]
    [(1978.6, None)]
    """

    config: str
    field: str
    unit: str
    nominal: float
    span: tuple[float, float]
    intervals: tuple[tuple[BandEnd | None, BandEnd | None], ...]
    nominal_stable: bool
    values: np.ndarray = dataclasses.field(repr=False)
    max_real_pole: np.ndarray = dataclasses.field(repr=False)
    rtol: float = 1e-6

    def as_record(self) -> dict[str, Any]:
        """JSON-ready (the scan left out).

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.studies import stable_band
        >>> rec = stable_band(EHAParameters(), "conventional", "KposConv",
        ...                   span=(1e4, 1e6), points=30).as_record()
        >>> rec["field"], len(rec["intervals"]), rec["intervals"][0]["upper"]["side"]
        ('KposConv', 1, 'upper')
        """
        return json_ready({
            "config": self.config, "field": self.field, "unit": self.unit,
            "nominal": self.nominal, "span": list(self.span),
            "nominal_stable": self.nominal_stable, "rtol": self.rtol,
            "intervals": [{"lower": None if lo is None else lo.as_record(),
                           "upper": None if hi is None else hi.as_record()}
                          for lo, hi in self.intervals]})

    def plot(self, ax: Any = None) -> Any:
        """The scan's largest real pole against the field, the stable intervals shaded.

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.studies import stable_band
        >>> fig = stable_band(EHAParameters(), "mil", "B", span=(1000.0, 4000.0),
        ...                   points=20).plot()
        >>> fig.axes[0].get_xlabel()
        'B [N·s/m]'
        """
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(figsize=(7, 3.5), layout="constrained").add_subplot()
        y = np.where(np.isfinite(self.max_real_pole), self.max_real_pole, np.nan)
        ax.plot(self.values, y, color="C0")
        ax.axhline(0.0, color="k", lw=0.8)
        for lo, hi in self.intervals:
            ax.axvspan(self.span[0] if lo is None else lo.value,
                       self.span[1] if hi is None else hi.value, color="C2", alpha=0.15)
        ax.axvline(self.nominal, color="k", ls=":", lw=0.8)
        if self.span[0] > 0 and self.span[1] / self.span[0] > 20:
            ax.set_xscale("log")
        ax.set_xlabel(f"{self.field} [{self.unit}]")
        ax.set_ylabel("max Re p, origin excluded [1/s]")
        ax.set_title(f"{self.config}: stable intervals of {self.field} (shaded)", fontsize=10)
        ax.grid(True, alpha=0.3)
        return ax.figure


def stable_band(params: EHAParameters, config: str = "mil", field: str = "B",
                span: tuple[float, float] | None = None, points: int = 200,
                rtol: float = 1e-6) -> StableBand:
    """The stable interval(s) of one numeric field, each end located by Brent's method.

    The field is scanned over ``span`` (``points`` values, geometric when both ends are
    positive), the largest real part of the closed-loop poles other than a root at the
    origin computed at each, and each sign change refined with :func:`scipy.optimize.brentq`
    to ``rtol`` relative (each end has a pole on the imaginary axis there).

    Parameters
    ----------
    params : EHAParameters
    config : {"speed", "conventional", "mil"}
    field : str
        A numeric field (not a reading variant).
    span : (float, float), optional
        Range searched [the field's unit]; default ``nominal·(1e-3, 1e3)`` (within the
        range the field accepts, :func:`eha_lti.parameters.accepted_range`) for a field whose
        nominal value is > 0 (otherwise give it).
    points : int
        Scan points, >= 3 (a band narrower than the scan's spacing can be missed).
    rtol : float
        Relative accuracy of the ends, in (0, 1e-2].

    Returns
    -------
    StableBand

    Raises
    ------
    UserInputError
        An unknown or non-numeric field, a span that is empty, not finite or outside what the
        field accepts, or a default span for a field whose nominal value is not > 0.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.studies import stable_band
    >>> band = stable_band(EHAParameters(), "conventional", "KposConv", span=(1e4, 1e6),
    ...                    points=30)
    >>> [(lo, round(hi.value / 7.5e4, 4)) for lo, hi in band.intervals]  # the gain margin
    [(None, 4.0629)]
    >>> stable_band(EHAParameters(), "mil", "ginner")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: field: ginner is a reading variant, not a number; ...
    """
    from scipy.optimize import brentq

    base = check_params(params)
    config = check_config(config, CONFIGS)
    meta = parameter_field(field, "field", numeric=True).metadata
    points = check_int("points", points, 3)
    rtol = check_number("rtol", rtol, low=0.0, low_open=True, high=1e-2)
    nominal = float(getattr(base, field))
    if span is None:
        if not nominal > 0:
            raise UserInputError(f"span: {field} is {nominal:g} [{meta['unit']}] at nominal; "
                                 "give span=(low, high) for it")
        # within what the field accepts (parameters' ranges), where the wide default exceeds it
        lo, hi = max(nominal * 1e-3, meta["low"]), min(nominal * 1e3, meta["high"])
    else:
        try:
            lo, hi = (check_number(f"span of {field}", v, unit=meta["unit"]) for v in span)
        except TypeError:
            raise UserInputError(f"span must be a pair (low, high) [{meta['unit']}]; got "
                                 f"{span!r}") from None
        if not lo < hi:
            raise UserInputError(f"span must have low < high; got {span!r}")
    for v in (lo, hi):
        try:
            dataclasses.replace(base, **cast(dict[str, Any], {field: v}))
        except UserInputError as err:
            raise UserInputError(f"span: {err}") from None
    geometric = lo > 0
    values = np.geomspace(lo, hi, points) if geometric else np.linspace(lo, hi, points)

    def g(v: float) -> float:
        return _max_real_excl_origin(dataclasses.replace(base, **cast(dict[str, Any],
                                                                      {field: v})), config)

    scan = np.array([g(float(v)) for v in values])
    stable = scan < 0
    crossings: list[BandEnd] = []
    for i in np.nonzero(stable[:-1] != stable[1:])[0]:
        a, b = float(values[i]), float(values[i + 1])
        v = brentq(g, a, b, xtol=rtol * min(abs(a), abs(b)) if geometric else rtol * (hi - lo),
                   rtol=max(rtol, 4 * np.finfo(float).eps))
        q = dataclasses.replace(base, **cast(dict[str, Any], {field: v}))
        poles = closed_loop_poles(q, config)
        scale = max(1.0, float(np.max(np.abs(poles))))
        moving = poles[np.abs(poles) > 1e-9 * scale]
        crit = moving[np.argmax(moving.real)]
        crossings.append(BandEnd(float(v), float(abs(crit.imag)),
                                 "upper" if stable[i] else "lower"))
    intervals: list[tuple[BandEnd | None, BandEnd | None]] = []
    lower: BandEnd | None = None
    inside = bool(stable[0])
    for end in crossings:
        if end.side == "lower":
            lower, inside = end, True
        else:
            intervals.append((lower, end))
            lower, inside = None, False
    if inside:
        intervals.append((lower, None))
    nominal_stable = bool(lo <= nominal <= hi and g(nominal) < 0)
    return StableBand(config=config, field=field, unit=str(meta["unit"]), nominal=nominal,
                      span=(float(lo), float(hi)), intervals=tuple(intervals),
                      nominal_stable=nominal_stable, values=values, max_real_pole=scan,
                      rtol=rtol)
