"""Helpers of the model-exchange tests (issue 13): paths, the controller's start values, and
SSP files assembled from the hand-written documents in data/ (a module of its own: conftest
modules of several folders share the name ``conftest``)."""
import zipfile
from pathlib import Path

DATA = Path(__file__).parent / "data"
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def controller_start(fmus, name):
    """The start value of the controller FMU's variable ``name``."""
    from fmpy import read_model_description

    md = read_model_description(str(fmus["controller"]))
    return float(next(v.start for v in md.modelVariables if v.name == name))


def write_ssp(path, ssd_text, fmus, extra=None):
    """An .ssp at ``path``: SystemStructure.ssd, the three FMUs under resources/ and ``extra``
    members (name -> text)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd_text)
        for stem in ("orbit", "sfu", "controller"):
            z.write(fmus[stem], f"resources/{stem}.fmu")
        for name, text in (extra or {}).items():
            z.writestr(name, text)
    return path
