"""Contact-force stress (seed 002 Eq. 16) against independent references."""

import numpy as np
import pytest

from poromech.granular.contact_stress import (
    Contacts,
    coordination_number,
    effective_stress,
    fabric_tensor,
    force_orientation,
    force_share_above_percentiles,
    particle_stresses,
    read_contacts_csv,
    total_stress,
)


def square_lattice(n=6, radius=0.5, compression=1.0):
    """An n x n square lattice of touching discs, each contact pushing with ``compression`` [N]:
    the exact stress is isotropic, -compression / (2 radius) per unit length in 2-D."""
    xs = np.arange(n) * 2 * radius
    centres = np.array([(x, y) for y in xs for x in xs])
    ids = np.arange(n * n).reshape(n, n)
    a, b = [], []
    for r in range(n):
        for c in range(n):
            if c + 1 < n:
                a.append(ids[r, c]); b.append(ids[r, c + 1])
            if r + 1 < n:
                a.append(ids[r, c]); b.append(ids[r + 1, c])
    a, b = np.array(a), np.array(b)
    branch = centres[b] - centres[a]
    unit = branch / np.linalg.norm(branch, axis=1)[:, None]
    force = -compression * unit  # on a by b: pushes a away from b
    contacts = Contacts(a, b, centres[a], centres[b], 0.5 * (centres[a] + centres[b]), force)
    return contacts, centres


def test_lattice_stress_is_the_exact_isotropic_value():
    n, radius, f = 6, 0.5, 3.0
    contacts, centres = square_lattice(n, radius, f)
    # each of the 2 n (n - 1) contacts stands for one half of a (2r x 2r) cell
    volume = n * (n - 1) * (2 * radius) ** 2
    sigma = effective_stress(contacts, volume)
    assert np.allclose(sigma, -f / (2 * radius) * np.eye(2))
    assert np.allclose(total_stress(sigma, 10.0), sigma - 10.0 * np.eye(2))


def test_random_forces_match_an_explicit_sum(rng):
    c = 50
    ca, cb = rng.normal(size=(c, 3)), rng.normal(size=(c, 3))
    contacts = Contacts(np.arange(c), np.arange(c) + c, ca, cb, 0.5 * (ca + cb), rng.normal(size=(c, 3)))
    expected = sum(0.5 * (np.outer(f, l) + np.outer(l, f)) for f, l in zip(contacts.force, cb - ca)) / 7.0
    assert np.allclose(effective_stress(contacts, 7.0), expected)


def test_wall_contacts_are_excluded_and_particle_stress_averages_back():
    contacts, centres = square_lattice(4, 0.5, 2.0)
    volumes = np.full(len(centres), np.pi * 0.25)
    sig = particle_stresses(contacts, centres, volumes)
    # volume-weighted mean of particle stresses = (1/V) sum sym(f x l) over the same contacts
    total = np.einsum("i,ijk->jk", volumes, sig)
    assert np.allclose(total, effective_stress(contacts, 1.0))
    with_p = particle_stresses(contacts, centres, volumes, pore_pressure=5.0)
    assert np.allclose(with_p, sig - 5.0 * np.eye(2))
    walled = Contacts(np.r_[contacts.particle_a, 0], np.r_[contacts.particle_b, -1],
                      np.r_[contacts.centroid_a, [[0, 0]]], np.r_[contacts.centroid_b, [[0, -1.0]]],
                      np.r_[contacts.point, [[0, -0.5]]], np.r_[contacts.force, [[0, 9.0]]])
    assert np.allclose(effective_stress(walled, 1.0), effective_stress(contacts, 1.0))


def test_fabric_coordination_and_statistics():
    contacts, centres = square_lattice(5)
    fabric = fabric_tensor(contacts)
    assert np.allclose(fabric, 0.5 * np.eye(2))
    assert coordination_number(contacts, len(centres)) == pytest.approx(2 * 40 / 25)
    angle, magnitude = force_orientation(contacts, (0.0, 1.0))
    assert set(np.round(angle, 9)) == {0.0, 90.0}
    p, share_c, share_f = force_share_above_percentiles(contacts)
    assert share_c[0] == 0.0 and share_f[0] == 0.0  # all forces equal: none above the minimum


def test_csv_round_trip(tmp_path):
    contacts, _ = square_lattice(3)
    path = tmp_path / "contacts.csv"
    header = "particle_a,particle_b,xa_m,ya_m,xb_m,yb_m,xc_m,yc_m,fx_N,fy_N"
    rows = np.column_stack([contacts.particle_a, contacts.particle_b, contacts.centroid_a, contacts.centroid_b,
                            contacts.point, contacts.force])
    np.savetxt(path, rows, delimiter=",", header=header, comments="")
    back = read_contacts_csv(path)
    assert np.allclose(effective_stress(back, 2.0), effective_stress(contacts, 2.0))
    bad = tmp_path / "bad.csv"
    bad.write_text("particle_a,particle_b,fx_N\n0,1,2\n")
    with pytest.raises(ValueError, match="missing columns"):
        read_contacts_csv(bad)


def test_stress_command(tmp_path, capsys):
    import json

    from poromech.cli import main

    contacts, _ = square_lattice(4, 0.5, 2.0)
    path = tmp_path / "contacts.csv"
    header = "particle_a,particle_b,xa_m,ya_m,xb_m,yb_m,xc_m,yc_m,fx_N,fy_N"
    rows = np.column_stack([contacts.particle_a, contacts.particle_b, contacts.centroid_a, contacts.centroid_b,
                            contacts.point, contacts.force])
    np.savetxt(path, rows, delimiter=",", header=header, comments="")
    out = tmp_path / "stress"
    assert main(["stress", str(path), "--volume", str(4 * 3 * 1.0), "--pressure", "1.5", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert np.allclose(summary["effective_stress_Pa"], -2.0 * np.eye(2))
    assert np.allclose(summary["total_stress_Pa"], -3.5 * np.eye(2))
    assert (out / "figures" / "force_share.png").exists()
    capsys.readouterr()
    assert main(["stress", str(tmp_path / "missing.csv"), "--volume", "1"]) == 2
    assert "missing.csv" in capsys.readouterr().err
