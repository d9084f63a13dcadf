"""Nothing silent at load and validate time: duplicate YAML keys, values that look like a
unit mistake, an output interval below the time step, what each wall is, the plugins'
options, and a schema that stays granflow's own with other plugins installed."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from granflow.cli import app, schema_text
from granflow.interfaces import PluginConfig, Wall
from granflow.io.plausibility import (
    output_cadence,
    unusual_material_values,
    unusual_values,
)
from granflow.io.study import StudyError, load_study, parse_yaml, validate_data
from granflow_boundaries.outlet import OutletPlaneWall
from granflow_boundaries.sector import SectorWall
from granflow_walls import BoxWall, ConeWall, CylinderWall, MeshWall, PlaneWall

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
STUDIES = ROOT / "studies"
TWO_SPHERE = STUDIES / "two_sphere_impact.yaml"

def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


# --------------------------------------------------------------------------- duplicate keys


def test_a_key_given_twice_is_refused_with_both_lines(tmp_path):
    text = TWO_SPHERE.read_text()
    first = next(i for i, line in enumerate(text.splitlines(), 1) if line.startswith("run:"))
    study = tmp_path / "twice.yaml"
    study.write_text(text + "run:\n  dt: 1.0e-7\n  steps: 3\n")
    again = len(text.splitlines()) + 1
    with pytest.raises(StudyError) as err:
        load_study(study)
    assert f"line {again}: key 'run' appears again (first at line {first})" in str(err.value)


@pytest.mark.parametrize("text, line, key, first", [
    ("name: x\nmaterials:\n  glass:\n    density: 2500.0\n    density: 2.5\n", 5,
     "density", 4),
    ("name: x\nmaterials:\n  glass: {density: 2500.0, density: 2.5}\n", 3, "density", 3),
    ("name: x\nwalls:\n  - type: plane\n    name: a\n    name: b\n", 5, "name", 4),
    ("a: 1\n1: 2\n1.0: 3\n", 3, "1.0", 2),  # equal keys as Python sees them
])
def test_duplicates_in_nested_mappings(text, line, key, first):
    with pytest.raises(StudyError) as err:
        parse_yaml(text, "s.yaml")
    shown = key if key[0].isdigit() else repr(key)
    assert f"line {line}: key {shown} appears again (first at line {first})" in str(err.value)


def test_a_merge_key_may_be_overridden():
    """YAML's ``<<: *anchor`` then a key of its own is an override, not a duplicate."""
    data = parse_yaml("base: &b {density: 2500.0, poissons_ratio: 0.2}\n"
                      "glass:\n  <<: *b\n  density: 2600.0\n", "s.yaml")
    assert data["glass"] == {"density": 2600.0, "poissons_ratio": 0.2}


def test_overrides_may_repeat_a_path():
    loaded = load_study(TWO_SPHERE, ["run.steps=5", "run.duration=null", "run.steps=7"])
    assert loaded.model.run.steps == 7


def test_duplicate_key_is_a_user_error_in_the_cli(tmp_path):
    study = tmp_path / "twice.yaml"
    study.write_text(TWO_SPHERE.read_text() + "seed: 3\nseed: 4\n")
    result = invoke("validate", study)
    assert result.exit_code == 2
    assert "key 'seed' appears again" in result.stderr
    assert "Traceback" not in result.stderr


# --------------------------------------------------------------------------- unit mistakes


@pytest.fixture
def study_data() -> dict:
    return yaml.safe_load(TWO_SPHERE.read_text())


def test_every_committed_study_is_free_of_unit_warnings():
    """The ranges must not flag real materials: every study of studies/ loads silently."""
    paths = sorted(STUDIES.rglob("*.yaml"))
    assert len(paths) > 10
    for path in paths:
        assert load_study(path).warnings == [], path


