# The example of the README's "Looking at results": a coke layer (12 mm spheres) under
# an ore layer (8 mm), poured at once into a steel cylinder (radius 60 mm, flat bottom)
# and settled for 0.5 s; the void fraction per 10 mm slab is recorded at every frame.
# Moduli are reduced to 10 MPa as usual in DEM (dt: 10 % of the Rayleigh time).
#   granflow run studies/looking_at_results/two_layer_bed.yaml -o out/two_layer_bed.nc
#   granflow plot out/two_layer_bed.nc
#   granflow export vtk out/two_layer_bed.nc
#   granflow view out/two_layer_bed.nc
name: two-layer-bed
seed: 7
materials:
  coke: {density: 1050.0, youngs_modulus: 1.0e7, poissons_ratio: 0.22}
  ore: {density: 3950.0, youngs_modulus: 1.0e7, poissons_ratio: 0.24}
  steel: {density: 7800.0, youngs_modulus: 2.0e11, poissons_ratio: 0.3}
interaction_defaults: {restitution: 0.4, friction: 0.5}
contact: {type: hertz_mindlin}
particles:
  - type: random_fill
    material: coke
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.054, z_min: 0.0, z_max: 0.18}
    size: {kind: constant, diameter: 0.012}
    count: 450
  - type: random_fill
    material: ore
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.056, z_min: 0.18, z_max: 0.32}
    size: {kind: constant, diameter: 0.008}
    count: 900
walls:
  - {type: cylinder, name: shell, material: steel, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.06, length_min: 0.0, length_max: 0.35, bottom: true}
analyses:
  - type: void_fraction_profile
    region: {lower: [-0.04, -0.04, 0.0], upper: [0.04, 0.04, 0.2]}
    thickness: 0.01
    per_material: true
    name: void_fraction
gravity: [0.0, 0.0, -9.81]
run:
  dt_rayleigh_fraction: 0.1
  duration: 0.5
output:
  path: two_layer_bed.nc
  every: 0.025
