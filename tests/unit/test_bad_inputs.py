"""A catalogue of bad inputs across every scenario kind and the `stress` command.

Each is refused with exit status 2 and one line naming the key or the path, without a traceback
and before anything is written (the result directory does not exist afterwards). The inputs are
what new users and hostile testers typed; each could have been accepted (a run with nonsense or
a crash) before this catalogue existed.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from poromech.cli import main

GOOD_FIT_DATA = "time_s,settlement_m\n0,0\n100,0.001\n1000,0.002\n"

# (name, command line after `poromech`, text that the one error line must contain)
RUN_CASES = [
    # the scenario file itself
    ("binary scenario", ["run", "/bin/ls"], "not UTF-8 text"),
    ("not TOML", ["run", "{tmp}/not.toml"], "not valid TOML"),
    ("no kind", ["run", "{tmp}/nokind.toml"], "kind: missing required key"),
    ("unknown kind", ["run", "{tmp}/badkind.toml"], "unknown kind"),
    ("no such scenario", ["run", "{tmp}/absent.toml"], "no such file"),
    ("huge scenario", ["run", "{tmp}/huge.toml"], "not a scenario file"),
    # overrides
    ("override without =", ["run", "terzaghi", "--set", "load.stress"], "expected dotted.key=value"),
    ("override into a value", ["run", "terzaghi", "--set", "load.stress.x=1"], "is a value, not a table"),
    ("misspelt key", ["run", "terzaghi", "--set", "load.stres=1"], "load.stres: unknown key"),
    # terzaghi
    ("boolean as a number", ["run", "terzaghi", "--set", "load.stress=true"], "load.stress = True"),
    ("string as a number", ["run", "terzaghi", "--set", 'load.stress="5"'], "load.stress = '5'"),
    ("NaN load", ["run", "terzaghi", "--set", "load.stress=nan"], "finite number"),
    ("infinite load", ["run", "terzaghi", "--set", "load.stress=inf"], "finite number"),
    ("negative load", ["run", "terzaghi", "--set", "load.stress=-1"], "load.stress = -1"),
    ("vanishing modulus", ["run", "terzaghi", "--set", "soil.constrained_modulus=1e-300"], "admissible magnitude"),
    ("zero height", ["run", "terzaghi", "--set", "column.height=0"], "column.height = 0"),
    ("NaN in a list", ["run", "terzaghi", "--set", "output.isochrone_time_factors=[0.1, nan]"], "isochrone_time_factors[1]"),
    ("unordered times", ["run", "terzaghi", "--set", "output.isochrone_time_factors=[0.2, 0.1]"], "increase strictly"),
    ("fractional count", ["run", "terzaghi", "--set", "output.time_steps=2.5"], "output.time_steps = 2.5"),
    ("absurd count", ["run", "terzaghi", "--set", "output.time_steps=1000000000000"], "largest admissible count"),
    ("start after end", ["run", "terzaghi", "--set", "output.time_factor_start=3"], "time_factor_start"),
    ("unknown choice", ["run", "terzaghi", "--set", 'column.drainage="both"'], "column.drainage = 'both'"),
    ("output too large for memory", ["run", "terzaghi", "--set", "output.points=900000000"], "output.points: the run would need"),
    # consolidation-fit: data files
    ("data file not data", ["run", "{tmp}/fit.toml", "--set", 'data.file="/etc/passwd"'], "not a CSV file"),
    ("data file traversal", ["run", "{tmp}/fit.toml", "--set", 'data.file="../../../../../../etc/passwd"'], "not a CSV file"),
    ("data file missing", ["run", "{tmp}/fit.toml", "--set", 'data.file="nothing.csv"'], "data file not found"),
    ("data file binary", ["run", "{tmp}/fit.toml", "--set", 'data.file="/bin/ls"'], "not UTF-8 text"),
    ("one data row", ["run", "{tmp}/fit.toml", "--set", 'data.file="one_row.csv"'], "at least 3 needed"),
    ("NaN in the data", ["run", "{tmp}/fit.toml", "--set", 'data.file="nan_row.csv"'], "not a finite number"),
    ("missing data column", ["run", "{tmp}/fit.toml", "--set", 'data.time_column="t"'], "missing column t"),
    ("negative times", ["run", "{tmp}/fit.toml", "--set", 'data.file="negative_time.csv"'], "must not be negative"),
    # pd-compression
    ("PD grid too fine", ["run", "pd-compression-coarse", "--set", "specimen.spacing=1e-5"], "specimen.spacing: the run would need"),
    ("PD horizon below spacing", ["run", "pd-compression-coarse", "--set", "specimen.horizon=0.004"], "horizon"),
    ("no load steps", ["run", "pd-compression-coarse", "--set", "loading.steps=0"], "loading.steps = 0"),
    ("axial strain too large", ["run", "pd-compression-coarse", "--set", "loading.final_axial_strain=0.9"], "final_axial_strain"),
    ("Poisson ratio 0.5", ["run", "pd-compression-coarse", "--set", "material.poisson_ratio=0.5"], "material.poisson_ratio"),
    ("negative suction", ["run", "pd-compression-coarse", "--set", "initial.suction=-1"], "initial.suction = -1"),
    ("unordered snapshots", ["run", "pd-compression-coarse", "--set", "output.snapshot_strains=[0.05, 0.03]"], "increase strictly"),
    ("unknown influence", ["run", "pd-compression-coarse", "--set", 'numerics.influence="cubic"'], "numerics.influence"),
    ("unknown material", ["run", "pd-compression-coarse", "--set", 'material.model="von-mises"'], "material"),
    ("sweep of no key", ["run", "pd-compression-coarse", "--set", 'sweep.key="nothing.here"', "--set", "sweep.values=[1]"],
     "study key 'nothing.here': no table 'nothing'"),
    ("sweep of a bad value", ["run", "pd-compression-coarse", "--set", 'sweep.key="specimen.spacing"', "--set", "sweep.values=[-1.0]"], "study case"),
    ("zero permeability", ["run", "pd-coupled-compression", "--set", "coupling.permeability=0"], "coupling.permeability = 0"),
    ("NaN imperfection", ["run", "pd-compression-coarse", "--set", "imperfection.center=[0.05, 0.1]", "--set", "imperfection.radius=nan",
                          "--set", "imperfection.preconsolidation_factor=0.5"], "imperfection.radius"),
    # pd-consolidation
    ("NaN time factor", ["run", "pd-consolidation", "--set", "time_factors=[nan]"], "time_factors[0]"),
    ("negative time factor", ["run", "pd-consolidation", "--set", "time_factors=[-0.1]"], "must be positive"),
    ("negative permeability", ["run", "pd-consolidation", "--set", "fluid.permeability=-1e-12"], "fluid.permeability"),
    ("not whole cells", ["run", "pd-consolidation", "--set", "column.spacing=0.003"], "whole number"),
    ("growth too fast", ["run", "pd-consolidation", "--set", "numerics.growth=5"], "numerics.growth = 5"),
    ("PD column too fine", ["run", "pd-consolidation", "--set", "column.spacing=1e-5"], "column.spacing: the run would need"),
    # pd-unsaturated-flow
    ("no output times", ["run", "pd-unsaturated-drainage", "--set", "times=[]"], "times"),
    ("van Genuchten n = 1", ["run", "pd-unsaturated-drainage", "--set", "soil.n=1.0"], "soil.n = 1.0"),
    ("flow grid too fine", ["run", "pd-unsaturated-drainage", "--set", "column.spacing=1e-5"], "column.spacing: the run would need"),
    # pd-desiccation
    ("negative evaporation", ["run", "pd-desiccation-cracking", "--set", "drying.evaporation_rate=-1e-7"], "drying.evaporation_rate = -1e-07"),
    ("layer thinner than 3 cells", ["run", "pd-desiccation-cracking", "--set", "layer.thickness=0.002"], "fewer than 3 cells"),
    ("layer not whole cells", ["run", "pd-desiccation-cracking", "--set", "layer.length=0.0805"], "whole number"),
    ("layer grid too fine", ["run", "pd-desiccation-cracking", "--set", "layer.spacing=1e-6"], "layer.spacing: the run would need"),
    # mpm
    # problem
    ("negative horizon factor", ["run", "strip-footing", "--set", "discretization.horizon_factor=-3"], "horizon_factor"),
    ("unknown region in a condition", ["run", "strip-footing", "--set",
                                       'conditions=[{type = "displacement", region = "top", y = 0.0}]'], "region 'top'"),
    ("unsafe expression", ["run", "strip-footing", "--set",
                           'conditions=[{type = "displacement", region = "base", y = "__import__(1)"}]'], "conditions[0].y"),
    ("missing mesh", ["run", "strip-footing", "--set", 'bodies=[{name = "g", mesh = "nowhere.msh", material = "clay"}]'],
     "mesh file not found"),
    ("a union of itself", ["run", "strip-footing", "--set", 'regions={a = {union = ["b"]}, b = {union = ["a"]}}'],
     "contains itself"),
    ("K0 beyond the yield surface", ["run", "strip-footing", "--set",
                                     'conditions=[{type = "geostatic", acceleration = [0.0, -9.81], surface = 0.0, k0 = 0.5}]'],
     "beyond the yield surface"),
    ("an initial stress by MPM", ["run", "strip-footing", "--set", "initial={confining_pressure = 1e4, porosity = 0.4}"],
     "method = 'pd' only"),
    ("MPM grid too fine", ["run", "mpm-wave", "--set", "grid.spacing=1e-5"], "grid.spacing"),
    ("MPM run too long", ["run", "mpm-consolidation", "--set", "fluid.permeability=1e-20"], "point updates"),
    ("unstable time step", ["run", "mpm-wave", "--set", "numerics.time_step=1.0"], "exceeds the stable step"),
    ("Biot below porosity", ["run", "mpm-wave", "--set", "fluid.biot_coefficient=0.1"], "biot_coefficient"),
    ("probe below the column", ["run", "mpm-wave", "--set", "column.probe_depths=[1.0, 9.0]"], "probe_depths"),
    ("negative ramp", ["run", "mpm-consolidation", "--set", "load.ramp_time=-1"], "load.ramp_time = -1"),
    ("too many points per cell", ["run", "mpm-consolidation", "--set", "grid.points_per_cell=9"], "grid.points_per_cell = 9"),
    ("plate too slow", ["run", "mpm-compression", "--set", "plates.plate_velocity=1e-14", "--set", "sweep.values=[0.05]"],
     "time steps"),
    ("imperfection outside", ["run", "mpm-compression-strain-softening", "--set", "sweep.values=[0.05]", "--set", "imperfection.center=[5.0, 5.0]",
                              "--set", "imperfection.size=0.1", "--set", "imperfection.plastic_strain=0.1"], "imperfection"),
    ("MPM panel not whole cells", ["run", "mpm-compression", "--set", "sweep.values=[0.03]"], "study case"),
    # dem
    ("no discs", ["run", "dem-oedometer", "--set", "packing.small_count=0", "--set", "packing.large_count=0"], "at least 2"),
    ("negative seed", ["run", "dem-oedometer", "--set", "packing.seed=-1"], "packing.seed = -1"),
    ("damping 1", ["run", "dem-oedometer", "--set", "contact.damping=1.0"], "contact.damping = 1.0"),
    ("too few rows to fit", ["run", "dem-oedometer", "--set", "loading.record_every=2000"], "at least 6 are needed"),
    ("too many discs", ["run", "dem-oedometer", "--set", "packing.small_count=900000000"], "packing.small_count: the run would need"),
    ("one fluid cell", ["run", "dem-consolidation", "--set", "fluid.cells=1"], "fluid.cells = 1"),
    ("fluid step beyond a contact's period", ["run", "dem-consolidation", "--set", "fluid.update_every=40"],
     "fluid.update_every = 40"),
    # lsdem
    ("LS node spacing beyond the grain", ["run", "lsdem-oedometer", "--set", "level_set.node_spacing=0.005", "--set",
                                          "sweep.values=[0.005]"], "exceeds a disc's smallest semi-axis"),
    ("LS grid too coarse", ["run", "lsdem-oedometer", "--set", "level_set.grid_spacing=0.003"], "does not resolve a disc"),
    ("LS 2-D and 3-D grains", ["run", "lsdem-oedometer", "--set",
                               'packing.grains=[{shape = "disc", count = 3, diameter = 0.01}, {shape = "sphere", count = 3, diameter = 0.01}]'],
     "mix 2-D"),
    ("LS ellipse without axes", ["run", "lsdem-oedometer", "--set", 'packing.grains=[{shape = "ellipse", count = 3}]'],
     "needs semi_axes"),
    ("LS missing mesh", ["run", "lsdem-oedometer", "--set", 'packing.grains=[{shape = "mesh", count = 3, file = "absent.stl"}]'],
     "file not found"),
    ("LS unknown node contacts", ["run", "lsdem-oedometer", "--set", 'level_set.node_contacts="some"'], "level_set.node_contacts"),
    # image-gem
    ("negative pixel size", ["run", "image-gem-closed-loop", "--set", "synthetic.pixel_size=-1e-4"], "synthetic.pixel_size = -0.0001"),
    ("photographs at decreasing steps", ["run", "image-gem-closed-loop", "--set", "synthetic.image_steps=[3000, 1000]"],
     "positive and increasing step numbers"),
    ("incompressible rods in plane strain", ["run", "image-gem-closed-loop", "--set", "gem.plane=\"strain\"", "--set",
                                             'grains.classes=[{name = "rod", young_modulus = 2e7, poisson_ratio = 0.5}]'],
     "possible only with gem.plane"),
    ("rods in no grain class", ["run", "image-gem-closed-loop", "--set",
                                'grains.classes=[{name = "rod", max_diameter = 0.01, young_modulus = 2e7, poisson_ratio = 0.49}]'],
     "synthetic.packing.large_diameter = 0.02 m falls in no grains.classes entry"),
    # gem
    ("GEM particles not data", ["run", "{tmp}/gem.toml"], "not a CSV file"),
    ("GEM two sources", ["run", "{tmp}/gem.toml", "--set", 'files.particles="particles.csv"', "--set",
                         "closed_loop.axial_strain=0.05"], "exactly one of [files] or [closed_loop]"),
    ("GEM fractional particle id", ["run", "{tmp}/gem.toml", "--set", 'files.particles="fractional_particles.csv"'],
     "not a whole number"),
    ("GEM contact of an unknown particle", ["run", "{tmp}/gem.toml", "--set", 'files.particles="particles.csv"',
                                            "--set", 'files.contacts="far_contacts.csv"'], "does not have"),
    ("GEM dense system too large", ["run", "gem-closed-loop", "--set", "closed_loop.packing.small_count=1000000"],
     "closed_loop.packing.small_count: the run would need"),
    # material-point
    ("friction angle 95", ["run", "drucker-prager-softening", "--set", "material.friction_angle=95"], "material.friction_angle"),
    ("OCR below 1", ["run", "mcc-drained-oc", "--set", "initial.overconsolidation_ratio=0.5"], "overconsolidation_ratio"),
    # result directories
    ("out under a file", ["run", "terzaghi", "--out", "{tmp}/afile/sub"], "afile"),
    ("out on a read-only file system", ["run", "terzaghi", "--out", "/proc/poromech-out"], "/proc/poromech-out"),
    ("out in a foreign directory", ["run", "terzaghi", "--out", "{tmp}/foreign"], "not a poromech result directory"),
    ("resume without a run", ["run", "--resume", "{tmp}/foreign"], "no scenario.toml"),
    ("resume with --set", ["run", "--resume", "{tmp}/unfinished", "--set", "load.stress=1"], "--set is not allowed"),
    ("resume without checkpoints", ["run", "--resume", "{tmp}/unfinished"], "no checkpoints to resume from"),
]

STRESS_CASES = [
    ("contacts not data", ["stress", "/etc/passwd", "--volume", "1"], "not a CSV file"),
    ("contacts binary", ["stress", "/bin/ls", "--volume", "1"], "not UTF-8 text"),
    ("no contacts", ["stress", "{tmp}/empty.csv", "--volume", "1"], "0 data rows"),
    ("wall contacts only", ["stress", "{tmp}/walls.csv", "--volume", "1"], "no contacts between particles"),
    ("fractional ids", ["stress", "{tmp}/fractional.csv", "--volume", "1"], "not a whole number"),
    ("missing force column", ["stress", "{tmp}/noforce.csv", "--volume", "1"], "missing column"),
    ("NaN force", ["stress", "{tmp}/nanforce.csv", "--volume", "1"], "not a finite number"),
    ("NaN pressure", ["stress", "{tmp}/contacts.csv", "--volume", "1", "--pressure", "nan"], "--pressure"),
    ("infinite volume", ["stress", "{tmp}/contacts.csv", "--volume", "inf"], "--volume"),
    ("zero volume", ["stress", "{tmp}/contacts.csv", "--volume", "0"], "--volume"),
    ("zero direction", ["stress", "{tmp}/contacts.csv", "--volume", "1", "--loading-direction", "0,0"], "--loading-direction"),
    ("3-D direction, 2-D contacts", ["stress", "{tmp}/contacts.csv", "--volume", "1", "--loading-direction", "0,0,1"], "2-D"),
    ("direction not numbers", ["stress", "{tmp}/contacts.csv", "--volume", "1", "--loading-direction", "up"], "--loading-direction"),
    ("no such contacts", ["stress", "{tmp}/absent.csv", "--volume", "1"], "no such file"),
    ("stress out under a file", ["stress", "{tmp}/contacts.csv", "--volume", "1", "--out", "{tmp}/afile/sub"], "afile"),
]

CONTACTS_HEADER = "particle_a,particle_b,xa_m,ya_m,xb_m,yb_m,xc_m,yc_m,fx_N,fy_N\n"


@pytest.fixture
def workspace(tmp_path, monkeypatch):
    """Input files for the catalogue; the working directory is a fresh folder."""
    make_workspace(tmp_path)
    monkeypatch.chdir(tmp_path / "cwd")
    return tmp_path


def make_workspace(tmp_path: Path) -> None:
    """The catalogue's input files in ``tmp_path`` and an empty working folder ``cwd``."""
    (tmp_path / "not.toml").write_text("kind = terzaghi [\n")
    (tmp_path / "nokind.toml").write_text("[load]\nstress = 1.0\n")
    (tmp_path / "badkind.toml").write_text('kind = "fem"\n')
    (tmp_path / "huge.toml").write_text("# " + "x" * 1_100_000 + "\n")
    (tmp_path / "data.csv").write_text(GOOD_FIT_DATA)
    (tmp_path / "one_row.csv").write_text("time_s,settlement_m\n100,0.001\n")
    (tmp_path / "nan_row.csv").write_text("time_s,settlement_m\n0,0\n100,nan\n1000,0.002\n")
    (tmp_path / "negative_time.csv").write_text("time_s,settlement_m\n-5,0\n100,0.001\n1000,0.002\n")
    (tmp_path / "fit.toml").write_text(
        'kind = "consolidation-fit"\n[data]\nfile = "data.csv"\nsettlement_column = "settlement_m"\n'
        "[column]\nheight = 0.06\n[load]\nstress = 2.0e4\n")
    (tmp_path / "empty.csv").write_text(CONTACTS_HEADER)
    (tmp_path / "contacts.csv").write_text(CONTACTS_HEADER + "0,1,0,0,1,0,0.5,0,1,0\n")
    (tmp_path / "walls.csv").write_text(CONTACTS_HEADER + "0,-1,0,0,0,-1,0,-1,0,1\n")
    (tmp_path / "fractional.csv").write_text(CONTACTS_HEADER + "0.5,1,0,0,1,0,0.5,0,1,0\n")
    (tmp_path / "nanforce.csv").write_text(CONTACTS_HEADER + "0,1,0,0,1,0,0.5,0,nan,0\n")
    (tmp_path / "noforce.csv").write_text("particle_a,particle_b,xa_m,ya_m,xb_m,yb_m,xc_m,yc_m,fx_N\n0,1,0,0,1,0,0.5,0,1\n")
    particles = "id,x_m,y_m,area_m2,young_modulus_Pa,poisson_ratio\n"
    (tmp_path / "particles.csv").write_text(particles + "0,0,0,1e-4,1e7,0.3\n1,1,0,1e-4,1e7,0.3\n")
    (tmp_path / "fractional_particles.csv").write_text(particles + "0,0,0,1e-4,1e7,0.3\n1.5,1,0,1e-4,1e7,0.3\n")
    (tmp_path / "strains.csv").write_text("id,exx,eyy,exy\n0,1e-4,0,0\n1,1e-4,0,0\n")
    (tmp_path / "far_contacts.csv").write_text(CONTACTS_HEADER + "0,7,0,0,1,0,0.5,0,1,0\n")
    (tmp_path / "gem.toml").write_text('kind = "gem"\n[files]\nparticles = "/etc/passwd"\ncontacts = "contacts.csv"\n'
                                       'strains = "strains.csv"\nlength = 0.01\n')
    (tmp_path / "afile").write_text("a file, not a folder\n")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("someone's files\n")
    unfinished = tmp_path / "unfinished"
    unfinished.mkdir()
    (unfinished / "scenario.toml").write_text(
        'kind = "terzaghi"\n[column]\nheight = 1.0\n[soil]\nconstrained_modulus = 1e7\n'
        "consolidation_coefficient = 1e-6\n[load]\nstress = 1e5\n")
    (tmp_path / "cwd").mkdir()