@pytest.mark.parametrize("field, value, words", [
    ("density", 2.5, ["materials.glass.density", "2.5 kg/m^3", "g/cm^3", "2500 kg/m^3"]),
    ("density", 9.0e4, ["materials.glass.density", "9e+04 kg/m^3", "osmium"]),
    ("youngs_modulus", 70.0, ["materials.glass.youngs_modulus", "70 Pa", "GPa",
                              "7e+10 Pa"]),
    ("youngs_modulus", 5.0e13, ["materials.glass.youngs_modulus", "diamond"]),
])
def test_material_values_outside_any_granular_material_warn(study_data, field, value,
                                                            words):
    study_data["materials"]["glass"][field] = value
    lines = unusual_material_values(validate_data(study_data))
    assert len(lines) == 1, lines
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert "accept_unusual" in lines[0]


@pytest.mark.parametrize("field, value", [("density", 100.0), ("density", 22590.0),
                                          ("youngs_modulus", 1.0e5),
                                          ("youngs_modulus", 1.05e12)])
def test_real_materials_at_the_edges_do_not_warn(study_data, field, value):
    """Polymer foam-like 100 kg/m^3, osmium, a reduced 1e5 Pa, diamond."""
    study_data["materials"]["glass"][field] = value
    assert unusual_material_values(validate_data(study_data)) == []


def test_friction_angle_in_degrees_warns(study_data):
    study_data["interactions"][1]["friction"] = 30.0
    lines = unusual_material_values(validate_data(study_data))
    assert len(lines) == 1 and "interactions[1].friction" in lines[0]
    assert "degrees" in lines[0] and "0.5774" in lines[0]


def test_accept_unusual_silences_the_path_and_below(study_data):
    study_data["materials"]["glass"]["density"] = 2.5
    study_data["materials"]["steel"]["youngs_modulus"] = 210.0
    study_data["accept_unusual"] = ["materials.glass.density"]
    lines = unusual_material_values(validate_data(study_data))
    assert len(lines) == 1 and "materials.steel.youngs_modulus" in lines[0]
    study_data["accept_unusual"] = ["materials.glass", "materials.steel"]
    assert unusual_material_values(validate_data(study_data)) == []


def test_accept_unusual_entries_must_name_something(study_data):
    study_data["accept_unusual"] = ["materials.glas.density", "particles[0].radius",
                                    "particles[3].radius"]
    with pytest.raises(StudyError) as err:
        validate_data(study_data)
    text = str(err.value)
    assert "accept_unusual[0]: 'materials.glas.density' names no entry" in text
    assert "materials.glas does not exist" in text
    assert "accept_unusual[1]" not in text  # the radius of an existing insertion
    assert "accept_unusual[2]" in text and "particles[3] does not exist" in text


def test_radii_outside_any_granular_particle_warn(study_data):
    model = validate_data(study_data)
    lines = unusual_values(model, {"particles[0]": np.full(4, 5.0),
                                   "particles[1]": [0.001, 0.002],
                                   "operations[0]": [1e-9, 0.001]})
    assert len(lines) == 2, lines
    assert "particles[0].radius" in lines[0] and "4 of 4 radii" in lines[0]
    assert "5 m" in lines[0] and "in mm it would be 0.005 m" in lines[0]
    assert "operations[0].radius" in lines[1] and "1e-09 m" in lines[1]
    assert unusual_values(model, np.array([0.01, 0.01])) == []  # a bare array
    assert "particles.radius" in unusual_values(model, np.array([2.0]))[0]
    study_data["accept_unusual"] = ["particles[0].radius"]
    lines = unusual_values(validate_data(study_data), {"particles[0]": [5.0],
                                                       "particles[1]": [5.0]})
    assert len(lines) == 1 and "particles[1].radius" in lines[0]


