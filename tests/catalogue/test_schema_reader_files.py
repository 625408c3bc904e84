"""Catalogue (issue 15, one schema reader): the same kinds of bad input in each kind of
file - spacecraft description, scenario, FE stage, batch - are refused by the shared
reader with a ConfigError naming the file and the key, and a fragment of the message
(an unknown key with its closest allowed key, a wrong type, a missing value, a bad
built-in name, a missing file).  Small files in tmp_path; no FMU is built.
"""
import pytest

from flexfmu.batch.spec import load_batch
from flexfmu.config import ConfigError, load_spacecraft
from flexfmu.config.stages import load_stage_model
from flexfmu.cosim.scenario import load_scenario

SPACECRAFT = """\
name = "cat"
[central]
mass = 100.0
inertia = [10.0, 10.0, 10.0, 0.0, 0.0, 0.0]
[[members]]
name = "B1"
type = "beam"
length = 5.0
mass_per_length = 1.0
EI_y = 100.0
modes = { y = 1 }
#MEMBER
"""

SCENARIO = """\
name = "cat"
[experiment]
stop_time = 4.0
step = 1.0
#EXPERIMENT
[[fmus]]
name = "sc"
fmu = "sfu"
#FMU
[record]
variables = ["sc.pitch"]
"""

STAGE = """\
name = "cat"
[mesh]
element_length = 1.0
#MESH
[sections.s]
EA = 1e6
GJ = 1e5
EI_y = 1e5
EI_z = 1e5
mass_per_length = 1.0
#SECTION
[[nodes]]
name = "A"
position = [0.0, 0.0, 0.0]
[[beams]]
name = "b"
section = "s"
root = "A"
axis = [1.0, 0.0, 0.0]
length = 2.0
#BEAM
[[masses]]
name = "m"
node = "A"
mass = 10.0
#MASS
"""

BATCH = """\
scenario = "s.toml"
#TOP
[parameters.grid]
"sc.pitch0" = [0.0, 0.01]
#GRID
[metrics]
peak = { variable = "sc.pitch", stat = "peak" #METRIC }
"""


def _spacecraft(p):
    return load_spacecraft(p)


def _stage(p):
    return load_stage_model(p)


def _batch(p):
    (p.parent / "s.toml").write_text(SCENARIO.replace("#EXPERIMENT", "").replace("#FMU", ""))
    return load_batch(p)


KINDS = {"spacecraft": (SPACECRAFT, _spacecraft), "scenario": (SCENARIO, load_scenario), "stage": (STAGE, _stage),
         "batch": (BATCH, _batch)}

