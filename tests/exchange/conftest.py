"""Fixtures of the model-exchange tests (issue 13): the session's FMUs plus the controller,
and the hand-written OSP-style SSP (helpers in exchange_helpers.py)."""
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # exchange_helpers

from exchange_helpers import DATA, controller_start, write_ssp  # noqa: E402


@pytest.fixture(scope="session")
def ssp_fmus(fmu_dir):
    """orbit, sfu (the session's, tests/conftest.py) and the controller FMU, built once into the
    session's FMU folder as `flexfmu run` would."""
    from flexfmu.cosim.run import resolve_fmu

    return {"orbit": fmu_dir / "orbit.fmu", "sfu": fmu_dir / "sfu.fmu",
            "controller": resolve_fmu("controller", Path("."), fmu_dir, kind="python")}     # as orbit and sfu


@pytest.fixture
def osp_style_ssp(tmp_path, ssp_fmus):
    """The hand-written OSP-style SSP of data/osp_style.ssd, its kp_x given in N.m/deg."""
    kp_rad = controller_start(ssp_fmus, "kp_x")
    text = (DATA / "osp_style.ssd").read_text().replace("KP_X_PER_DEG", repr(kp_rad * math.pi / 180))
    return write_ssp(tmp_path / "osp_style.ssp", text, ssp_fmus,
                     {"resources/orbit.ssv": (DATA / "orbit.ssv").read_text()})
