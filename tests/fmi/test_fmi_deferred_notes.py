"""A note the slave's constructor has for the log (here: the imported flexfmu differs from
the FMU's embedded copy) is logged at exitInitializationMode, not in the constructor:
pythonfmu 0.7 crashes in fmi2FreeInstance (PySlaveInstance::clearLogBuffer) when the
constructor logged and the instance is freed without being initialized."""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

SCRIPT = r"""
import sys
sys.path.insert(0, {helpers!r})
import flexfmu                                # imported first: the FMU's slave compares its copy with it
from fmi_helpers import Runner
r = Runner({fmu!r})
r.close()                                     # freed without initialization
r = Runner({fmu!r})
r.init()
print("NOTES:", [m for _, _, m in r.messages if "differs from this FMU's copy" in m])
r.close()
"""


def _with_foreign_manifest(src: Path, dst: Path) -> None:
    """A copy of the FMU whose manifest names one digest that no flexfmu has."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "resources/flexfmu_manifest.json":
                manifest = json.loads(data)
                first = sorted(manifest)[0]
                manifest[first] = "0" * 64
                data = json.dumps(manifest).encode()
            zout.writestr(item, data)


def test_a_constructor_note_is_logged_at_initialization_and_free_does_not_crash(fmus, tmp_path):
    fmu = tmp_path / "orbit-foreign.fmu"
    _with_foreign_manifest(fmus["orbit"], fmu)
    code = SCRIPT.format(helpers=str(Path(__file__).parent), fmu=str(fmu))
    for _ in range(3):                          # the crash was deterministic; three runs for good measure
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        notes = [ln for ln in r.stdout.splitlines() if ln.startswith("NOTES:")]
        assert notes and "differs from this FMU's copy" in notes[0], r.stdout