# (id, kind, (marker, replacement), key, fragment)
CASES = [
    # unknown keys: the closest allowed key is suggested and the allowed keys listed
    ("spacecraft-unknown-member-key", "spacecraft", ("#MEMBER", "lenght = 4.0"), "members[0] (B1).lenght",
     "unknown key 'lenght' (did you mean 'length'?); allowed keys: name, parent, type, length"),
    ("scenario-unknown-experiment-key", "scenario", ("#EXPERIMENT", "algoritm = 'jacobi'"), "experiment.algoritm",
     "unknown key 'algoritm' (did you mean 'algorithm'?); allowed keys: step, stop_time"),
    ("scenario-unknown-fmu-key", "scenario", ("#FMU", "rates = 2"), "fmus[0].rates",
     "unknown key 'rates' (did you mean 'rate' or 'parameters'?); allowed keys: name, fmu, rate, parameters, overrides"),
    ("stage-unknown-mesh-key", "stage", ("#MESH", "min_element = 2"), "mesh.min_element",
     "unknown key 'min_element' (did you mean 'min_elements'?); allowed keys: element_length, min_elements"),
    ("stage-unknown-section-key", "stage", ("#SECTION", "EI_x = 1.0"), "sections.s.EI_x",
     "unknown key 'EI_x' (did you mean 'EI_z' or 'EI_y'?); allowed keys: EA, GJ, EI_y, EI_z, mass_per_length"),
    ("stage-unknown-beam-key", "stage", ("#BEAM", "element = 3"), "beams[0] (b).element",
     "unknown key 'element' (did you mean 'elements' or 'length'?)"),
    ("batch-unknown-top-key", "batch", ("#TOP", "metric = 1"), "metric",
     "unknown key 'metric' (did you mean 'metrics'?); allowed keys: name, description, scenario, set, parameters"),
    ("batch-unknown-metric-key", "batch", ("#METRIC", ", levl = 1.0"), "metrics.peak.levl",
     "unknown key 'levl' (did you mean 'level'?); allowed keys: variable, stat, time, level"),
    ("batch-unknown-block", "batch", ("#GRID", "[parameters.gird]"), "parameters.gird",
     "unknown block 'gird' (did you mean 'grid'?); allowed blocks: grid, zip, random"),
    # a name given twice (quoted and as a dotted key): was silently the last one in a batch
    ("batch-grid-name-twice", "batch", ('"sc.pitch0" = [0.0, 0.01]', '"sc.pitch0" = [0.0, 0.01]\nsc.pitch0 = [0.5]'),
     'parameters.grid."sc.pitch0"', "is given twice (once quoted, once as a dotted key)"),
    ("scenario-parameter-name-twice", "scenario", ("#FMU", '[fmus.parameters]\n"B1.x" = 1.0\nB1.x = 2.0'),
     "fmus[0].parameters.B1.x", "is given twice (once quoted, once as a dotted key)"),
    # wrong types: what was expected and what was given
    ("spacecraft-string-length", "spacecraft", ("length = 5.0", "length = 'five'"), "members[0] (B1).length",
     "must be a number, got string 'five'"),
    ("scenario-string-step", "scenario", ("step = 1.0", "step = 'one'"), "experiment.step",
     "must be a number, got string 'one'"),
    ("scenario-boolean-rate", "scenario", ("#FMU", "rate = true"), "fmus[0].rate",
     "must be an integer >= 1, got boolean true"),
    ("stage-string-ea", "stage", ("EA = 1e6", "EA = 'stiff'"), "sections.s.EA",
     "must be a number, got string 'stiff'"),
    ("stage-short-axis", "stage", ("axis = [1.0, 0.0, 0.0]", "axis = [1.0, 0.0]"), "beams[0] (b).axis",
     "must be an array of 3 finite numbers, got array [1.0, 0.0]"),
    ("stage-mass-inertia-short", "stage", ("#MASS", "inertia = [1.0, 1.0]"), "masses[0] (m).inertia",
     "must be an array of 6 finite numbers"),
    ("batch-metric-abs-string", "batch", ("#METRIC", ', abs = "yes"'), "metrics.peak.abs",
     "must be true or false, got string 'yes'"),
    ("batch-metric-unknown-stat", "batch", ('stat = "peak"', 'stat = "peek"'), "metrics.peak.stat",
     "must be one of min, max, peak"),
    # missing values
    ("spacecraft-missing-length", "spacecraft", ("length = 5.0", ""), "members[0] (B1).length",
     "missing required value"),
    ("scenario-missing-fmu-source", "scenario", ('fmu = "sfu"', ""), "fmus[0].fmu", "is required"),
    ("stage-missing-section-ea", "stage", ("EA = 1e6", ""), "sections.s.EA", "missing required value"),
    ("stage-missing-mass", "stage", ("mass = 10.0", ""), "masses[0] (m).mass", "missing required value"),
    ("batch-missing-scenario", "batch", ('scenario = "s.toml"', ""), "scenario", "is required"),
    # TOML syntax: the line
    ("stage-toml-syntax", "stage", ("[mesh]", "[mesh"), "line 2", "TOML syntax error"),
    ("scenario-toml-syntax", "scenario", ("[experiment]", "[experiment"), "line 2", "TOML syntax error"),
]


@pytest.mark.parametrize("kind, edit, key, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_each_kind_of_file_names_file_and_key(tmp_path, kind, edit, key, fragment):
    text, load = KINDS[kind]
    assert edit[0] in text, edit[0]
    p = tmp_path / f"{kind}.toml"
    p.write_text(text.replace(edit[0], edit[1], 1).replace("#METRIC ", "").replace("#METRIC", ""))
    with pytest.raises(ConfigError) as ei:
        load(p)
    hits = [q for q in ei.value.problems if q.key == key]
    assert hits, [str(q) for q in ei.value.problems]
    assert any(fragment in q.message for q in hits), [str(q) for q in hits]
    assert all(q.file == str(p) for q in hits)
    assert str(ei.value).startswith(f"{len(ei.value.problems)} problem")


@pytest.mark.parametrize("kind", list(KINDS))
def test_each_kind_of_file_loads_unedited(tmp_path, kind):
    text, load = KINDS[kind]
    p = tmp_path / f"{kind}.toml"
    p.write_text(text.replace("#METRIC ", "").replace("#METRIC", ""))
    assert load(p).name == ("batch" if kind == "batch" else "cat")      # a batch without a name: the file stem


@pytest.mark.parametrize("load, name", [(load_scenario, "scenario"), (load_stage_model, "stage"),
                                        (load_batch, "batch"), (load_spacecraft, "spacecraft")])
def test_a_missing_file_is_named(tmp_path, load, name):
    p = tmp_path / "nowhere.toml"
    with pytest.raises(ConfigError) as ei:
        load(p)
    (q,) = ei.value.problems
    assert q.file == str(p) and f"no {name} file" in q.message and "not found" in q.message


@pytest.mark.parametrize("load, kind, near", [(load_spacecraft, "spacecraft", "sfu"),
                                              (load_stage_model, "stage", "pmc")])
def test_a_bad_builtin_name_is_resolved_by_the_one_resolver(load, kind, near):
    with pytest.raises(ConfigError) as ei:
        load(near[:-1] + "x")
    msg = str(ei.value)
    assert f"unknown built-in {kind} '{near[:-1]}x' (and no file of that name)" in msg
    assert f"(did you mean '{near}'?)" in msg and f"built-in {kind}" in msg
