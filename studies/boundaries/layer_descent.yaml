# Descending pellet-on-coke layer pair (Omorodion 2019, thesis section 6.1), REDUCED.
#
# A coke layer is charged on a bottom plate, a pellet layer on top of it; the pair
# collapses and settles, then the plate descends at 0.06 m/s carrying the bed down between
# frictional side walls (the thesis' "moving bottom plate" set-up). Size ratio 1:4
# (pellets 5 mm, coke 20 mm normal, std 5 %, capped at +-25 %), materials of Table 2
# (shear modulus 1e7 Pa -> E = 2.5e7 Pa at nu = 0.25). Coke is spherical here (the
# thesis used four multi-sphere shapes); rolling friction stands in for their shape.
#
# Reduced: a 0.15 m square domain (full: 0.3 m), a 5 cm coke layer (~160 grains) and a
# 2 cm pellet layer (~4000 pellets), charged at 0 s and 0.35 s, left to settle until 1.0 s,
# descending from 1.0 s (ramped up over 50 ms) to 2.0 s. The mass balance and the layers
# charged are record streams of the output (groups mass_balance and layers), with CSV
# copies beside it: layer_descent_mass_balance.csv [claim: csv.layer_descent] and
# layer_descent_layers.csv [claim: csv.layer_descent].
#   granflow run studies/boundaries/layer_descent.yaml
# Full-scale variant: layer_descent_full.yaml.
name: layer-descent-reduced
seed: 61
materials:
  pellet: {density: 4400.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  coke: {density: 1500.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  wall: {density: 7800.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
interactions:  # Table 2 (restitution, static friction, rolling friction)
  - {materials: [pellet, pellet], restitution: 0.55, friction: 0.04, rolling_friction: 0.05}
  - {materials: [pellet, coke], restitution: 0.5, friction: 0.5, rolling_friction: 0.05}
  - {materials: [pellet, wall], restitution: 0.5, friction: 1.0, rolling_friction: 0.01}
  - {materials: [coke, coke], restitution: 0.55, friction: 0.92, rolling_friction: 0.05}
  - {materials: [coke, wall], restitution: 0.5, friction: 1.0, rolling_friction: 0.15}
contact: {type: hertz_mindlin}
rolling: {type: constant_torque}
particles:
  # one pellet resting on the plate so the study has a particle at t = 0; the layers
  # come from charge_layers below
  - {type: explicit, material: pellet, radius: 0.0025, positions: [[0.075, 0.075, 0.0025]]}
walls:
  - {type: plane, name: x_lo, material: wall, point: [0.0, 0.0, 0.0], normal: [1.0, 0.0, 0.0]}
  - {type: plane, name: x_hi, material: wall, point: [0.15, 0.0, 0.0], normal: [-1.0, 0.0, 0.0]}
  - {type: plane, name: y_lo, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 1.0, 0.0]}
  - {type: plane, name: y_hi, material: wall, point: [0.0, 0.15, 0.0], normal: [0.0, -1.0, 0.0]}
  - {type: plane, name: bottom, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0]}
operations:
  - type: charge_layers
    footprint: {shape: box, lower: [0.0, 0.0], upper: [0.15, 0.15]}
    base: 0.0
    layers:
      - {material: coke, thickness: 0.05, bulk_solid_fraction: 0.55,
         size: {kind: normal, of: diameter, mean: 0.020, std: 0.001, cap: 0.25}}
      - {material: pellet, thickness: 0.02, bulk_solid_fraction: 0.6,
         size: {kind: constant, diameter: 0.005}}
    when: {kind: at, time: [0.0, 0.35]}
    fill_fraction: 0.2
    name: layers
    log: true
  - type: move_walls
    walls: [bottom]
    velocity: [0.0, 0.0, {kind: ramp, start: 1.0, end: 1.05, from: 0.0, to: -0.06}]
  - {type: mass_balance, log: true}
# the pellets inside the coke layer (centres between its lowest sphere bottom and highest
# sphere top: percolated) and their mean velocity, at every frame (group
# percolation_velocity of the output)
analyses:
  - {type: percolation_velocity, materials: [pellet], bed: [coke]}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 2.0e-5          # ~11 % of the pellets' Rayleigh time (1.8e-4 s)
  duration: 2.0
  impact_speed: 2.5   # the pellet layer falls ~0.3 m onto the coke
output:
  path: layer_descent.nc
  every: 0.02
