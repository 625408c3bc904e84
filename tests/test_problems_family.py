"""One Problem / ConfigError family (issue 15): the finite-element errors of flexfmu.fem are
flexfmu.problems' FEMError (a ConfigError keyed by the FE object's fields) and Problems (its
collector), with their messages as before and the names importable where they were."""
from __future__ import annotations

import math
import pickle
import tomllib

import pytest

import flexfmu.fem
import flexfmu.fem.errors
from flexfmu.config.stages import stage_from_dict, stage_path
from flexfmu.fem import BeamSection
from flexfmu.problems import Collector, ConfigError, FEMError, Problem, Problems


def test_an_fe_error_is_a_config_error_whose_message_is_owner_field_what():
    e = FEMError("BeamSection", [("EA", "must be > 0, got -1.0"), ("GJ", "must not be NaN")])
    assert isinstance(e, ConfigError) and isinstance(e, ValueError)
    assert str(e) == "BeamSection: EA: must be > 0, got -1.0; GJ: must not be NaN"
    assert e.problems == [Problem("EA", "must be > 0, got -1.0"), Problem("GJ", "must not be NaN")]
    assert e.fields == ("EA", "GJ") and e.owner == "BeamSection" and e.where == "BeamSection"


def test_an_fe_object_raises_it_naming_every_bad_field():
    with pytest.raises(ConfigError) as info:
        BeamSection(EA=-1.0, GJ=float("nan"), EI_y=1.0, EI_z=1.0, mass_per_length=1.0, polar_inertia=1.0)
    assert type(info.value) is FEMError
    assert info.value.fields == ("EA", "GJ")
    assert str(info.value) == "BeamSection: EA: must be > 0, got -1.0; GJ: must not be NaN"


def test_the_names_are_importable_where_they_were():
    assert flexfmu.fem.FEMError is FEMError and flexfmu.fem.errors.FEMError is FEMError
    assert flexfmu.fem.errors.Problems is Problems and issubclass(Problems, Collector)


def test_an_fe_error_survives_pickling():
    """A worker process's error reaches the parent whole (the default pickling would call
    FEMError(message) and fail)."""
    e = pickle.loads(pickle.dumps(FEMError("lumped_modes", [("count", "must be < 12, got 40")])))
    assert type(e) is FEMError and e.fields == ("count",) and str(e) == "lumped_modes: count: must be < 12, got 40"


def test_the_collector_checks_numbers_and_raises_one_error_with_all():
    p = Problems("X")
    p.positive("a", 0.0)
    p.non_negative("b", -1)
    p.number("c", "x")
    p.positive("d", math.inf, allow_inf=True)          # legal: a rigid limit
    p.positive("e", math.inf)
    p.number("f", True)
    p.number("g", float("nan"))
    p.non_negative("h", 0.0)                            # legal
    assert p.items == [("a", "must be > 0, got 0.0"), ("b", "must be >= 0, got -1.0"),
                       ("c", "must be a real number, got 'x'"), ("e", "must be finite, got inf"),
                       ("f", "must be a real number, got True"), ("g", "must not be NaN")]
    with pytest.raises(FEMError) as info:
        p.raise_if_any()
    assert info.value.fields == ("a", "b", "c", "e", "f", "g")
    assert str(info.value).startswith("X: a: must be > 0, got 0.0; b: must be >= 0, got -1.0; c: ")
    Problems("Y").raise_if_any()                        # nothing recorded: nothing raised


def test_a_stage_file_places_the_fe_problems_under_its_file_and_key():
    """The stage reader takes an FE object's problems into its collector (Collector.extend):
    the field under the table's key path, in the file."""
    d = tomllib.loads(stage_path("mb1").read_text(encoding="utf-8"))
    d["plates"][0]["width"] = 0.1                      # thinner than the 0.25 m thickness
    with pytest.raises(ConfigError) as info:
        stage_from_dict(d, "s.toml")
    assert info.value.problems == [Problem("plates[0] (B4).thickness", "must not exceed the width (0.25 > 0.1)",
                                           "s.toml")]
