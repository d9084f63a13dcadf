name: two-sphere-impact
seed: 1
materials:
  glass: {density: 2800.0, youngs_modulus: 4.8e10, poissons_ratio: 0.2}
  steel: {density: 7800.0, youngs_modulus: 2.1e11, poissons_ratio: 0.3}
interactions:
  - materials: [glass, glass]
    restitution: 0.5
    friction: 0.35
  - materials: [glass, steel]
    restitution: 0.5
    friction: 0.35
contact:
  type: hertz_mindlin
particles:
  - type: explicit
    material: glass
    radius: 0.01
    positions: [[0.0, 0.0, 0.05], [0.0201, 0.0, 0.05]]
    velocities: [[10.0, 0.0, 0.0], [-10.0, 0.0, 0.0]]
walls:
  - {type: plane, name: floor, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0], material: steel}
gravity: [0.0, 0.0, 0.0]
run:
  dt: 1.0e-7
  duration: 1.0e-4
output:
  path: two_sphere_impact.nc
  every: 1.0e-7
