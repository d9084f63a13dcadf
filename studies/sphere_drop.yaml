# A glass sphere dropped from 5 cm onto a steel plane: it bounces with the
# restitution asked for (each bounce height is e^2 of the one before).
name: sphere-drop
seed: 1
materials:
  glass: {density: 2500.0, youngs_modulus: 6.0e10, poissons_ratio: 0.23}
  steel: {density: 7800.0, youngs_modulus: 2.1e11, poissons_ratio: 0.3}
interactions:
  - materials: [glass, glass]
    restitution: 0.8
    friction: 0.3
  - materials: [glass, steel]
    restitution: 0.8
    friction: 0.3
contact:
  type: hertz_mindlin
particles:
  - type: explicit
    material: glass
    radius: 0.005
    positions: [[0.0, 0.0, 0.05]]
walls:
  - {type: plane, name: floor, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0], material: steel}
gravity: [0.0, 0.0, -9.81]
run:
  dt_rayleigh_fraction: 0.1
  duration: 0.3
output:
  path: sphere_drop.nc
  every: 1.0e-3
