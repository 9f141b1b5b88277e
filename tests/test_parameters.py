"""EHAParameters: defaults from the paper's tables, validation, TOML, variants."""

import dataclasses
import math

import pytest

from eha_lti.parameters import EHAParameters, field_info


def test_defaults_are_the_tables_values():
    p = EHAParameters()
    # Table 1 and Table 2 as printed (READING.md), checked field by field.
    table = dict(B=2000.0, M=20.0, A=5.05e-4, V0=6.85e-5, x0=0.1356, L=5e-13, beta_e=2.1e8,
                 xi=2.5e-13, Dp=1.7e-7, Ppipe=0.0, Rc=0.5, Lc=0.004, Kc=1.0, Kw=0.6,
                 Kpvisc=2e-4, Kfric=2e-4, Jpm=1.6e-3, TDB=0.001, Kp=41.87, KI=100.488,
                 KposConv=7.5e4, KposMIL=2.3e5, Kinner=0.9, Pinner=100.0, KB=2500.0,
                 a1=2.1e4, a2=-1450.0, a3=46.0)
    for name, value in table.items():
        assert getattr(p, name) == value, name
    assert math.isclose(p.V0, p.A * p.x0, rel_tol=2e-3)  # READING.md: V0 = A·x0


def test_every_field_records_unit_symbol_source():
    info = {f["name"]: f for f in field_info()}
    assert info["b"]["source"] == "assumed: not in the paper"
    assert info["B"]["source"] == "Table 1" and info["KB"]["source"] == "Table 2"
    assert info["beta_e"]["unit"] == "Pa" and info["beta_e"]["symbol"] == "βe"
    for f in info.values():
        assert f["unit"] and f["symbol"] and f["source"]


@pytest.mark.parametrize("name,value,match", [
    ("M", 0.0, r"M \[kg\] must be a finite number > 0; got 0.0"),
    ("A", -1.0, r"A \[m²\] must be a finite number > 0"),
    ("beta_e", math.inf, r"beta_e \[Pa\] must be a finite number > 0; got inf"),
    ("L", -1e-13, r"L \[m³/\(s·Pa\)\] must be a finite number >= 0"),
    ("KposConv", math.nan, r"KposConv .* must be a finite number >= 0; got nan"),
    ("b", -0.01, r"b \[rad\] must be a finite number >= 0"),
    ("TDB", -1.0, r"TDB \[N·m\] must be a finite number >= 0"),
    ("ginner", "PI ", r"ginner must be one of 'printed', 'pi', 'gain'; got 'PI '"),
    ("inner_sign", 2, r"inner_sign must be one of 1, -1; got 2"),
    ("compliance", "line", r"compliance must be one of 'printed', 'chambers'"),
    ("Jpm", "heavy", r"Jpm \[kg·m²\] must be a finite number > 0; got 'heavy'"),
])
def test_validation_names_field_range_and_value(name, value, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(EHAParameters(), **{name: value})


def test_frozen_and_replace():
    p = EHAParameters()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.M = 1.0  # type: ignore[misc]
    q = dataclasses.replace(p, b=0.02, ginner="gain")
    assert (q.b, q.ginner, p.b) == (0.02, "gain", 0.01)


def test_toml_round_trip(tmp_path):
    p = dataclasses.replace(EHAParameters(), b=0.005, inner_sign=-1, compliance="chambers",
                            B_time_domain=False, KposMIL=1.5e5)
    path = tmp_path / "p.toml"
    p.to_toml(path)
    assert EHAParameters.from_toml(path) == p


def test_toml_partial_and_table(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text('[parameters]\nb = 0.02\nginner = "pi"\n', encoding="utf-8")
    q = EHAParameters.from_toml(path)
    assert (q.b, q.ginner, q.M) == (0.02, "pi", 20.0)


def test_unknown_key_suggests_close_names(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("beta = 2e8\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"unknown parameter 'beta'; did you mean beta_e"):
        EHAParameters.from_toml(path)
    with pytest.raises(ValueError, match=r"did you mean KposMIL"):
        EHAParameters.from_mapping({"KposMil": 1.0})


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(ValueError, match="cannot read parameter file"):
        EHAParameters.from_toml(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("b = = 1\n", encoding="utf-8")
    with pytest.raises(ValueError, match="is not valid TOML"):
        EHAParameters.from_toml(bad)


def test_to_toml_into_missing_folder_writes_nothing(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        EHAParameters().to_toml(tmp_path / "no" / "p.toml")
    assert not (tmp_path / "no").exists()
