"""The zonal constants are the EGM2008 tide-free coefficients of the shipped file (Canuto et al. 2018, Sec 4.2)."""

import math
from pathlib import Path

import pytest

from emcraft.symbolic import constants

GFC = Path(constants.__file__).with_name("data") / "egm2008_deg20.gfc"


def _cbar_n0():
    out = {}
    for line in GFC.read_text().splitlines():
        p = line.split()
        if p and p[0] == "gfc" and p[2] == "0":
            out[int(p[1])] = float(p[3].replace("d", "e").replace("D", "e"))
    return out


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_zonal_constants_are_egm2008(n):
    cbar = _cbar_n0()
    J = getattr(constants, f"J{n}_EARTH")
    assert J == pytest.approx(-math.sqrt(2 * n + 1) * cbar[n], rel=1e-15)


def test_published_egm2008_values():
    # Pavlis et al. (2012), EGM2008_to2190_TideFree: Cbar_20, Cbar_50
    cbar = _cbar_n0()
    assert cbar[2] == -0.484165143790815e-03 and cbar[5] == 0.686702913736681e-07
    assert max(cbar) == 20
