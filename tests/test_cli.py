"""The CLI in-process: output, JSON, and one-line errors with exit status 2."""

import json
import subprocess
import sys

import pytest

from eha_lti import loops
from eha_lti.cli import main
from eha_lti.parameters import EHAParameters


def test_margins_table(capsys):
    assert main(["margins"]) == 0
    out = capsys.readouterr().out
    assert "readings: ginner=printed, inner_sign=+1, compliance=printed" in out
    assert "b=0.01 rad (assumed: not in the paper)" in out
    assert "GM [dB]" in out and "w_pc [rad/s]" in out and "PM [deg]" in out
    for row in ("conventional speed", "conventional position", "mil          inner"):
        assert row in out


def test_margins_json_matches_library(capsys):
    assert main(["margins", "--config", "conventional", "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert [r["cut"] for r in records] == ["speed", "position", "backlash"]
    keys = {"config", "cut", "gm", "gm_db", "omega_pc", "pm_deg", "omega_gc", "sm", "verdict",
            "max_real_pole", "crossings"}
    assert all(set(r) == keys for r in records)
    m = loops.margins(EHAParameters(), "conventional", "position")
    assert records[1]["gm"] == pytest.approx(m.gm) and records[1]["verdict"] == "stable"


def test_json_nonfinite_is_null(capsys):
    # the speed loop's backlash cut never crosses: GM and PM are infinite -> null
    assert main(["margins", "--config", "speed", "--json"]) == 0
    rec = [r for r in json.loads(capsys.readouterr().out) if r["cut"] == "backlash"][0]
    assert rec["gm"] is None and rec["omega_pc"] is None


def test_options_change_readings(capsys, tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("b = 0.02\n", encoding="utf-8")
    assert main(["margins", "--config", "mil", "--params", str(path), "--set", "KB=3000",
                 "--ginner", "gain", "--inner-sign", "-1", "--compliance", "chambers",
                 "--backlash-gain", "0.8"]) == 0
    out = capsys.readouterr().out
    assert "ginner=gain, inner_sign=-1, compliance=chambers" in out and "b=0.02" in out
    assert "backlash gain N = 0.8" in out


@pytest.mark.parametrize("argv,message", [
    (["margins", "--set", "M=-1"], "parameter M [kg] must be a finite number > 0; got -1.0"),
    (["margins", "--set", "betae=1"], "unknown parameter 'betae'; did you mean beta_e"),
    (["margins", "--set", "M"], "--set expects NAME=VALUE"),
    (["margins", "--params", "/no/such.toml"], "cannot read parameter file"),
    (["margins", "--backlash-gain", "-1"], "backlash gain N must be a finite number >= 0"),
    (["margins", "--config", "pid"], "invalid choice: 'pid'"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
])
def test_bad_input_one_line_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_python_dash_m():
    res = subprocess.run([sys.executable, "-m", "eha_lti", "margins", "--config", "speed"],
                         capture_output=True, text=True, check=False)
    assert res.returncode == 0 and "speed" in res.stdout
    res = subprocess.run([sys.executable, "-m", "eha_lti", "margins", "--set", "b=-1"],
                         capture_output=True, text=True, check=False)
    assert res.returncode == 2 and res.stderr.startswith("eha-lti: error: parameter b")
