"""Scenario file handling (rutlab.core.config): TOML errors, schema errors, round trip."""

import pytest
from pydantic import BaseModel, ConfigDict, Field

from rutlab.core.config import dump_toml, load_toml, reference_table, validate
from rutlab.core.errors import InputError


class Inner(BaseModel):
    model_config = ConfigDict(extra="forbid")
    height: float = Field(0.2, gt=0.0, description="bed height, m")


class Outer(BaseModel):
    model_config = ConfigDict(extra="forbid")
    bed: Inner = Field(default_factory=Inner, description="bed")
    name: str = Field("x", description="run name")


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError) as e:
        load_toml(tmp_path / "nope.toml")
    assert e.value.field == "scenario" and "existing TOML file" in str(e.value)


def test_malformed_toml_names_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[bed\nheight = 1\n")
    with pytest.raises(InputError) as e:
        load_toml(p)
    assert "valid TOML" in str(e.value)


def test_out_of_range_value_names_the_dotted_key():
    with pytest.raises(InputError) as e:
        validate(Outer, {"bed": {"height": -1.0}})
    assert e.value.field == "bed.height" and e.value.value == -1.0
    assert "greater than 0" in e.value.allowed and "bed height, m" in e.value.allowed


def test_unknown_key_lists_the_known_keys():
    with pytest.raises(InputError) as e:
        validate(Outer, {"bed": {"hieght": 0.1}})
    assert e.value.field == "bed.hieght" and "height" in e.value.allowed


def test_wrong_type_is_an_input_error():
    with pytest.raises(InputError) as e:
        validate(Outer, {"bed": {"height": "tall"}})
    assert e.value.field == "bed.height"


def test_dump_round_trips(tmp_path):
    m = validate(Outer, {"bed": {"height": 0.3}})
    p = tmp_path / "s.toml"
    p.write_text(dump_toml(m))
    assert validate(Outer, load_toml(p)) == m


def test_reference_table_lists_every_leaf():
    rows = reference_table(Outer)
    assert any("`bed.height`" in r and "0.2" in r and "bed height, m" in r for r in rows)
    assert any("`name`" in r for r in rows)