def _listing(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.mark.parametrize("name, argv, expected", RUN_CASES + STRESS_CASES, ids=[c[0] for c in RUN_CASES + STRESS_CASES])
def test_bad_input_is_refused_before_work(workspace, capsys, name, argv, expected):
    argv = [a.replace("{tmp}", str(workspace)) for a in argv]
    if argv[0] == "run" and "--out" not in argv and "--resume" not in argv:
        argv += ["--out", str(workspace / "out")]
    if argv[0] == "stress" and "--out" not in argv:
        argv += ["--out", str(workspace / "out")]
    before = _listing(workspace)
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("poromech: error: ") and expected in lines[0], err
    assert "Traceback" not in err
    assert _listing(workspace) == before, "files were written"
    assert "root:" not in err  # nothing of /etc/passwd is echoed


def test_catalogue_covers_every_kind_and_is_large():
    from poromech.scenarios.loader import KINDS, example_path
    import tomllib

    kinds = set()
    for _, argv, _ in RUN_CASES:
        source = argv[1]
        path = example_path(source)
        if path is not None:
            kinds.add(tomllib.loads(path.read_text())["kind"])
        elif source.endswith("fit.toml"):
            kinds.add("consolidation-fit")
        elif source.endswith("gem.toml"):
            kinds.add("gem")
        elif "terzaghi" in source or "unfinished" in argv[-1]:
            kinds.add("terzaghi")
    assert kinds == set(KINDS)
    assert len(RUN_CASES) + len(STRESS_CASES) >= 60
