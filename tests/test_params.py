"""Parameter sets: the paper's values, derived loads, validation, units and TOML.

Oracles: the paper's Table 4 and section 3.2 (the values), standard gravity
g_n = 9.80665 m/s^2 (ISO 80000-3; the loads), an SI unit reader written in the
tests (units), the 2-DOF undamped modes from ``scipy.linalg.eigh`` (zero damping),
and the standard library's ``tomllib`` (the written files).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg
from _si_units import UnitError, dimension, power, times

from suspension_ocp.control.fuzzy_pid import FuzzyPIDGains
from suspension_ocp.control.impedance import ImpedanceParams
from suspension_ocp.exceptions import ParameterError
from suspension_ocp.models.hydraulic import ActuatorParams
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import (
    GRAVITY,
    ParamsBase,
    VehicleParams,
    describe,
    load_toml,
    write_toml,
)

STANDARD_GRAVITY = 9.80665  # m/s^2, ISO 80000-3 (exact by definition)
DIMENSIONLESS = (Fraction(0), Fraction(0), Fraction(0))
NEWTON = dimension("N")


def _all_parameter_classes() -> list[type[ParamsBase]]:
    found, todo = [], list(ParamsBase.__subclasses__())
    while todo:
        cls = todo.pop()
        found.append(cls)
        todo.extend(cls.__subclasses__())
    return sorted(found, key=lambda c: c.__name__)


def _unit(cls: type, name: str) -> str:
    return next(f.metadata["unit"] for f in dataclasses.fields(cls) if f.name == name)


def test_paper_values_are_table_4_in_si(vehicle):
    # Table 4, stiffnesses read as N/m (docs/paper-reading.md); travel: section 3.2 (2).
    assert vehicle.sprung_mass == 5580.0
    assert vehicle.unsprung_mass == 460.0
    assert vehicle.suspension_stiffness == 5.8e6
    assert vehicle.suspension_damping == 8.7e3
    assert vehicle.tire_stiffness == 1.96e6
    assert vehicle.tire_damping == 7.0e3
    assert vehicle.travel_limit == 0.110


@pytest.mark.parametrize("masses", [(5580.0, 460.0), (1.0, 1.0), (312.5, 41.25)])
def test_static_loads_are_the_weights_of_the_masses(vehicle, masses):
    m_s, m_u = masses
    v = dataclasses.replace(vehicle, sprung_mass=m_s, unsprung_mass=m_u)
    assert GRAVITY == STANDARD_GRAVITY
    # the tire carries both masses, the suspension only the body
    assert v.static_wheel_load == pytest.approx((m_s + m_u) * STANDARD_GRAVITY, rel=1e-15)
    assert v.sprung_weight == pytest.approx(m_s * STANDARD_GRAVITY, rel=1e-15)
    assert v.static_wheel_load - v.sprung_weight == pytest.approx(
        m_u * STANDARD_GRAVITY, rel=1e-12)


@pytest.mark.parametrize(
    ("field", "value", "fragment"),
    [
        ("sprung_mass", -5.0, "sprung_mass must be > 0 kg; got -5.0"),
        ("unsprung_mass", 0.0, "unsprung_mass must be > 0 kg"),
        ("tire_stiffness", math.nan, "tire_stiffness must be finite"),
        ("suspension_damping", -1.0, "suspension_damping must be >= 0 N s/m"),
        ("travel_limit", math.inf, "travel_limit must be finite"),
        ("sprung_mass", "heavy", "sprung_mass must be a number in kg"),
        ("sprung_mass", True, "sprung_mass must be a number in kg"),
    ],
)
def test_replace_revalidates_with_a_typed_error_naming_the_field(
    vehicle, field, value, fragment
):
    with pytest.raises(ParameterError) as err:
        dataclasses.replace(vehicle, **{field: value})
    assert fragment in str(err.value)
    assert isinstance(err.value, ValueError)


def test_replace_stores_numbers_as_floats_and_leaves_the_original(vehicle):
    heavier = dataclasses.replace(vehicle, sprung_mass=6000)
    assert type(heavier.sprung_mass) is float and heavier.sprung_mass == 6000.0
    assert vehicle.sprung_mass == 5580.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        heavier.sprung_mass = 1.0  # type: ignore[misc]


def test_zero_damping_gives_the_undamped_two_mass_modes(vehicle):
    # c_s = c_t = 0 is allowed (>= 0): the quarter car is then conservative, its
    # poles +/- j w_i with w_i^2 the eigenvalues of K v = w^2 M v in (z_s, z_u).
    undamped = dataclasses.replace(vehicle, suspension_damping=0.0, tire_damping=0.0)
    m_s, m_u = undamped.sprung_mass, undamped.unsprung_mass
    k_s, k_t = undamped.suspension_stiffness, undamped.tire_stiffness
    omega = np.sqrt(scipy.linalg.eigh([[k_s, -k_s], [-k_s, k_s + k_t]],
                                      np.diag([m_s, m_u]), eigvals_only=True))
    poles = np.linalg.eigvals(quarter_car(undamped).linearize().A)
    # eigenvalues of a 4x4 of entries ~1e4: absolute rounding ~1e-12 1/s
    np.testing.assert_allclose(poles.real, 0.0, atol=1e-9)
    np.testing.assert_allclose(np.sort(poles.imag[poles.imag > 0]), np.sort(omega), rtol=1e-9)
    # and the paper's damping makes every mode decay
    assert np.all(np.linalg.eigvals(quarter_car(vehicle).linearize().A).real < 0)


@pytest.mark.parametrize("cls", _all_parameter_classes(), ids=lambda c: c.__name__)
def test_every_field_has_an_si_unit_and_a_source(cls):
    assert dataclasses.fields(cls), cls
    for f in dataclasses.fields(cls):
        unit = f.metadata["unit"]
        try:
            dimension(unit)
        except UnitError as exc:
            pytest.fail(f"{cls.__name__}.{f.name}: unit {unit!r} is not SI ({exc})")
        assert len(f.metadata["source"]) > 5, f"{cls.__name__}.{f.name} has no source"


def test_the_unit_reader_rejects_non_si_units():
    for bad in ("mm", "kN/m", "bar", "km/h", "L/min", "N/m/s"):
        with pytest.raises(UnitError):
            dimension(bad)
    assert dimension("N s/m") == times(NEWTON, dimension("s"), power(dimension("m"), -1))


def test_units_balance_the_physical_relations():
    d = lambda cls, name: dimension(_unit(cls, name))  # noqa: E731
    second = dimension("s")
    v = VehicleParams
    # sqrt(k / m) is a frequency, c / m a rate, c^2 / (k m) a number: k, c, m agree
    for k, c, m in (("suspension_stiffness", "suspension_damping", "sprung_mass"),
                    ("tire_stiffness", "tire_damping", "unsprung_mass")):
        assert times(d(v, k), power(d(v, m), -1)) == power(second, -2)
        assert times(d(v, c), power(d(v, m), -1)) == power(second, -1)
        assert times(power(d(v, c), 2), power(d(v, k), -1), power(d(v, m), -1)) == DIMENSIONLESS
    assert times(d(v, "tire_stiffness"), d(v, "travel_limit")) == NEWTON
    # fuzzy PID (40): Kp e + Ki int(e) + Kd de/dt is a force, e in m
    g, metre = FuzzyPIDGains, dimension("m")
    assert times(d(g, "proportional_gain"), metre) == NEWTON
    assert times(d(g, "integral_gain"), metre, second) == NEWTON
    assert times(d(g, "derivative_gain"), metre, power(second, -1)) == NEWTON
    assert d(g, "force_limit") == NEWTON
    # quantisation factors map e (m) and ec (m/s) onto the unitless universe
    assert times(d(g, "error_quantization"), metre) == DIMENSIONLESS
    assert times(d(g, "error_rate_quantization"), metre, power(second, -1)) == DIMENSIONLESS
    # impedance (35): M s^2 + B s + K, each term N/m
    i = ImpedanceParams
    n_per_m = dimension("N/m")
    assert times(d(i, "target_mass"), power(second, -2)) == n_per_m
    assert times(d(i, "target_damping"), power(second, -1)) == n_per_m
    assert d(i, "target_stiffness") == n_per_m
    # cylinder: pressure times area is a force, flow = leakage x pressure
    a = ActuatorParams
    assert times(d(a, "supply_pressure"), d(a, "piston_area")) == NEWTON
    assert times(d(a, "internal_leakage"), d(a, "supply_pressure")) == dimension("m^3/s")


def _distinct_values(params: ParamsBase) -> ParamsBase:
    """Every field moved off its default by a different factor, within its range."""
    changes = {}
    for n, f in enumerate(dataclasses.fields(params)):
        value = getattr(params, f.name)
        factor = 1.0 - 0.01 * (n + 1) if f.metadata["maximum"] is not None else 1.0 + 0.01 * (n + 1)
        changes[f.name] = value * factor if value else 1e-3 * (n + 1)
    return dataclasses.replace(params, **changes)


def test_toml_round_trip_of_several_tables(tmp_path, vehicle):
    sets = (_distinct_values(vehicle), _distinct_values(ActuatorParams.paper()),
            _distinct_values(ImpedanceParams.default()),
            _distinct_values(FuzzyPIDGains.default()))
    path = write_toml(tmp_path / "p.toml", *sets)
    text = path.read_text(encoding="utf-8")
    parsed = tomllib.loads(text)  # an independent reader of what was written
    for p in sets:
        assert parsed[p.toml_table] == p.to_dict()
        for f in dataclasses.fields(p):
            line = next(ln for ln in text.splitlines() if ln.startswith(f"{f.name} ="))
            assert line.endswith(f"# {f.metadata['unit']}"), line
        assert type(p).from_toml(path) == p


def test_toml_partial_file_fills_defaults(tmp_path, vehicle):
    path = tmp_path / "v.toml"
    path.write_text("[vehicle]\nsprung_mass = 6000.0\n")
    got = VehicleParams.from_toml(path)
    assert got == dataclasses.replace(vehicle, sprung_mass=6000.0)


def test_toml_unknown_key_lists_valid_keys(tmp_path):
    path = tmp_path / "v.toml"
    path.write_text("[vehicle]\nspring_mass = 6000.0\n")
    with pytest.raises(ParameterError) as err:
        VehicleParams.from_toml(path)
    assert "spring_mass" in str(err.value)
    assert all(name in str(err.value) for name in VehicleParams.field_names())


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


def test_describe_gives_each_field_its_value_unit_and_source(vehicle):
    lines = describe(vehicle).splitlines()
    assert len(lines) == len(dataclasses.fields(vehicle))
    for line, f in zip(lines, dataclasses.fields(vehicle)):
        name, value, *rest = line.split()
        assert name == f.name
        # printed with 6 significant digits
        assert float(value) == pytest.approx(getattr(vehicle, f.name), rel=5e-6)
        assert " ".join(rest).startswith(f.metadata["unit"])
        # the paper's values, or a documented default with its reason (the bump stops)
        assert "Table 4" in line or "section 3.2" in line or "documented default" in line
