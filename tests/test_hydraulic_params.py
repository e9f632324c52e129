"""Tests of the actuator parameters (paper section 2.3, Table 4).

References: Table 4 typed in here, the TOML file shipped with the package and
the documented validity rules of each field.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from suspension_ocp.exceptions import ParameterError
from suspension_ocp.models.hydraulic.params import ActuatorParams
from suspension_ocp.params import write_toml


@pytest.fixture(scope="module")
def act() -> ActuatorParams:
    return ActuatorParams.paper()


def test_table4_values(act):
    # Table 4 of the paper, typed in.
    assert act.discharge_coefficient == 0.7
    assert act.oil_density == 860.0
    assert act.bulk_modulus == 7.0e8
    assert act.piston_area == 5.67e-3
    assert act.annulus_area == 1.26e-3
    assert act.supply_pressure == 2.5e7
    assert act.return_pressure == 0.0
    # Every field documents its unit and source.
    for f in dataclasses.fields(act):
        assert f.metadata["unit"] and len(f.metadata["source"]) > 10, f.name


def test_validation_errors(act):
    with pytest.raises(ParameterError, match="annulus_area must be <= piston_area"):
        dataclasses.replace(act, annulus_area=6e-3)
    with pytest.raises(ParameterError, match="bulk_modulus must be > 0"):
        dataclasses.replace(act, bulk_modulus=-1.0)
    with pytest.raises(ParameterError, match="static_load_share"):
        dataclasses.replace(act, static_load_share=1.5)
    with pytest.raises(ParameterError, match="chamber_volume_2 must be >"):
        dataclasses.replace(act, chamber_volume_2=1e-4)  # < A2 * stroke/2 = 1.575e-4
    with pytest.raises(ParameterError, match="return_pressure must be < supply_pressure"):
        dataclasses.replace(act, return_pressure=3e7)
    with pytest.raises(ParameterError, match="unknown actuator parameter"):
        ActuatorParams.from_dict({"spool_diameter": 0.01})


def test_toml_round_trip(act, tmp_path):
    path = write_toml(tmp_path / "act.toml", act)
    assert ActuatorParams.from_toml(path) == act
    partial = tmp_path / "partial.toml"
    partial.write_text("[actuator]\nvalve_time_constant = 0.004\n", encoding="utf-8")
    assert ActuatorParams.from_toml(partial) == dataclasses.replace(act, valve_time_constant=0.004)
    shipped = Path(__file__).parents[1] / "suspension_ocp" / "data" / "actuator_default.toml"
    assert ActuatorParams.from_toml(shipped) == ActuatorParams.default()
