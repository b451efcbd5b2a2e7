"""The drying layer of :mod:`poromech.peridynamics.desiccation` against the closed form of a
layer restrained along its length: before it cracks, a layer whose suction varies only with
height has u_x = 0 and sigma_yy = 0, so its total stress along x is S_r s 2mu / (lambda + 2mu)
(tension) and its horizontal bonds carry the mechanical stretch S_r s / (2 (lambda + mu)); the
first bond breaks when that reaches the critical stretch. Then cracks that reach the top,
damage that never decreases, and the scenario's files."""

import json

import numpy as np
import pytest

from poromech.cli import main
from poromech.materials.elastic import moduli_from_young
from poromech.peridynamics.desiccation import dry, drying_layer
from poromech.peridynamics.model import pore_shift
from poromech.porous_media.retention import VanGenuchtenSoil

E, NU = 10e6, 0.3
K, G = moduli_from_young(E, NU)
LAMBDA = K - 2 * G / 3


@pytest.fixture(scope="module")
def dried():
    """3 cm by 12 mm, dx = 1 mm, the example's soil and evaporation, a uniform strength."""
    soil = VanGenuchtenSoil(100e3, 2.0, 0.5, 0.45, 1e-15)
    layer = drying_layer(0.03, 0.012, 0.001, soil, 1e-7, E, NU, 0.1, strength_scatter=0.0)
    return layer, dry(layer, [400.0, 3600.0], time_step_start=1.0, growth=1.1, time_step_max=50.0)


def test_before_it_cracks_the_layer_carries_the_restrained_shrinkage_stress(dried):
    """The total stress along x in the middle rows, away from the walls, against
    S_r s 2mu/(lambda + 2mu): within 3.5 % (measured 2.4-2.5 %; sigma_yy within 0.3 % of S_r s
    of zero). The walls' one-sided families (peridynamics' surface effect) stretch the layer
    along x by about 1.5e-5 against a vertical shrinkage of 9e-4, which is the difference.
    Within a horizon and a half of the base the fixed base's kink in u_y, which the nonlocal F
    smooths over a horizon, raises it more (by 17 % in the first row above it)."""
    layer, record = dried
    model = layer.problem.model
    t_before, _damage, suction, u = record.frames[0]
    assert record.broken_pairs[record.times.index(t_before)] == 0
    saturation = layer.soil.saturation(suction)
    shift = pore_shift(-suction, 0.0, saturation)
    ev = model.evaluate(u, np.zeros((model.size, 0)), shift)
    total_xx = ev.stress[:, 0] - shift
    pos = model.cloud.positions
    interior = ~layer.base & (np.abs(pos[:, 0] - 0.015) < 0.005) & (np.abs(pos[:, 1] - 0.0065) < 0.0012)
    expected = saturation * suction * 2 * G / (LAMBDA + 2 * G)
    assert np.all(expected[interior] > 0)
    assert np.max(np.abs(total_xx[interior] / expected[interior] - 1.0)) < 0.035
    total_yy = ev.stress[:, 1] - shift
    assert np.max(np.abs(total_yy[interior])) < 3e-3 * np.max(saturation * suction)


def test_the_bonds_carry_the_stretch_beyond_the_free_shrinkage_and_the_first_breaks_near_it(dried):
    """Before the first crack, the horizontal bonds of the top row in the middle carry the
    stretch beyond the free shrinkage S_r s / (2 (lambda + mu)) (within 3.5 %, as the stress:
    measured 2.5 %). The first bond breaks in the top row beside a wall, where the walls' end
    effect stretches the layer more, when the driest point's S_r s is 0.85-1 times the
    2 (lambda + mu) s_c of a uniform restrained layer (measured 0.94)."""
    layer, record = dried
    damage, model = layer.damage, layer.problem.model
    _t, _damage, suction, u = record.frames[0]
    saturation = layer.soil.saturation(suction)
    damage.set_free_strain(-saturation * suction / layer.shrinkage_modulus)
    beyond = damage.stretch_ratios(u) * damage.critical
    pos, fam = model.cloud.positions, model.families
    owners = fam.owners()
    top = np.isclose(pos[:, 1], pos[:, 1].max())
    middle = np.abs(pos[:, 0] - 0.015) < 0.005
    horizontal = top[owners] & top[fam.neighbors] & middle[owners] & middle[fam.neighbors]
    expected = (saturation * suction)[owners[horizontal]] / (2 * (LAMBDA + G))
    assert np.max(np.abs(beyond[horizontal] / expected - 1.0)) < 0.035
    threshold = 2 * (LAMBDA + G) * float(damage.critical.min())
    first = next(k for k, b in enumerate(record.broken_pairs) if b > 0)
    assert first > 0
    at_break = float(layer.soil.saturation(record.max_suction[first]) * record.max_suction[first])
    assert 0.85 < at_break / threshold < 1.0 + 1e-3


def test_the_layer_cracks_through_to_its_top_and_damage_never_decreases(dried):
    layer, record = dried
    assert record.surface_cracks[-1] >= 1
    assert all(np.all(b[1] >= a[1] - 1e-15) for a, b in zip(record.frames, record.frames[1:]))
    assert np.all(np.diff(record.broken_pairs) >= 0)
    assert record.mean_saturation[-1] < record.mean_saturation[0] < 1.0
    assert not np.any(layer.damage.damage()[layer.base] > 0.5)  # the base holds


def test_the_desiccation_scenario_writes_its_curves_cracks_figures_and_fields(tmp_path):
    out = tmp_path / "dry"
    args = ["run", "pd-desiccation-cracking", "--out", str(out), "--quiet", "--set", "layer.length=0.03",
            "--set", "layer.thickness=0.005", "--set", "drying.evaporation_rate=1e-6", "--set", "times=[100.0, 400.0]"]
    assert main(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["crack_count"] >= 1
    assert summary["crack_spacing_m"] == pytest.approx(0.03 / summary["crack_count"])
    assert 0.5 < summary["saturation_at_first_crack"] < 1.0
    for name in ("drying.csv", "cracks.csv", "figures/damage.png", "figures/drying.png", "fields/series.pvd"):
        assert (out / name).exists(), name
