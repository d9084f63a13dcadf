"""Bad input gets a clear error naming the field, the value and what is valid."""

from __future__ import annotations

import pytest

from granflow.engine.simulation import Simulation
from granflow.io.study import StudyError, load_study


def build(path, overrides=None):
    return Simulation.from_study(load_study(path, overrides or []))


def error_text(path, overrides=None) -> str:
    with pytest.raises(StudyError) as info:
        build(path, overrides)
    return str(info.value)


def test_example_is_valid(two_sphere_data, write_study):
    sim = build(write_study(two_sphere_data))
    assert sim.state.n == 2


def test_restitution_out_of_range(two_sphere_data, write_study):
    two_sphere_data["interactions"][0]["restitution"] = 1.7
    assert "interactions[0].restitution: 1.7 is not in (0, 1]" in error_text(
        write_study(two_sphere_data))


def test_negative_friction(two_sphere_data, write_study):
    two_sphere_data["interactions"][1]["friction"] = -0.1
    assert "interactions[1].friction: -0.1 is not >= 0" in error_text(
        write_study(two_sphere_data))


def test_unknown_contact_type_lists_valid_ones(two_sphere_data, write_study):
    two_sphere_data["contact"]["type"] = "hertz"
    text = error_text(write_study(two_sphere_data))
    assert "contact.type: 'hertz' is not a valid type" in text
    assert "hertz_mindlin" in text and "linear_spring_dashpot" in text


def test_unknown_wall_type(two_sphere_data, write_study):
    two_sphere_data["walls"][0]["type"] = "sphere"
    text = error_text(write_study(two_sphere_data))
    assert "walls[0].type: 'sphere' is not a valid type" in text and "plane" in text


def test_unknown_key_refused(two_sphere_data, write_study):
    two_sphere_data["run"]["dtt"] = 1e-7
    assert "run.dtt: unknown field (did you mean 'dt'?)" in error_text(
        write_study(two_sphere_data))


def test_unknown_key_names_the_nearest_valid_one_at_every_depth(two_sphere_data,
                                                               write_study):
    """A misspelt field names the nearest valid one of the model that holds it, through
    dict keys (a material's name), list indices and the plugin unions chosen by `type:`;
    a name near none lists what is valid there."""
    material = next(iter(two_sphere_data["materials"]))
    two_sphere_data["materials"][material]["densty"] = 2500.0
    two_sphere_data["walls"][0]["materiall"] = material
    two_sphere_data["contact"]["tangential_dampng"] = True
    two_sphere_data["run"]["energy_balanc"] = False
    two_sphere_data["zzz"] = 1
    text = error_text(write_study(two_sphere_data))
    assert f"materials.{material}.densty: unknown field (did you mean 'density'?)" in text
    assert "walls[0].materiall: unknown field (did you mean 'material'?)" in text
    assert ("contact.tangential_dampng: unknown field (did you mean "
            "'tangential_damping'?)") in text
    assert "run.energy_balanc: unknown field (did you mean 'energy_balance'?)" in text
    assert "zzz: unknown field; valid here: name, " in text and "particles" in text


def test_unknown_material_in_particles(two_sphere_data, write_study):
    two_sphere_data["particles"][0]["material"] = "sand"
    text = error_text(write_study(two_sphere_data))
    assert "particles[0]" in text and "'sand'" in text and "glass" in text


def test_unknown_material_in_walls(two_sphere_data, write_study):
    two_sphere_data["walls"][0]["material"] = "stell"
    text = error_text(write_study(two_sphere_data))
    assert "walls[0].material: 'stell' is not a defined material; defined: glass, steel" in text


def test_unknown_material_in_interactions(two_sphere_data, write_study):
    two_sphere_data["interactions"][0]["materials"] = ["glass", "gass"]
    assert "interactions[0].materials[1]: 'gass'" in error_text(write_study(two_sphere_data))


def test_zero_and_negative_radius(two_sphere_data, write_study):
    for value in (0.0, -0.01):
        two_sphere_data["particles"][0]["radius"] = value
        text = error_text(write_study(two_sphere_data))
        assert f"particles[0].radius: {value}" in text and "> 0" in text


def test_overlapping_explicit_particles(two_sphere_data, write_study):
    two_sphere_data["particles"][0]["positions"][1] = [0.015, 0.0, 0.05]
    text = error_text(write_study(two_sphere_data))
    assert "particles[0]" in text and "overlap" in text


def test_particle_outside_every_wall(two_sphere_data, write_study):
    two_sphere_data["particles"][0]["positions"][0] = [0.0, 0.0, -0.05]
    text = error_text(write_study(two_sphere_data))
    assert "outside wall 'floor'" in text and "particle 0" in text


def test_missing_csv_file(two_sphere_data, write_study):
    two_sphere_data["particles"] = [{"type": "csv", "path": "nowhere.csv", "material": "glass"}]
    text = error_text(write_study(two_sphere_data))
    assert "particles[0]" in text and "nowhere.csv" in text


def test_missing_stl_file(two_sphere_data, write_study):
    two_sphere_data["walls"].append(
        {"type": "mesh", "name": "chute", "path": "chute.stl", "material": "steel"})
    text = error_text(write_study(two_sphere_data))
    assert "walls[1]" in text and "chute.stl" in text


def test_malformed_yaml_reports_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nrun:\n  dt: [1.0\n  steps: 3\n")
    text = error_text(path)
    assert "malformed YAML" in text and "line" in text


def test_dt_above_stability_bound_is_refused(two_sphere_data, write_study):
    two_sphere_data["run"]["dt"] = 1e-4
    two_sphere_data["output"]["every"] = 1e-4  # not below dt, which is refused at load
    text = error_text(write_study(two_sphere_data))
    assert "run.dt" in text and "above the stability bound" in text
    assert "Rayleigh" in text


def test_missing_interaction_pair(two_sphere_data, write_study):
    del two_sphere_data["interactions"][1]
    text = error_text(write_study(two_sphere_data))
    assert "[glass, steel]" in text and "interaction_defaults" in text


def test_interaction_defaults_fill_missing_pairs(two_sphere_data, write_study):
    del two_sphere_data["interactions"][1]
    two_sphere_data["interaction_defaults"] = {"restitution": 0.4, "friction": 0.2}
    sim = build(write_study(two_sphere_data))
    g, s = sim.materials.index("glass"), sim.materials.index("steel")
    assert sim.materials.restitution[g, s] == 0.4
    assert sim.materials.restitution[g, g] == 0.5


def test_rolling_friction_without_rolling_law(two_sphere_data, write_study):
    two_sphere_data["interactions"][0]["rolling_friction"] = 0.05
    text = error_text(write_study(two_sphere_data))
    assert "rolling_friction" in text and "constant_torque" in text


def test_exactly_one_of_dt_and_fraction(two_sphere_data, write_study):
    two_sphere_data["run"]["dt_rayleigh_fraction"] = 0.1
    assert "exactly one of dt, dt_rayleigh_fraction" in error_text(write_study(two_sphere_data))


def test_set_overrides_a_field(two_sphere_data, write_study):
    path = write_study(two_sphere_data)
    sim = build(path, ["interactions[0].restitution=0.9", "run.steps=10", "run.duration=null"])
    assert sim.materials.restitution[0, 0] == 0.9
    assert sim.total_steps == 10
    with pytest.raises(StudyError, match="restitution: 1.5 is not in"):
        build(path, ["interactions.0.restitution=1.5"])
    with pytest.raises(StudyError, match="does not exist"):
        build(path, ["particles[3].radius=1"])
