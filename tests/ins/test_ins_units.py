"""Unit factors and physical constants of the aligners come from ``units.py`` / ``constants.py``
(and the colour-to-IEEE relation from the synthesizer), never hand-written in ``ins/``."""

from __future__ import annotations

import io
import math
import tokenize
from pathlib import Path

import pytest

import inertia_cli
from inertia_cli import constants
from inertia_cli.ins.earth import normal_gravity_m_s2

PKG = Path(inertia_cli.__file__).parent
SOURCES = sorted((PKG / "ins").glob("*.py")) + sorted((PKG / "report").glob("align_*.py"))


def _hand_written_factors(path: Path) -> list[str]:
    """Code tokens (not strings or comments) that spell a unit factor or an Earth constant."""
    toks = [t for t in tokenize.generate_tokens(io.StringIO(path.read_text()).readline)
            if t.type in (tokenize.NAME, tokenize.NUMBER, tokenize.OP)]
    bad = []
    for i, t in enumerate(toks):
        where = f"{path.name}:{t.start[0]}"
        if t.type == tokenize.NAME and t.string in ("radians", "degrees", "deg2rad", "rad2deg"):
            bad.append(f"{where} {t.string}()")
        if t.type != tokenize.NUMBER:
            continue
        v = float(t.string.rstrip("jJ"))
        near = {u.string for u in toks[max(0, i - 3):i + 4]}
        if v == 180 and "pi" in near:
            bad.append(f"{where} pi/180")
        if v == 3600 and near & {"/", "*"}:
            bad.append(f"{where} {t.string} (hour/arcsec factor)")
        if 9.7 < v < 9.9 or 7.2e-5 < v < 7.3e-5 or abs(v - 57.2957795) < 1e-3 or abs(v - 0.0174533) < 1e-6:
            bad.append(f"{where} {t.string}")
    return bad


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.name)
def test_no_hand_written_unit_factors(path: Path) -> None:
    assert _hand_written_factors(path) == []


def test_the_scan_finds_what_it_should(tmp_path) -> None:
    p = tmp_path / "x.py"
    p.write_text("import math\n_DEG = math.pi / 180.0\na = math.radians(3 / 3600)\ng = 9.80665\n"
                 "w = 7.292115e-5\nr = x * 57.29577951308232\ns = 'pi / 180 in a string is fine'\n")
    assert len(_hand_written_factors(p)) == 6


def test_normal_gravity_uses_the_wgs84_constants() -> None:
    # NIMA TR8350.2 table 3.4 / eq. (4-1): gamma_e 9.7803253359, gamma_p 9.8321849378 m/s^2
    assert normal_gravity_m_s2(0.0) == pytest.approx(constants.WGS84_GAMMA_E_M_S2, rel=1e-12)
    assert normal_gravity_m_s2(math.pi / 2) == pytest.approx(9.8321849378, rel=1e-9)
    assert normal_gravity_m_s2(-math.pi / 2) == normal_gravity_m_s2(math.pi / 2)


def test_white_information_limit_uses_the_synthesizer_relation() -> None:
    from inertia_cli.ins.scenario import NoiseSpec, Scenario
    from inertia_cli.ins.simulate import white_gyro_n
    from inertia_cli.noise.synth import color_coefficients

    sc = Scenario(noise=NoiseSpec(kind="color", color="white", level=3.0), sample_rate_hz=25.0)
    n = color_coefficients("white", 3.0 * sc.noise.gyro_level_rad_s, 25.0)["N"]
    assert white_gyro_n(sc) == n == pytest.approx(3.0 * sc.noise.gyro_level_rad_s / 5.0)
