"""The CLI's promise under hostile input: one line on stderr and a documented exit status.

Diverging simulations (status 3, no output file), output paths (folders, devices, the same
file twice, empty paths, the umask, a replaced file's mode, a full or closed stdout), sizes
refused before the work, signals (SIGTERM, SIGKILL and SIGINT to a study's parent: no worker
left; a simulation's temporary file removed), worker counts, extreme numbers and files, the
library's argument checks, numba's cache on a read-only install, and a property: random
option lists never give a traceback.
"""

import contextlib
import dataclasses
import io
import json
import math
import os
import re
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import control
import numpy as np
import pytest

from eha_lti import EHAParameters, UserInputError, limit_cycles, stability, transfer
from eha_lti.cli import main
from eha_lti.cli.common import EXIT_STATUSES
from eha_lti.parameters import field_info

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
ENV = {**os.environ, "PYTHONPATH": str(SRC), "OPENBLAS_NUM_THREADS": "1",
       "NUMBA_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
DOCUMENTED = {code for code, _ in EXIT_STATUSES}


def run_cli(argv):
    """``main(argv)`` in-process: (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def one_line(err):
    return err.count("\n") == 1 and err.startswith("eha-lti: ") and "Traceback" not in err


def cli_subprocess(argv, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "eha_lti", *argv], env=ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kwargs)


# ----------------------------------------------------------------------------- diverging runs
_DIVERGED = re.compile(r"simulation diverged at t = ([0-9.e+-]+) s: state (\w+) = "
                       r"([0-9.e+-]+) \S+ reached (?:its bound ±([0-9.e+-]+)|the end of stroke)")


@pytest.mark.parametrize("options", [
    ["--config", "mil", "--ginner", "gain"],  # the README's readings: unstable linearly
    ["--config", "mil", "--ginner", "pi"],
    ["--config", "conventional", "--set", "KposConv=1e7"],
    ["--set", "a2=-1e6"],
    ["--set", "Kp=0"],
])
def test_diverging_simulation_is_one_line_and_status_3(tmp_path, options):
    csv = tmp_path / "run.csv"
    status, out, err = run_cli(["simulate", "--json", "--csv", str(csv), *options])
    assert status == 3 and out == "" and one_line(err)
    m = _DIVERGED.search(err)
    assert m, err
    t, value = float(m.group(1)), float(m.group(3))
    assert 0 < t <= 1.0  # within the default 1-s run
    if m.group(4):  # the state's value lies beyond the bound it reports
        assert abs(value) >= float(m.group(4))
    assert list(tmp_path.iterdir()) == []  # no partial output


def test_figures_write_nothing_when_a_simulation_diverges(tmp_path):
    status, out, err = run_cli(["figures", str(tmp_path), "--ginner", "gain"])
    assert status == 3 and one_line(err) and "mil loop" in err
    assert list(tmp_path.iterdir()) == []  # the figures made before it were not written


def test_study_reports_each_diverged_point_with_its_state(tmp_path):
    csv = tmp_path / "s.csv"
    status, out, err = run_cli(["study", "--config", "conventional", "--vary",
                                "KposConv=5e4,1e7", "--simulate", "--duration", "0.05",
                                "--no-limit-cycles", "--cut", "position", "--workers", "1",
                                "--csv", str(csv)])
    assert status == 0 and err == ""
    [line] = [s for s in out.splitlines() if s.startswith("simulation diverged at")]
    assert line.startswith("simulation diverged at KposConv=1e+07: t = ")
    with open(csv, newline="") as f:
        rows = list(__import__("csv").DictReader(f))
    assert [r["sim_diverged"] for r in rows] == ["False", "True"]
    assert rows[1]["sim_diverged_state"] in line
    assert abs(float(rows[1]["sim_diverged_value"])) >= float(rows[1]["sim_diverged_bound"])


# ----------------------------------------------------------------------------- output paths
@pytest.mark.parametrize("argv", [
    ["simulate", "--duration", "0.01", "--csv", "{dir}"],
    ["sweep", "--csv", "{dir}"],
    ["study", "--config", "conventional", "--vary", "KposConv=5e4,6e4", "--no-limit-cycles",
     "--csv", "{dir}"],
    ["montecarlo", "--n", "2", "--csv", "{dir}"],
    ["worstcase", "--csv", "{dir}"],
])
def test_an_existing_folder_is_refused_before_any_work(tmp_path, monkeypatch, argv):
    import eha_lti.limit_cycles
    import eha_lti.montecarlo
    import eha_lti.simulate
    import eha_lti.studies
    import eha_lti.worstcase

    def no_work(*args, **kwargs):
        raise AssertionError("the work started although the output cannot be written")

    for module, name in ((eha_lti.simulate, "simulate"), (eha_lti.studies, "grid_study"),
                         (eha_lti.montecarlo, "monte_carlo"), (eha_lti.worstcase, "worst_case"),
                         (eha_lti.limit_cycles, "backlash_sweep")):
        monkeypatch.setattr(module, name, no_work)
    status, out, err = run_cli([a.replace("{dir}", str(tmp_path)) for a in argv])
    assert status == 2 and one_line(err) and "it is an existing folder" in err


def test_a_device_is_refused_and_left_a_device():
    status, _, err = run_cli(["simulate", "--duration", "0.01", "--csv", "/dev/full"])
    assert status == 2 and one_line(err) and "character device, not a regular file" in err
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_the_same_file_for_two_outputs_is_refused(tmp_path):
    path = str(tmp_path / "same.out")
    status, _, err = run_cli(["simulate", "--duration", "0.01", "--csv", path, "--plot", path])
    assert status == 2 and one_line(err) and "name the same file" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv,message", [
    (["simulate", "--duration", "0.01", "--csv", ""], "--csv: an output path must not be empty"),
    (["sweep", "--plot", ""], "--plot: an output path must not be empty"),
    (["margins", "--params", ""], "--params: the file name must not be empty"),
])
def test_an_empty_path_is_refused(argv, message):
    status, _, err = run_cli(argv)
    assert status == 2 and one_line(err) and message in err


def test_an_existing_file_is_not_reported_as_a_missing_folder(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    status, _, err = run_cli(["sweep", "--csv", str(afile / "s.csv")])
    assert status == 2 and one_line(err) and "is a regular file, not a folder" in err
    status, _, err = run_cli(["figures", str(afile)])
    assert status == 2 and one_line(err) and "is a regular file, not a folder" in err


def test_new_files_honour_the_umask_and_replaced_files_keep_their_mode(tmp_path):
    from eha_lti.io import write_atomic

    old = os.umask(0o027)
    try:
        new = tmp_path / "new.txt"
        write_atomic(new, "x")
        assert stat.S_IMODE(new.stat().st_mode) == 0o666 & ~0o027  # 0o640, as open() gives
        kept = tmp_path / "kept.txt"
        kept.write_text("old")
        os.chmod(kept, 0o604)
        status, _, _ = run_cli(["sweep", "--csv", str(kept)])
        assert status == 0 and kept.read_text().startswith("theta_m_rad")
        assert stat.S_IMODE(kept.stat().st_mode) == 0o604
    finally:
        os.umask(old)


def test_a_full_stdout_is_one_line_and_status_4():
    with open("/dev/full", "w") as full:
        res = subprocess.run([sys.executable, "-m", "eha_lti", "margins"], env=ENV, text=True,
                             stdout=full, stderr=subprocess.PIPE, check=False)
    assert res.returncode == 4 and one_line(res.stderr)
    assert "cannot write standard output: No space left on device" in res.stderr


def test_a_closed_pipe_ends_silently_with_status_141():
    p = cli_subprocess(["margins", "--json"])
    p.stdout.close()  # the reader has gone before anything was written (| head -c 0)
    with p.stderr:
        err = p.stderr.read()
    assert p.wait(timeout=60) == 141 and err == ""


def test_a_closed_stdout_is_one_line():
    res = subprocess.run([sys.executable, "-m", "eha_lti", "margins"], env=ENV, text=True,
                         stderr=subprocess.PIPE, check=False, preexec_fn=lambda: os.close(1))
    assert res.returncode == 4 and one_line(res.stderr) and "it is closed" in res.stderr


# ----------------------------------------------------------------------------- sizes
@pytest.mark.parametrize("argv,message", [
    (["simulate", "--duration", "1e9"], "would take about"),
    (["simulate", "--dt", "1e-9", "--duration", "10"], "would take about"),
    (["compare", "--harmonics", "100000"], "would take about"),
    (["study", "--config", "conventional", "--vary", "KposConv=1e4:1e5:100000", "--vary",
      "B=500:5000:100000"], "use fewer points (vary, --vary)"),
    (["study", "--config", "conventional", "--vary", "KposConv=1e4:1e5:300000"],
     "more than max_time"),
    (["montecarlo", "--n", "10000000"], "use fewer samples"),
    (["montecarlo", "--n", "1000000"], "more than max_time"),
])
def test_work_that_cannot_fit_is_refused_with_its_estimate(argv, message):
    status, out, err = run_cli(argv)
    assert status == 2 and out == "" and one_line(err) and message in err
    assert re.search(r"about [0-9.e+]+ (s|min|h|days|years|GiB|TiB|PiB)", err)


def test_a_long_simulation_stores_a_decimated_record(monkeypatch):
    # 1000 s at dt = 1e-5 s are 1e8 steps: by default every 100th is stored (1e6 samples),
    # and a record of every step is refused when it would not fit (here: 1 GiB available).
    from eha_lti import _validation
    from eha_lti.cli.simulation import MAX_AUTO_SAMPLES, output_stride
    from eha_lti.simulate import run_size

    n_steps = run_size(1000.0).n_steps
    assert n_steps == 100_000_000
    stride = output_stride(n_steps, None, 1e-5)
    assert stride == 100 and n_steps // stride + 1 <= MAX_AUTO_SAMPLES
    monkeypatch.setattr(_validation, "available_memory", lambda: 2.0 ** 30)
    status, _, err = run_cli(["simulate", "--duration", "1000", "--output-dt", "1e-5"])
    assert status == 2 and one_line(err) and "--output-dt" in err and "GiB of memory" in err


@pytest.mark.parametrize("content,message", [
    (None, "is not a regular file (a character device)"),  # /dev/zero
    (b"# " + b"x" * (1 << 20) + b"\n", "is larger than 1048576 bytes"),
    (b"M = 1" + b"0" * 400 + b"\n", "must be in [0.001, 100000]"),
    (b"a = " + b"[" * 100_000 + b"]" * 100_000 + b"\n", "nested too deeply"),
    (b"M = 2\n[parameters]\nM = 3\n", "M is given both at the top level and under"),
    (b"\xff\xfe = 1\n", "is not UTF-8 text"),
])
def test_parameter_files_are_bounded(tmp_path, content, message):
    path = "/dev/zero"
    if content is not None:
        path = str(tmp_path / "p.toml")
        Path(path).write_bytes(content)
    status, _, err = run_cli(["margins", "--params", path])
    assert status == 2 and one_line(err) and message in err


# ----------------------------------------------------------------------------- signals
def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(c) for c in f.read().split()]
    except OSError:
        return []


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _cpus():
    from eha_lti._executors import available_cpus

    return available_cpus()


_POOL = pytest.mark.skipif(not sys.platform.startswith("linux") or _cpus() < 2,
                           reason="needs /proc and 2 CPUs for a pool of 2")


def _study_with_workers():
    """A study on a pool of 2, started in its own process group, once its workers exist."""
    # long enough (about 20 s on the pool) that the signal arrives while it runs
    # SIGINT at its default in the child, whatever the test process was left with
    p = cli_subprocess(["study", "--vary", "KposMIL=1e5:3e5:20000", "--workers", "2"],
                       start_new_session=True,
                       preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for _ in range(200):  # the resource tracker and two workers
        if len(_children(p.pid)) >= 3:
            break
        time.sleep(0.05)
    kids = _children(p.pid)
    assert len(kids) >= 3, "the pool did not start"
    # past the moment the parent ignores SIGINT while it spawns the workers (a loaded
    # machine can stretch it beyond a second)
    time.sleep(3.0)
    return p, kids


def _signal_masks(pid):
    """The blocked, ignored and caught signal masks of a process (/proc), for a failure."""
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return "gone"
    return " ".join(ln.replace("\t", "") for ln in lines if ln.startswith(("SigBlk", "SigIgn",
                                                                          "SigCgt")))


def _none_left(kids, seconds=5.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.1)
    return [k for k in kids if _alive(k)]


@_POOL
@pytest.mark.parametrize("sig,status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_and_sigint_end_a_study_and_its_workers(sig, status):
    p, kids = _study_with_workers()
    # A Ctrl-C that lands while the parent spawns its workers is ignored (they inherit the
    # ignore): like a user, press it again if the study goes on.
    seen = []
    for _ in range(5):
        seen.append(_signal_masks(p.pid))
        os.killpg(p.pid, sig) if sig == signal.SIGINT else p.send_signal(sig)  # Ctrl-C: the group
        try:
            out, err = p.communicate(timeout=6)
            break
        except subprocess.TimeoutExpired:
            continue
    else:  # end it, pipes closed, before failing
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail(f"the study did not end on {sig!r}; its signal masks then: {seen}")
    assert p.returncode == status and one_line(err), err
    assert ("interrupted" if sig == signal.SIGINT else "terminated") in err
    assert _none_left(kids) == []


@_POOL
def test_sigkill_to_the_parent_leaves_no_worker():
    p, kids = _study_with_workers()
    p.kill()
    p.communicate(timeout=30)
    assert _none_left(kids) == []  # the workers and the resource tracker follow their parent


def test_sigterm_while_writing_a_csv_removes_the_temporary_file(tmp_path):
    p = cli_subprocess(["simulate", "--duration", "3", "--output-dt", "1e-5", "--csv",
                        str(tmp_path / "run.csv")])
    for _ in range(1200):  # until the CSV is being written
        if list(tmp_path.iterdir()) or p.poll() is not None:
            break
        time.sleep(0.025)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 143 and one_line(err), err
    assert list(tmp_path.iterdir()) == []


def test_workers_are_capped_at_the_available_cpus(monkeypatch):
    from eha_lti import _executors

    monkeypatch.setattr(_executors, "available_cpus", lambda: 1)
    status, out, err = run_cli(["study", "--config", "conventional", "--vary",
                                "KposConv=5e4,6e4", "--no-limit-cycles", "--cut", "position",
                                "--workers", "1000"])
    assert status == 0 and err == "eha-lti: note: --workers 1000 capped at the 1 available CPUs\n"


# ----------------------------------------------------------------------------- numbers
@pytest.mark.parametrize("argv,message", [
    (["margins", "--set", "M=1e-308"], "parameter M [kg] must be in [0.001, 100000]"),
    (["margins", "--set", "Kp=1e308"], "parameter Kp [V·s/rad] must be in [0, 1e+06]"),
    (["compare", "--set", "b=1e-308"], "parameter b [rad] must be in 0 or [1e-08, 10]"),
    (["margins", "--set", "M=-1", "--set", "M=20"], "--set M given twice"),
    (["margins", "--set", "ginner=pi", "--ginner", "gain"], "ginner given twice"),
    (["margins", "--backlash-gain", "0"], "backlash gain Gb must be >= 0.001 for margins"),
    (["simulate", "--duration", "1e-5"], "--duration [s] must be at least 4 x --dt"),
    (["compare", "--duration", "1e-5"], "--duration [s] must be at least 4 x the step"),
    (["study", "--vary", "Kp=1,2", "--simulate", "--duration", "1e-5"],
     "--duration [s] must be at least 4 x the record's"),
    (["simulate", "--output-dt", "0"], "--output-dt [s] must be a finite number > 0"),
])
def test_extreme_numbers_are_refused_naming_the_option(argv, message):
    status, out, err = run_cli(argv)
    assert status == 2 and out == "" and one_line(err) and message in err


def test_the_readme_states_every_parameter_range():
    # The README's parameter table lists each numeric field with the range it accepts.
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    rows = dict(re.findall(r"^\| `(\w+)` \| [^|]+ \| [^|]+ \| ([^|]+) \|", text, re.M))
    numeric = {f.name for f in dataclasses.fields(EHAParameters)
               if f.metadata["kind"] != "choice"}
    for f in field_info():
        if f["name"] in numeric:
            assert rows.get(f["name"], "").strip() == f["range"], f["name"]


def test_the_ranges_keep_every_default_and_the_documented_extremes():
    p = EHAParameters()
    for f in dataclasses.fields(p):
        if f.metadata["kind"] != "choice":
            assert f.metadata["low"] <= getattr(p, f.name) <= f.metadata["high"], f.name
    # values the package's own examples and studies use stay valid
    EHAParameters(KposConv=1e7, b=0.0, Kp=0.0, a2=-1e6, KposMIL=0.1, Kinner=3.0)


def test_the_default_band_span_stays_within_the_field_range():
    # beta_e's default span, nominal·(1e-3, 1e3), would reach 2.1e11 Pa beyond the 1e11 its
    # range accepts: it is clipped there instead of refused.
    from eha_lti.studies import stable_band

    band = stable_band(EHAParameters(), "conventional", "beta_e", points=5)
    assert band.span == (2.1e5, 1e11)


def test_random_parameter_sets_in_range_never_fail_inside():
    # 12 log-uniform draws over every numeric range (and their end points): the linear
    # analysis gives an answer or a UserInputError, never another exception or a warning.
    import warnings

    from eha_lti.configs import cuts_for
    from eha_lti.loops import closed_loop_poles

    rng = np.random.default_rng(7)
    fields = [f for f in dataclasses.fields(EHAParameters) if f.metadata["kind"] != "choice"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(12):
            values = {}
            for f in fields:
                lo, hi = f.metadata["low"], f.metadata["high"]
                r = rng.random()
                v = lo if r < 0.2 else hi if r < 0.4 else (
                    math.exp(rng.uniform(math.log(lo), math.log(hi))) if lo > 0
                    else rng.uniform(lo, hi) if lo < 0 else 10 ** rng.uniform(-6, math.log10(hi)))
                if f.metadata["smallest"] and 0 < v < f.metadata["smallest"]:
                    v = 0.0
                values[f.name] = v
            p = EHAParameters(**values)
            for config in ("conventional", "mil"):
                assert np.all(np.isfinite(closed_loop_poles(p, config)))
                for cut in cuts_for(config):
                    stability.margins(p, config, cut)


# ----------------------------------------------------------------------------- library
def _nan_df(A):
    return np.full(np.shape(A), np.nan, dtype=complex)


@pytest.mark.parametrize("call,message", [
    (lambda: stability.verdict(np.array([np.nan])), "poles must be finite"),
    (lambda: stability.verdict(np.array([-1.0]), rtol=-1), "rtol must be a finite number"),
    (lambda: stability.frequency_response(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
                                          [np.nan]), "omega [rad/s] must hold finite numbers"),
    (lambda: EHAParameters(M=10 ** 400), "parameter M [kg] must be in [0.001, 100000]"),
    (lambda: EHAParameters.from_mapping(["M"]), "values must be a mapping"),
    (lambda: EHAParameters.from_mapping({1: 2}), "parameter names must be strings"),
    (lambda: limit_cycles.limit_cycles(None, "mil"), "params must be an EHAParameters"),
    (lambda: limit_cycles.limit_cycles(EHAParameters(), "mil", complex_df="no"),
     "complex_df must be True or False"),
    (lambda: limit_cycles.limit_cycles(EHAParameters(), "mil", n_omega=-5),
     "n_omega must be an integer >= 2"),
    (lambda: limit_cycles.backlash_df_callable(0.01, complex_df="no"),
     "complex_df must be True or False"),
    (lambda: __import__("eha_lti.plant", fromlist=["x"]).eha_plant(EHAParameters(),
                                                                   backlash_cut="no"),
     "backlash_cut must be True or False"),
    (lambda: __import__("eha_lti.studies", fromlist=["x"]).grid_study(
        EHAParameters(), "conventional", {"Kp": [1.0]}, limit_cycles="no"),
     "limit_cycles must be True or False"),
    (lambda: transfer.Gbcomp(EHAParameters(), 0.5, simplified="no"),
     "simplified must be True or False"),
    (lambda: limit_cycles.find_limit_cycles(control.tf([1.0], [1.0, 3.0, 2.0, 0.0]), _nan_df,
                                            np.geomspace(0.01, 10, 20),
                                            np.geomspace(0.1, 10, 40)),
     "describing function must be finite"),
    (lambda: __import__("eha_lti.harmonic_balance", fromlist=["x"]).harmonic_balance(
        control.tf([1.0], [1.0, 1.0]), 0.01, -1.0, 0.02), "omega0 [rad/s] must be a finite"),
    (lambda: stability.frequency_response("L", [1.0]), "must be a python-control LTI system"),
])
def test_library_arguments_are_refused_naming_them(call, message):
    with pytest.raises((TypeError, ValueError), match=re.escape(message)):
        call()


@pytest.mark.parametrize("name", [n for n in transfer.__all__
                                  if callable(getattr(transfer, n))])
def test_every_transfer_function_checks_its_parameters(name):
    args = (None, 0.5) if name in ("Gbcomp", "Dcouple") else (None,)
    with pytest.raises(UserInputError, match="params must be an EHAParameters; got None"):
        getattr(transfer, name)(*args)


def test_frequency_response_at_zero_on_an_integrator_is_infinite():
    integrator = control.tf([1.0], [1.0, 0.0])
    for sys_ in (integrator, control.ss(integrator)):
        h = stability.frequency_response(sys_, [0.0, 2.0])
        assert h[0] == complex(math.inf, 0.0) and h[1] == pytest.approx(-0.5j)  # 1/(2j)


# ----------------------------------------------------------------------------- environment
def _without_permission_override():
    """In the child, before exec: as root, drop CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH
    from the bounding set, so that file permissions bind it as they bind any user."""
    if os.getuid() == 0:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH (linux/capability.h)
            if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
                raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux permissions")
def test_a_read_only_install_and_home_fall_back_to_a_private_cache():
    # A copy of the package and a home that cannot be written (as root without the
    # capability that overrides permissions): numba's cache falls back to a private folder
    # of the temporary directory, and the simulation runs.
    work = Path(tempfile.mkdtemp(prefix="eha_lti_ro_"))
    try:
        shutil.copytree(SRC / "eha_lti", work / "pkg" / "eha_lti",
                        ignore=shutil.ignore_patterns("__pycache__"))
        (work / "home").mkdir()
        (work / "tmp").mkdir()
        for path in [work / "pkg", *(work / "pkg").rglob("*"), work / "home"]:
            path.chmod(0o555 if path.is_dir() else 0o444)
        (work / "tmp").chmod(0o777)
        work.chmod(0o755)
        env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": str(work / "home"),
               "PYTHONPATH": str(work / "pkg"), "TMPDIR": str(work / "tmp"),
               "OPENBLAS_NUM_THREADS": "1", "MPLCONFIGDIR": str(work / "tmp"),
               "PYTHONDONTWRITEBYTECODE": "1"}
        code = ("from eha_lti import EHAParameters; from eha_lti.simulate import simulate; "
                "r = simulate(EHAParameters(), 'mil', 'step:1e-4', duration=0.01); "
                "print(r.t.size)")
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=False, cwd=work,
                             preexec_fn=_without_permission_override)
        assert res.returncode == 0 and res.stdout.strip() == "1001", res.stderr
        assert "cannot cache" not in res.stderr and "Traceback" not in res.stderr
        private = work / "tmp" / f"eha_lti-numba-cache-{os.getuid()}"
        assert private.is_dir() and stat.S_IMODE(private.stat().st_mode) == 0o700
        assert any(private.rglob("*.nbi"))  # the compiled kernel was cached there
    finally:
        for path in [work, *work.rglob("*")]:
            with contextlib.suppress(OSError):
                path.chmod(0o755 if path.is_dir() else 0o644)
        shutil.rmtree(work, ignore_errors=True)


# ----------------------------------------------------------------------------- property
try:
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover - hypothesis is a test extra
    st = None

_FOLDER = tempfile.mkdtemp(prefix="eha_lti_cli_")
_PIECES = [
    ("--set", "M=30"), ("--set", "M=-1"), ("--set", "M=1e-308"), ("--set", "Kp=1e308"),
    ("--set", "b=nan"), ("--set", "b=0"), ("--set", "zzz=1"), ("--set", "M"),
    ("--set", "KposConv=1e7"), ("--set", "Kinner=1e4"), ("--params", "/dev/zero"),
    ("--params", "/no/such.toml"), ("--ginner", "pi"), ("--ginner", "gain"),
    ("--ginner", "bogus"), ("--inner-sign", "-1"), ("--compliance", "chambers"),
    ("--config", "mil"), ("--config", "speed"), ("--config", "pid"), ("--json",),
    ("--backlash-gain", "0"), ("--backlash-gain", "0.5"), ("--backlash-gain", "nan"),
    ("--backlash-gain", "1e400"), ("--csv", ""), ("--csv", _FOLDER), ("--csv", "/dev/full"),
    ("--csv", os.path.join(_FOLDER, "out.csv")), ("--plot", os.path.join(_FOLDER, "out.csv")),
    ("--duration", "0.02"), ("--duration", "1e-5"), ("--duration", "-1"),
    ("--duration", "1e9"), ("--duration", "nan"), ("--dt", "2e-5"), ("--dt", "0"),
    ("--dt", "1e-2"), ("--output-dt", "1e-4"), ("--output-dt", "1.5e-5"), ("--real-df",),
    ("--input", "sine:1e-4:5"), ("--input", "saw:1"), ("--input", "step:1"),
    ("--harmonics", "0"), ("--harmonics", "100000"), ("--vary", "KposConv=5e4,6e4"),
    ("--vary", "KposConv=1e4:1e5:10000000"), ("--vary", "M=-1,2"), ("--n", "2"),
    ("--n", "0"), ("--tol", "B=10%"), ("--tol", "B=200%"), ("--no-limit-cycles",),
    ("--workers", "1"), ("--max-time", "0"), ("--max-time", "1e-9"), ("--frobnicate",),
    ("",), ("-",),
]
# Only the fast commands (about a second each at most); the defaults they get here are
# small (a 0.05-s simulation, 2 samples, a 2-point grid).
_COMMANDS = [["margins"], ["limit-cycle"], ["simulate", "--duration", "0.05"],
             ["study", "--config", "conventional", "--no-limit-cycles", "--cut", "position",
              "--workers", "1"],
             ["montecarlo", "--config", "conventional", "--n", "2", "--workers", "1",
              "--no-limit-cycles"], ["frobnicate"]]

if st is not None:
    @settings(max_examples=30, deadline=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(st.sampled_from(_COMMANDS), st.lists(st.sampled_from(_PIECES), max_size=4))
    def test_random_option_lists_never_give_a_traceback(command, pieces):
        argv = [*command, *(token for piece in pieces for token in piece)]
        if command[0] == "study" and not any(p[0] == "--vary" for p in pieces):
            argv += ["--vary", "KposConv=5e4,6e4"]
        status, out, err = run_cli(argv)
        assert status in DOCUMENTED - {141, 130, 143}, (argv, status, err)
        assert "Traceback" not in err
        errors = [line for line in err.splitlines()
                  if not line.startswith(("eha-lti: note:", "eha-lti: warning:"))]
        if status == 0:
            assert errors == [], (argv, err)
            if "--json" in argv and command[0] != "frobnicate":
                json.loads(out)
        else:
            assert len(errors) == 1 and errors[0].startswith("eha-lti: "), (argv, err)
        for name in os.listdir(_FOLDER):  # whole files only: never a temporary left
            assert not name.startswith("."), name
else:  # pragma: no cover
    @pytest.mark.skip(reason="hypothesis not installed (pip install -e .[test])")
    def test_random_option_lists_never_give_a_traceback():
        pass