def test_the_cli_prints_unit_warnings_before_the_build_fails(tmp_path, study_data):
    """A density in g/cm^3 makes the Rayleigh time ~30x shorter: the time step is refused,
    and the warning that explains why comes first."""
    study_data["materials"]["glass"]["density"] = 2.8
    study_data["run"]["dt"] = 5.0e-7
    study_data["output"]["every"] = 1.0e-6
    study = tmp_path / "gcm3.yaml"
    study.write_text(yaml.safe_dump(study_data, sort_keys=False))
    result = invoke("validate", study)
    assert result.exit_code == 2, result.stdout
    warn = result.stderr.index("materials.glass.density: 2.8 kg/m^3")
    assert warn < result.stderr.index("error:")
    study_data["accept_unusual"] = ["materials.glass.density"]
    study.write_text(yaml.safe_dump(study_data, sort_keys=False))
    assert "materials.glass.density" not in invoke("validate", study).stderr


# --------------------------------------------------------------------------- output cadence


def test_output_every_below_dt_is_refused_at_load(study_data):
    study_data["output"]["every"] = 1.0e-8  # dt is 1e-7
    with pytest.raises(StudyError) as err:
        validate_data(study_data)
    text = str(err.value)
    assert "output.every: 1e-08 s is shorter than the time step 1e-07 s" in text
    assert "every_steps: 1" in text
    study_data["output"]["every"] = 1.0e-7  # one frame a step, as asked: fine
    validate_data(study_data)


def test_output_every_and_every_steps_together_are_refused(study_data):
    study_data["output"]["every_steps"] = 10
    with pytest.raises(StudyError, match="give one of every .* and every_steps"):
        validate_data(study_data)


def test_output_every_below_a_rayleigh_fraction_dt_is_refused_at_setup(study_data):
    study_data["run"] = {"dt_rayleigh_fraction": 0.1, "steps": 100}
    study_data["output"]["every"] = 1.0e-9
    model = validate_data(study_data)  # dt unknown until the particles are built
    with pytest.raises(StudyError, match="output.every: 1e-09 s is shorter than the time "
                                         "step 1.293e-06 s"):
        output_cadence(model, dt=1.293e-6, total_steps=100, output_every=1, n_particles=2)


def test_a_costly_cadence_warns_with_frames_per_second_and_size(study_data):
    study_data["output"] = {"path": "x.nc", "every_steps": 1}
    model = validate_data(study_data)
    lines = output_cadence(model, dt=1e-6, total_steps=100_000, output_every=1,
                           n_particles=20_000)
    assert len(lines) == 1, lines
    # 100,001 frames of 20,000 particles x 72 bytes = 144 GB; ~0.046 s a frame against
    # ~2.3 ms a step
    assert "output.every_steps: a frame every 1 step(s)" in lines[0]
    assert "100,001 frames, 1e+06 per simulated second" in lines[0]
    assert "144 GB" in lines[0] and "writing them takes about 4600 s" in lines[0]
    # the same run writing every 1000 steps: 101 frames, 145 MB, nothing to say
    assert output_cadence(model, 1e-6, 100_000, 1000, 20_000) == []
    # a few frames are cheap whatever their cadence (101 of them: ~5 s)
    assert output_cadence(model, 1e-6, 100, 1, 20_000) == []


def test_the_two_sphere_study_writes_a_frame_every_step():
    """1,001 frames of 2 spheres: ~16 s of writing for 0.1 s of stepping (measured: 166 s
    against 2.7 s over 10,000 steps)."""
    model = load_study(TWO_SPHERE).model
    lines = output_cadence(model, dt=1e-7, total_steps=1000, output_every=1, n_particles=2)
    assert len(lines) == 1 and "output.every: a frame every 1 step(s)" in lines[0]


def test_output_every_longer_than_the_run_warns(study_data):
    study_data["output"]["every"] = 1.0  # the run lasts 1e-4 s
    lines = output_cadence(validate_data(study_data), 1e-7, 1000, 10_000_000, 2)
    assert len(lines) == 1 and "longer than the run (0.0001 s)" in lines[0]


# --------------------------------------------------------------------------- walls


def _wall(cls, tmp_path: Path = Path("."), **config) -> Wall:
    config.setdefault("name", "w")
    config.setdefault("material", "steel")
    return cls(cls.Config(type=cls.Config.model_fields["type"].default, **config), tmp_path)


