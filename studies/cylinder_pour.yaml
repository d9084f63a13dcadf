# 4000 coke-like spheres poured into a steel cylinder (radius 80 mm) with a flat bottom.
# Diameters are normal, mean 10 mm, standard deviation 5 % of the mean, truncated at
# +-25 % of the mean (7.5-12.5 mm). They start at rest, randomly placed (solid fraction
# 0.25) in a cylinder region above the bottom, fall and settle into a bed (at a solid
# fraction of 0.6 their volume would fill 0.17 m of the cylinder).
#
# Coke: particle density ~1050 kg/m^3. Its Young's modulus (GPa in reality) is reduced
# to 10 MPa as usual in DEM, which sets a time step of 10 % of the Rayleigh time,
# 2.3e-5 s [claim: cylinder_pour.dt]. Hertz gives an overlap of 8 % of the radius for
# the largest grain hitting the bottom at 3 m/s [claim: cylinder_pour.overlap], inside
# the guard's 20 %.
# Rolling friction stands in for the angular shape of coke lumps.
#
# 34,847 steps of 4000 spheres [claim: cylinder_pour.steps]: granflow run
# studies/cylinder_pour.yaml
name: cylinder-pour
seed: 2024
materials:
  coke: {density: 1050.0, youngs_modulus: 1.0e7, poissons_ratio: 0.22}
  steel: {density: 7800.0, youngs_modulus: 2.0e11, poissons_ratio: 0.3}
interactions:
  - {materials: [coke, coke], restitution: 0.4, friction: 0.6, rolling_friction: 0.1}
  - {materials: [coke, steel], restitution: 0.5, friction: 0.4, rolling_friction: 0.05}
contact: {type: hertz_mindlin}
rolling: {type: constant_torque}
particles:
  - type: random_fill
    material: coke
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.0775, z_min: 0.0, z_max: 0.45}
    size: {kind: normal, of: diameter, mean: 0.010, std: 0.0005, cap: 0.25}
    count: 4000
walls:
  - {type: cylinder, name: cylinder, material: steel, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.08, length_min: 0.0, length_max: 0.5, bottom: true}
gravity: [0.0, 0.0, -9.81]
run:
  dt_rayleigh_fraction: 0.1
  duration: 0.8
output:
  path: cylinder_pour.nc
  every: 0.01
