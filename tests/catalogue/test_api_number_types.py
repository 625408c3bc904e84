"""Catalogue (issue 9): the Python API's description classes take numbers only, as the TOML reader
does (config.schema.is_real): a string that looks like a number, a boolean, a NaN or an integer
beyond the float range is a clear error naming the field, not a value float() would convert."""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.config import ConfigError
from flexfmu.config.model import CentralBody, Member

BEAM = dict(name="B", parent="Bc", type="beam", length=10.0, mass_per_length=2.0, axis=(1, 0, 0),
            normal=(0, 0, 1))

BAD = [
    ("position-string", lambda: Member(**BEAM, position=("0.5", 0.0, 0.0)), "position", "3 finite numbers"),
    ("position-bool", lambda: Member(**BEAM, position=(0.5, True, 0.0)), "position", "3 finite numbers"),
    ("mass-string", lambda: CentralBody("50", (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)), "mass", "must be a finite number"),
    ("mass-bool", lambda: CentralBody(True, (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)), "mass", "must be a finite number"),
    ("mass-huge-int", lambda: CentralBody(10 ** 400, (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)), "mass",
     "must be a finite number"),
    ("cm-nan", lambda: CentralBody(50.0, (1.0, 1.0, 1.0, 0.0, 0.0, 0.0), cm=(0.0, math.nan, 0.0)), "cm",
     "3 finite numbers"),
    ("inertia-string", lambda: CentralBody(50.0, ("1", 1.0, 1.0, 0.0, 0.0, 0.0)), "inertia", "6 finite numbers"),
]


@pytest.mark.parametrize("make,key,fragment", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_api_refuses_what_is_no_number(make, key, fragment):
    with pytest.raises(ConfigError) as err:
        make()
    probs = err.value.problems
    assert [p.key for p in probs] == [key] and fragment in probs[0].message, [str(p) for p in probs]


def test_numpy_scalars_are_numbers():
    body = CentralBody(np.float64(50.0), (np.float32(1.0), 1.0, 1.0, 0.0, 0.0, np.int64(0)), cm=(0, 0, np.float64(0.1)))
    assert body.mass == 50.0
    assert Member(**BEAM, position=(np.float64(0.5), 0, 0)).position[0] == 0.5