def test_a_swapped_cone_says_it_narrows():
    hopper = dict(axis_point=(0, 0, 0), axis=(0, 0, 1), length_min=0.0, length_max=0.3)
    right = _wall(ConeWall, name="hopper", radius_min=0.05, radius_max=0.2, **hopper)
    swapped = _wall(ConeWall, name="hopper", radius_min=0.2, radius_max=0.05, **hopper)
    assert right.describe() == (
        "wall 'hopper' (cone, material steel): axis z (at x = 0, y = 0) from z = 0 to "
        "z = 0.3 m, radius 0.05 m at z = 0 -> 0.2 m at z = 0.3 (widens towards +z), open "
        "ends; particles inside (and on the outside: particles that pass around an open "
        "end are pushed off it)")
    assert "radius 0.2 m at z = 0 -> 0.05 m at z = 0.3 (narrows towards +z)" in (
        swapped.describe())


def test_an_axis_pointing_down_counts_in_world_coordinates():
    cone = _wall(ConeWall, axis_point=(0.1, 0, 1.0), axis=(0, 0, -1), length_min=0.0,
                 length_max=0.4, radius_min=0.3, radius_max=0.1, bottom=True)
    text = cone.describe()
    assert "axis z (at x = 0.1, y = 0) from z = 1 to z = 0.6 m" in text
    # radius 0.3 at z = 1 down to 0.1 at z = 0.6: it widens going up
    assert "radius 0.3 m at z = 1 -> 0.1 m at z = 0.6 (widens towards +z)" in text
    assert "cap at z = 1" in text


def test_cylinder_box_plane_descriptions():
    cyl = _wall(CylinderWall, axis_point=(0, 0, 0), axis=(0.6, 0, 0.8), radius=0.05)
    assert "axis along (0.6, 0, 0.8) through (0, 0, 0)" in cyl.describe()
    # infinite: no end to pass around, so nothing is said of the outside
    assert cyl.describe().endswith("infinite, radius 0.05 m, open ends; particles inside")
    box = _wall(BoxWall, lower=(0, 0, 0), upper=(0.2, 0.1, 0.5), open_top=True)
    assert box.describe().endswith(
        ": x from 0 to 0.2, y from 0 to 0.1, z from 0 to 0.5 m (0.2 x 0.1 x 0.5 m), open at "
        "the top (+z; particles that leave over the rim meet the outside); particles "
        "inside")
    roof = _wall(PlaneWall, point=(0, 0, 2.0), normal=(0, 0, -3))
    assert roof.describe().endswith("normal (0, 0, -1); particles on the side the normal "
                                    "points to (z < 2)")


def test_mesh_outlet_and_sector_descriptions(tmp_path):
    stl = tmp_path / "tri.stl"
    stl.write_text("solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n"
                   "   vertex 300 0 0\n   vertex 0 200 0\n  endloop\n endfacet\nendsolid t\n")
    mesh = _wall(MeshWall, tmp_path, path="tri.stl")
    # an STL in mm read as m shows as 300 m across
    assert "1 triangles from 'tri.stl' (scale 1), x from 0 to 300, y from 0 to 200, z from 0 "\
           "to 0 m (300 x 200 x 0 m); two-sided" in mesh.describe()
    plate = _wall(OutletPlaneWall, point=(0, 0, 0), normal=(0, 0, 1), openings=[
        {"name": "hole", "shape": "circle", "center": (0.1, 0), "radius": 0.02,
         "open": True}])
    assert "openings: 'hole' circle of radius 0.02 m at (u, v) = (0.1, 0), open" in (
        plate.describe())
    sector = _wall(SectorWall, angle=30.0, start_angle=90.0)
    text = sector.describe()
    assert "azimuth 90 deg (towards (0, 1, 0)) and 120 deg (towards (-0.5, 0.866025, 0))" \
        in text
    assert "particles between them" in text


