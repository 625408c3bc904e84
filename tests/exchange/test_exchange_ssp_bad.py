"""Issue 13, catalogue of bad and foreign SSP input (in the style of tests/catalogue): each case
edits the hand-written OSP-style SSD (data/osp_style.ssd) and asserts the outcome class:
an SspError whose problem names the document, the line and the element, with a message
fragment; or "legal", with what has no effect on the run named in the warnings."""
import math
import re
import zipfile

import pytest

from exchange_helpers import DATA, controller_start, write_ssp
from flexfmu.ssp.reader import SspError, open_ssp

SYS_END = "    </ssd:Connections>\n"
CONN_PITCH = '<ssd:Connection startElement="sc" startConnector="pitch" endElement="ctrl" endConnector="pitch">'
CONN = '<ssd:Connection startElement="sc" startConnector="roll" endElement="ctrl" endConnector="roll"/>'


def _after(anchor, snippet):
    return lambda t: t.replace(anchor, anchor + snippet, 1)


def _sub(old, new):
    return lambda t: t.replace(old, new, 1)


BAD = [  # id, edit of the SSD text, marker of the line the problem names, message fragment
    ("signal-dictionary", _after(SYS_END, '    <ssd:SignalDictionaries><ssd:SignalDictionary name="d" '
                                          'source="resources/d.ssb"/></ssd:SignalDictionaries>\n'),
     "<ssd:SignalDictionaries>", "<ssd:SignalDictionaries>: signal dictionaries are not supported"),
    ("sub-system", _after("    <ssd:Elements>\n", '      <ssd:System name="inner"/>\n'),
     '<ssd:System name="inner"', "<ssd:System>: sub-systems (a System inside Elements) are not supported"),
    ("parameter-mapping", _sub('<ssd:ParameterBinding source="resources/orbit.ssv"/>',
                               '<ssd:ParameterBinding source="resources/orbit.ssv"><ssd:ParameterMapping '
                               'source="resources/m.ssm"/></ssd:ParameterBinding>'),
     "<ssd:ParameterMapping", "<ssd:ParameterMapping>: parameter mappings are not supported"),
    ("enumerations", _after("  </ssd:System>\n", '  <ssd:Enumerations><ssc:Enumeration name="e"><ssc:Item '
                                                 'name="a" value="1"/></ssc:Enumeration></ssd:Enumerations>\n'),
     "<ssd:Enumerations>", "<ssd:Enumerations>: enumerations are not supported"),
    ("mapping-transformation", _sub(CONN, CONN[:-2] + '><ssc:IntegerMappingTransformation><ssc:MapEntry source="1" '
                                          'target="2"/></ssc:IntegerMappingTransformation></ssd:Connection>'),
     "IntegerMappingTransformation", "mapping transformations are not supported"),
    ("system-connectors", _after('<ssd:System name="sfu-pd" description="SFU, orbit and PD controller">\n',
                                 '    <ssd:Connectors><ssd:Connector name="u" kind="input"/></ssd:Connectors>\n'),
     '<ssd:Connectors><ssd:Connector name="u"', "connectors of the system itself are not supported"),
    ("start-time", _sub('startTime="0.0" stopTime="60.0"', 'startTime="5.0" stopTime="60.0"'),
     'startTime="5.0"', "startTime = 5.0 s: flexfmu runs start at 0 s"),
    ("component-type", _sub('<ssd:Component name="orbit" source', '<ssd:Component name="orbit" '
                                                                  'type="application/x-ssp-package" source'),
     '<ssd:Component name="orbit"', "component type 'application/x-ssp-package' is not supported"),
    ("model-exchange", _sub('<ssd:Component name="sc" source', '<ssd:Component name="sc" '
                                                              'implementation="ModelExchange" source'),
     '<ssd:Component name="sc"', "implementation ModelExchange is not supported"),
    ("dotted-component-name", _sub('<ssd:Component name="sc" source', '<ssd:Component name="s.c" source'),
     '<ssd:Component name="s.c"', "component name 's.c' must be an identifier without dots"),
    ("unknown-element", _sub(CONN, 'startElement="sc" startConnector="roll" endElement="ctl" endConnector="roll"/>'
                             .join(['<ssd:Connection ', ''])),
     'endElement="ctl"', "endElement 'ctl': no component of that name"),
    ("unknown-connector-variable", _sub(CONN, CONN.replace('endConnector="roll"', 'endConnector="rol"')),
     'endConnector="rol"', "endConnector 'rol': component ctrl has no such variable"),
    ("wrong-direction", _sub(CONN, '<ssd:Connection startElement="sc" startConnector="theta_dot" '
                                   'endElement="ctrl" endConnector="roll"/>'),
     'startConnector="theta_dot" endElement="ctrl"', "startConnector sc.theta_dot is an input"),
    ("connector-not-in-fmu", _after('<ssd:Connector name="yaw" kind="input"><ssc:Real unit="rad"/></ssd:Connector>',
                                    '<ssd:Connector name="gain" kind="input"><ssc:Real/></ssd:Connector>'),
     '<ssd:Connector name="gain"', "component ctrl: its FMU has no variable 'gain'"),
    ("connector-unit-dimension", _sub('<ssd:Connector name="pitch" kind="input"><ssc:Real unit="deg"/>',
                                      '<ssd:Connector name="pitch" kind="input"><ssc:Real unit="rad/s"/>'),
     '<ssd:Connector name="pitch" kind="input"><ssc:Real unit="rad/s"/>',
     "unit 'rad/s' (s^-1 rad) cannot be converted to 'rad' (rad) (the FMU's unit)"),
    ("fmu-unit-dimension", lambda t: _sub(CONN_PITCH, CONN_PITCH.replace('startConnector="pitch"',
                                                                         'startConnector="pitch_rate"'))(
        t.replace('<ssd:Connector name="pitch" kind="input"><ssc:Real unit="deg"/></ssd:Connector>', '')
         .replace('<ssd:Connector name="pitch_rate" kind="output"><ssc:Real unit="rad/s"/></ssd:Connector>', '')),
     'startConnector="pitch_rate" endElement="ctrl" endConnector="pitch"',
     "sc.pitch_rate -> ctrl.pitch: unit 'rad/s' (s^-1 rad) cannot be converted to 'rad' (rad)"),
    ("undefined-unit", _sub('<ssd:Connector name="roll" kind="input"><ssc:Real unit="rad"/>',
                            '<ssd:Connector name="roll" kind="input"><ssc:Real unit="grad"/>'),
     '<ssd:Connector name="roll" kind="input"><ssc:Real unit="grad"/>', "unit 'grad' is not defined"),
    ("unknown-parameter", _sub('<ssv:Parameter name="law">', '<ssv:Parameter name="lawz">'),
     '<ssv:Parameter name="lawz">', "parameter 'lawz' of component ctrl: its FMU has no variable of that name"),
    ("parameter-type", _sub('<ssv:Integer value="1"/>', '<ssv:Boolean value="true"/>'),
     '<ssv:Boolean value="true"/>', "parameter ctrl.law: a Boolean value for an Integer variable"),
    ("parameter-unit-dimension", _sub('unit="N.m/deg"/>', 'unit="N.m"/>'),
     'unit="N.m"/></ssv:Parameter>', "parameter ctrl.kp_x: unit 'N.m' (kg m^2 s^-2) cannot be converted to 'N.m/rad'"),
    ("no-step", _sub('<osp:FixedStepMaster description="FixedStepAlgorithm" stepSize="1.0"/>', ''),
     None, "no communication step: SSP 1.0 has no element for it"),
    ("no-stop-time", _sub(' stopTime="60.0"', ''), None, "<ssd:DefaultExperiment>: no stopTime"),
    ("missing-ssv", _sub('source="resources/orbit.ssv"', 'source="resources/orbit2.ssv"'),
     'source="resources/orbit2.ssv"', "source 'resources/orbit2.ssv': no such file in the SSP"),
    ("absolute-source", _sub('source="resources/sfu.fmu"', 'source="http://example.org/sfu.fmu"'),
     'source="http://example.org/sfu.fmu"', "only files inside the SSP (relative paths) are supported"),
    ("schema-invalid", _sub(CONN, CONN.replace(' startConnector="roll"', '')), None,
     "not valid against the SSP 1.0 schema: line"),
    ("xml-syntax", _sub("</ssd:Connections>", "</ssd:Connection>"), None, "XML syntax error"),
]


