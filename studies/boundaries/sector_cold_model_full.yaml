# 45-degree sector of the cold blast-furnace model (vertical-section study, seed 002),
# FULL SCALE ("sector model 1").
#
# Table 1 geometry; Table 3 particles: coke 2.5 mm (1100 kg/m^3, nu 0.21), ore 1.25 mm
# (4000 kg/m^3, nu 0.24), shear modulus 1e7 Pa, restitution 0.3, interparticle friction
# 0.63 (c-c), 0.4 (c-o), 0.32 (o-o), rolling friction 0.05, cut planes frictionless,
# furnace wall 0.56 (c-w) and 0.31 (o-w); dt 1e-4 s in the paper (here 5e-6 s: 12 % of
# the ore's Rayleigh time, 4.3e-5 s). Burden charged in coke / ore layers with a 2.5 mm tracer
# layer (1 cm) after every coke-ore pair, at the stock line. The experiment descends at
# 3.45e-4 m/s with tracers every 3 min; here the discharge is sped up to ~1 cm/s at the
# throat (0.03 kg/s) and 60 s are simulated. ~10^6 particles: far beyond 2 cores (the
# reduced variant is sector_cold_model.yaml).
name: sector-cold-model-full
seed: 2
materials:
  coke: {density: 1100.0, youngs_modulus: 2.42e7, poissons_ratio: 0.21}
  ore: {density: 4000.0, youngs_modulus: 2.48e7, poissons_ratio: 0.24}
  tracer: {density: 1100.0, youngs_modulus: 2.42e7, poissons_ratio: 0.21}
  cut: {density: 7600.0, youngs_modulus: 2.42e7, poissons_ratio: 0.21}
  furnace: {density: 7600.0, youngs_modulus: 2.42e7, poissons_ratio: 0.21}
interaction_defaults: {restitution: 0.3, friction: 0.63, rolling_friction: 0.05}
interactions:
  - {materials: [coke, ore], friction: 0.4}
  - {materials: [ore, ore], friction: 0.32}
  - {materials: [tracer, ore], friction: 0.4}
  - {materials: [coke, cut], friction: 0.0, rolling_friction: 0.0}
  - {materials: [ore, cut], friction: 0.0, rolling_friction: 0.0}
  - {materials: [tracer, cut], friction: 0.0, rolling_friction: 0.0}
  - {materials: [coke, furnace], friction: 0.56}
  - {materials: [tracer, furnace], friction: 0.56}
  - {materials: [ore, furnace], friction: 0.31}
contact: {type: hertz_mindlin}
rolling: {type: constant_torque}
particles:
  - {type: explicit, material: ore, radius: 0.000625, positions: [[0.06, 0.02, 0.000625]]}
walls:
  - {type: sector, name: cuts, material: cut, axis_point: [0.0, 0.0, 0.0], axis: [0.0, 0.0, 1.0],
     start_angle: 0.0, angle: 45.0, apex_radius: 0.0025}
  - {type: cylinder, name: hearth, material: furnace, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.1065, length_min: 0.0, length_max: 0.213, bottom: true}
  - {type: cone, name: bosh, material: furnace, axis_point: [0.0, 0.0, 0.0], axis: [0.0, 0.0, 1.0],
     radius_min: 0.1065, radius_max: 0.1335, length_min: 0.213, length_max: 0.373}
  - {type: cylinder, name: belly, material: furnace, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.1335, length_min: 0.373, length_max: 0.427}
  - {type: cone, name: shaft, material: furnace, axis_point: [0.0, 0.0, 0.0], axis: [0.0, 0.0, 1.0],
     radius_min: 0.1335, radius_max: 0.100, length_min: 0.427, length_max: 0.760}
  - {type: cylinder, name: throat, material: furnace, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.100, length_min: 0.760, length_max: 1.2}
operations:
  - type: charge_layers
    footprint: {shape: sector, center: [0.0, 0.0], radius: 0.1, start_angle: 0.0, angle: 45.0}
    base: 0.0
    layers:
      - {material: coke, thickness: 0.03, size: {kind: constant, diameter: 0.0025}}
      - {material: ore, thickness: 0.02, size: {kind: constant, diameter: 0.00125}}
      - {material: tracer, thickness: 0.01, size: {kind: constant, diameter: 0.0025}}
    repeat: null
    when: {kind: every, interval: 0.1}
    stock_line: 0.84
    settled_speed: 0.3
    name: layers
    log: true
  - type: remove_zone
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.11, inner_radius: 0.06,
             z_min: 0.15, z_max: 0.213}
    mode: mass_rate
    rate: 0.03
    order: lowest
    when: {kind: after, time: 5.0}
    reason: outlet
  - {type: mass_balance, log: true}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 5.0e-6
  duration: 60.0
  impact_speed: 3.0
output:
  path: sector_cold_model_full.nc
  every: 0.5