def test_the_base_wall_describes_its_bounds():
    class Slab(Wall):
        class Config(PluginConfig):
            type: Literal["slab"] = "slab"
            name: str
            material: str

        def detect(self, n, pos, radius, contacts):
            return contacts.count

        def move(self, displacement, rotation=None, origin=None):
            pass

        def bounds(self):
            return np.zeros(3), np.array([1.0, 2.0, 0.5])

    slab = Slab(Slab.Config(name="slab", material="steel"), Path("."))
    assert slab.describe() == ("wall 'slab' (slab, material steel): bounds x from 0 to 1, "
                               "y from 0 to 2, z from 0 to 0.5 m")


def test_validate_prints_one_line_per_wall():
    result = invoke("validate", STUDIES / "boundaries" / "sector_cold_model.yaml")
    assert result.exit_code == 0, result.stderr
    walls = [line for line in result.stdout.splitlines() if line.startswith("wall '")]
    assert len(walls) == 6
    assert walls[0].startswith("wall 'cuts' (sector, material cut):")
    assert any("(narrows towards +z)" in line for line in walls)


# --------------------------------------------------------------------------- plugins


def test_plugins_lists_a_summary_per_plugin():
    result = invoke("plugins")
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["name", "kind", "distribution", "version", "summary"]
    cone = next(line for line in lines if line.startswith("cone "))
    assert cone.endswith("inner surface of a frustum (hopper, shaft), optional end caps")


def test_plugins_name_shows_every_option():
    result = invoke("plugins", "cone")
    assert result.exit_code == 0, result.stderr
    out = result.stdout
    assert out.startswith("cone (wall) from granflow")
    assert "inner surface of a frustum" in out
    for name in ConeWall.Config.model_fields:
        assert f"  {name}: " in out, name
    assert "  radius_min: float (required)  [m]\n      inner radius at length_min [m]" in out
    assert "  bottom: bool = False\n" in out


def test_plugins_name_indents_nested_models():
    out = invoke("plugins", "random_fill").stdout
    lines = out.splitlines()
    region = next(i for i, line in enumerate(lines) if line.startswith("  region: "))
    assert "BoxRegion | CylinderRegion | SphereRegion" in lines[region]
    below = lines[region + 1: region + 40]
    assert any(line.startswith("      CylinderRegion") for line in below)
    assert any(line.startswith("        z_max: float (required)  [m]") for line in below)


def test_plugins_unknown_name_lists_the_names():
    result = invoke("plugins", "conee")
    assert result.exit_code == 2
    assert "no plugin named 'conee'; plugins: " in result.stderr
    assert "cone" in result.stderr and "random_fill" in result.stderr


# --------------------------------------------------------------------------- schema


def test_schema_knows_accept_unusual():
    schema = json.loads(schema_text())
    assert schema["properties"]["accept_unusual"]["type"] == "array"
    assert "materials.glass.density" in schema["properties"]["accept_unusual"]["description"]


def test_schema_all_needs_a_file(tmp_path):
    result = invoke("schema", "--all")
    assert result.exit_code == 2
    assert "--all needs -o FILE" in result.stderr
    out = tmp_path / "all.json"
    assert invoke("schema", "--all", "-o", out).exit_code == 0
    assert out.read_text() == schema_text(all_plugins=True)


def test_schema_stays_granflows_own_with_a_third_party_plugin(granflow_with_plugin,
                                                              tmp_path):
    """A user with the example law installed runs ``granflow schema`` in a checkout: the
    file it writes is the committed one; ``--all`` has the law."""
    proc = granflow_with_plugin("plugins", cwd=tmp_path)
    assert "example_linear_elastic" in proc.stdout  # installed and loaded
    proc = granflow_with_plugin("schema", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    written = (tmp_path / "schemas" / "study.schema.json").read_text()
    assert written == (ROOT / "schemas" / "study.schema.json").read_text()
    assert "example_linear_elastic" not in written
    proc = granflow_with_plugin("schema", "--all", "-o", tmp_path / "all.json")
    assert proc.returncode == 0, proc.stderr
    assert '"const": "example_linear_elastic"' in (tmp_path / "all.json").read_text()
