"""Parameter validation and TOML round trip."""

from __future__ import annotations

import dataclasses
import math

import pytest

from suspension_ocp.exceptions import ParameterError
from suspension_ocp.params import GRAVITY, VehicleParams, describe, load_toml, write_toml


def test_paper_values_are_table_4_in_si(vehicle):
    # Table 4, stiffnesses read as N/m (docs/paper-reading.md).
    assert vehicle.sprung_mass == 5580.0
    assert vehicle.unsprung_mass == 460.0
    assert vehicle.suspension_stiffness == 5.8e6
    assert vehicle.suspension_damping == 8.7e3
    assert vehicle.tire_stiffness == 1.96e6
    assert vehicle.tire_damping == 7.0e3
    assert vehicle.travel_limit == 0.110
    assert vehicle.static_wheel_load == pytest.approx((5580 + 460) * GRAVITY, rel=1e-15)


@pytest.mark.parametrize(
    ("field", "value", "fragment"),
    [
        ("sprung_mass", -5.0, "sprung_mass must be > 0 kg; got -5.0"),
        ("unsprung_mass", 0.0, "unsprung_mass must be > 0 kg"),
        ("tire_stiffness", math.nan, "tire_stiffness must be finite"),
        ("suspension_damping", -1.0, "suspension_damping must be >= 0 N s/m"),
        ("travel_limit", math.inf, "travel_limit must be finite"),
        ("sprung_mass", "heavy", "sprung_mass must be a number in kg"),
    ],
)
def test_bad_values_raise_typed_error_naming_the_field(vehicle, field, value, fragment):
    with pytest.raises(ParameterError) as err:
        dataclasses.replace(vehicle, **{field: value})
    assert fragment in str(err.value)
    assert isinstance(err.value, ValueError)


def test_zero_damping_is_allowed(vehicle):
    undamped = dataclasses.replace(vehicle, suspension_damping=0.0, tire_damping=0.0)
    assert undamped.suspension_damping == 0.0


def test_every_field_has_unit_and_source():
    for f in dataclasses.fields(VehicleParams):
        assert f.metadata["unit"], f.name
        assert f.metadata["source"], f.name


def test_toml_round_trip(tmp_path, vehicle):
    changed = dataclasses.replace(vehicle, sprung_mass=4000.0, tire_damping=0.0)
    path = write_toml(tmp_path / "v.toml", changed)
    assert "# kg" in path.read_text()
    assert VehicleParams.from_toml(path) == changed


def test_toml_partial_file_fills_defaults(tmp_path, vehicle):
    path = tmp_path / "v.toml"
    path.write_text("[vehicle]\nsprung_mass = 6000.0\n")
    got = VehicleParams.from_toml(path)
    assert got.sprung_mass == 6000.0
    assert got.tire_stiffness == vehicle.tire_stiffness


def test_toml_unknown_key_lists_valid_keys(tmp_path):
    path = tmp_path / "v.toml"
    path.write_text("[vehicle]\nspring_mass = 6000.0\n")
    with pytest.raises(ParameterError) as err:
        VehicleParams.from_toml(path)
    assert "spring_mass" in str(err.value)
    assert "sprung_mass" in str(err.value)


def test_toml_unknown_table_and_malformed_file(tmp_path):
    bad_table = tmp_path / "t.toml"
    bad_table.write_text("[wheels]\nx = 1\n")
    with pytest.raises(ParameterError, match="unknown table"):
        load_toml(bad_table)
    malformed = tmp_path / "m.toml"
    malformed.write_text("[vehicle\nsprung_mass = \n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_toml(malformed)
    with pytest.raises(ParameterError, match="cannot read"):
        load_toml(tmp_path / "missing.toml")


def test_toml_negative_mass_in_file(tmp_path):
    path = tmp_path / "v.toml"
    path.write_text("[vehicle]\nsprung_mass = -5.0\n")
    with pytest.raises(ParameterError, match="sprung_mass must be > 0 kg; got -5.0"):
        VehicleParams.from_toml(path)


def test_describe_lists_units(vehicle):
    text = describe(vehicle)
    assert "sprung_mass" in text and "N/m" in text and "Table 4" in text
