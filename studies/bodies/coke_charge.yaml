# Coke charged during the run: a first bed of 20 rigid coke lumps (built-in coke_b,
# d_v 20 mm +- 6 %) is inserted at the start; then every 0.1 s the insert_bodies
# operation drops 10 Adema coke clumps (d_v 20 mm +- 5 %, random orientations) from a
# slab near the top of a 0.1 m square box, 60 in all, onto what is there. Coke of the
# layered bed (density 1050 kg/m^3, nu 0.22, friction 0.43, Young's modulus reduced to
# 5e7 Pa). The mass balance checks at every frame that everything charged (the members
# of every body) is present; the output holds the void fraction per height (5 mm slabs)
# at every frame.
# Run:    granflow run studies/bodies/coke_charge.yaml          (a few minutes)
# Report: python studies/bodies/report.py coke_charge.nc
name: coke-charge
seed: 2024
materials:
  coke: {density: 1050.0, youngs_modulus: 5.0e7, poissons_ratio: 0.22}
  wall: {density: 7800.0, youngs_modulus: 5.0e7, poissons_ratio: 0.3}
interaction_defaults: {restitution: 0.3, friction: 0.43}
contact: {type: hertz_mindlin}
particles:
  - type: bodies
    material: coke
    template: {kind: builtin, name: coke_b}
    count: 20
    size: {kind: normal, of: diameter, mean: 0.02, std: 0.0012, cap: 0.12}
    region: {shape: box, lower: [0.0, 0.0, 0.0], upper: [0.1, 0.1, 0.1]}
walls:
  - {type: box, name: box, lower: [0.0, 0.0, 0.0], upper: [0.1, 0.1, 0.4], open_top: true,
     material: wall}
integration:                 # the clumps move as rigid bodies
  - type: rigid_bodies
operations:
  - type: insert_bodies
    material: coke
    template: {kind: builtin, name: adema_coke7}
    size: {kind: normal, of: diameter, mean: 0.02, std: 0.001, cap: 0.25}
    region: {shape: box, lower: [0.0, 0.0, 0.28], upper: [0.1, 0.1, 0.38]}
    when: {kind: every, interval: 0.1}
    count: 10
    total: 60
    velocity: [0.0, 0.0, -0.5]
    log: true
  - {type: mass_balance}
analyses:
  - {type: void_fraction_profile, region: {lower: [0.0, 0.0, 0.0], upper: [0.1, 0.1, 0.4]},
     thickness: 0.005}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 1.5e-5
  duration: 1.2
output:
  path: coke_charge.nc
  every: 0.05
