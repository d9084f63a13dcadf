# Descending pellet-on-coke layer pair (Omorodion 2019, thesis section 6.1), FULL SCALE.
#
# The thesis set-up: a 0.3 m square domain 0.5 m high, 700 coke grains (20 mm, normal,
# std 5 %, capped at +-25 %) and 7500 pellets (5 mm) generated in two layers during the
# first 8 s, collapsed 8-15 s, then descended by the bottom plate at 0.06 m/s for
# 15-20 s. Materials of Table 2. Spherical coke (the thesis used four multi-sphere
# shapes). 1e6 steps [claim: steps.layer_descent_full] of ~8200 particles; the reduced variant is
# layer_descent.yaml.
name: layer-descent-full
seed: 61
materials:
  pellet: {density: 4400.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  coke: {density: 1500.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  wall: {density: 7800.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
interactions:
  - {materials: [pellet, pellet], restitution: 0.55, friction: 0.04, rolling_friction: 0.05}
  - {materials: [pellet, coke], restitution: 0.5, friction: 0.5, rolling_friction: 0.05}
  - {materials: [pellet, wall], restitution: 0.5, friction: 1.0, rolling_friction: 0.01}
  - {materials: [coke, coke], restitution: 0.55, friction: 0.92, rolling_friction: 0.05}
  - {materials: [coke, wall], restitution: 0.5, friction: 1.0, rolling_friction: 0.15}
contact: {type: hertz_mindlin}
rolling: {type: constant_torque}
particles:
  - {type: explicit, material: pellet, radius: 0.0025, positions: [[0.15, 0.15, 0.0025]]}
walls:
  - {type: plane, name: x_lo, material: wall, point: [0.0, 0.0, 0.0], normal: [1.0, 0.0, 0.0]}
  - {type: plane, name: x_hi, material: wall, point: [0.3, 0.0, 0.0], normal: [-1.0, 0.0, 0.0]}
  - {type: plane, name: y_lo, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 1.0, 0.0]}
  - {type: plane, name: y_hi, material: wall, point: [0.0, 0.3, 0.0], normal: [0.0, -1.0, 0.0]}
  - {type: plane, name: bottom, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0]}
operations:
  - type: charge_layers
    footprint: {shape: box, lower: [0.0, 0.0], upper: [0.3, 0.3]}
    base: 0.0
    layers:
      - {material: coke, count: 700,
         size: {kind: normal, of: diameter, mean: 0.020, std: 0.001, cap: 0.25}}
      - {material: pellet, count: 7499, size: {kind: constant, diameter: 0.005}}
    when: {kind: at, time: [0.0, 4.0]}
    fill_fraction: 0.2
    name: layers
    log: true
  - type: move_walls
    walls: [bottom]
    velocity: [0.0, 0.0, {kind: ramp, start: 15.0, end: 15.1, from: 0.0, to: -0.06}]
  - {type: mass_balance, log: true}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 2.0e-5
  duration: 20.0
  impact_speed: 3.0
output:
  path: layer_descent_full.nc
  every: 0.05