def _ssp(tmp_path, fmus, edit=lambda t: t, extra=None):
    text = (DATA / "osp_style.ssd").read_text()
    text = text.replace("KP_X_PER_DEG", repr(controller_start(fmus, "kp_x") * math.pi / 180))
    text = edit(text)
    members = {"resources/orbit.ssv": (DATA / "orbit.ssv").read_text(), **(extra or {})}
    return write_ssp(tmp_path / "bad.ssp", text, fmus, members), text


@pytest.mark.parametrize("edit,marker,fragment", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_ssp_is_refused_naming_element_and_line(tmp_path, ssp_fmus, edit, marker, fragment):
    path, text = _ssp(tmp_path, ssp_fmus, edit)
    assert text != (DATA / "osp_style.ssd").read_text()           # the edit applied
    with pytest.raises(SspError) as ei:
        with open_ssp(path):
            pass
    msg = str(ei.value)
    assert fragment in msg, msg
    assert str(path) in msg                                       # the file
    if marker is not None:
        line = next(i for i, ln in enumerate(text.splitlines(), 1) if marker in ln)
        assert re.search(rf"SystemStructure\.ssd line {line}: <", msg), msg


def test_not_a_zip_and_no_ssd(tmp_path):
    (tmp_path / "a.ssp").write_bytes(b"not a zip")
    with pytest.raises(SspError, match="not a readable SSP \\(zip\\) file"):
        with open_ssp(tmp_path / "a.ssp"):
            pass
    with zipfile.ZipFile(tmp_path / "b.ssp", "w") as z:
        z.writestr("System.ssd", "<x/>")
    with pytest.raises(SspError, match="the archive has no SystemStructure.ssd at its root \\(members: System.ssd\\)"):
        with open_ssp(tmp_path / "b.ssp"):
            pass
    with pytest.raises(SspError, match="no SSP file"):
        with open_ssp(tmp_path / "c.ssp"):
            pass


def test_no_step_is_legal_with_the_override(tmp_path, ssp_fmus):
    path, _ = _ssp(tmp_path, ssp_fmus, BAD[[c[0] for c in BAD].index("no-step")][1])
    with open_ssp(path, overrides=[("experiment.step", "0.5")]) as s:
        assert s.scenario.step == 0.5 and s.scenario.algorithm == "gauss-seidel"


def test_foreign_annotations_and_graphics_are_legal_and_noted(tmp_path, ssp_fmus):
    edit = _after('<ssd:Connector name="yaw_rate" kind="output"><ssc:Real unit="rad/s"/></ssd:Connector>\n'
                  '        </ssd:Connectors>\n', '        <ssd:ElementGeometry x1="0" y1="0" x2="1" y2="1"/>\n')
    path, text = _ssp(tmp_path, ssp_fmus, lambda t: edit(t).replace(
        "  </ssd:DefaultExperiment>\n", '  </ssd:DefaultExperiment>\n  <ssd:Annotations><ssc:Annotation '
        'type="com.example.tool"><x xmlns="urn:x"/></ssc:Annotation></ssd:Annotations>\n'))
    with open_ssp(path) as s:
        notes = "\n".join(s.notes)
    geo = next(i for i, ln in enumerate(text.splitlines(), 1) if "ElementGeometry" in ln)
    ann = next(i for i, ln in enumerate(text.splitlines(), 1) if "com.example.tool" in ln)
    assert f"line {geo}: <ssd:ElementGeometry> is graphical only" in notes
    assert f"line {ann}: annotation of type 'com.example.tool' has no effect on a flexfmu run" in notes
