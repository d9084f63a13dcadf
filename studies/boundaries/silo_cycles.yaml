# Silo charged and emptied for several cycles (Omorodion 2019, thesis section 6.2.3), REDUCED.
#
# A flat-bottomed cylindrical silo with one square opening in its floor. Three pellet
# sizes in equal numbers are fed from the top (three feeds, one material per size class,
# so the outflow and the bed can be split by size), the silo is filled, then emptied
# through the opening (outlet: open / closed on a schedule, outflow removed and logged)
# and refilled, cycle after cycle. The outflow (record stream outflow_floor of the output:
# count and mass in total, per material, i.e. per size class, and per opening, and the
# mass rate, at every frame; CSV copy silo_cycles_outflow_floor.csv [claim: csv.silo_cycles]
# beside the output) and
# the trajectory give the fines fraction in the silo, its bottom and the outflow; the mass
# balance (stream mass_balance, silo_cycles_mass_balance.csv [claim: csv.silo_cycles])
# closes exactly.
#
# Reduced: silo 0.2 m wide (full: 1 m), opening 0.06 m square (full 0.3 m), sizes halved
# (7.5 / 10 / 12.5 mm), a ~12 kg first fill in 1.2 s, then 2 cycles of 0.8 s emptying and
# 0.8 s refilling at 3 kg/s (110,000 steps [claim: steps.silo_cycles]).
#   granflow run studies/boundaries/silo_cycles.yaml
# Full-scale variant: silo_cycles_full.yaml.
name: silo-cycles
seed: 43
materials:
  # three size classes of one pellet (Table 2: density 4400, G = 1e7 Pa -> E = 2.5e7 Pa)
  fine: {density: 4400.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  medium: {density: 4400.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  coarse: {density: 4400.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  steel: {density: 7800.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
# Table 2 pellet values: pellet-pellet restitution 0.55, static friction 0.04 (as listed),
# rolling 0.05; pellet-wall 0.5, 1.0, 0.01
interaction_defaults: {restitution: 0.55, friction: 0.04, rolling_friction: 0.05}
interactions:
  - {materials: [fine, steel], restitution: 0.5, friction: 1.0, rolling_friction: 0.01}
  - {materials: [medium, steel], restitution: 0.5, friction: 1.0, rolling_friction: 0.01}
  - {materials: [coarse, steel], restitution: 0.5, friction: 1.0, rolling_friction: 0.01}
contact: {type: hertz_mindlin}
rolling: {type: constant_torque}
particles:
  # one grain on the floor so the study has a particle at t = 0; the feeds fill the silo
  - {type: explicit, material: coarse, radius: 0.00625, positions: [[0.06, 0.0, 0.00625]]}
walls:
  - {type: cylinder, name: silo, material: steel, axis_point: [0.0, 0.0, 0.0], axis: [0.0, 0.0, 1.0],
     radius: 0.1, length_min: 0.0, length_max: 0.5}
  - type: outlet_plane
    name: floor
    material: steel
    point: [0.0, 0.0, 0.0]
    normal: [0.0, 0.0, 1.0]
    openings: [{name: hole, shape: rectangle, center: [0.0, 0.0], size: [0.06, 0.06]}]
operations:
  - type: feed
    material: fine
    size: {kind: constant, diameter: 0.0075}
    # 0.1249 of the mass (equal numbers of the three sizes)
    rate: {kind: table, interpolation: previous,
           times: [0, 1.2, 2, 2.8, 3.6, 4.4],
           values: [1.249, 0, 0.3747, 0, 0.3747, 0]}
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.09, z_min: 0.36, z_max: 0.46}
    velocity: [0.0, 0.0, -1.0]
    when: {kind: every_steps, steps: 100}
    seed: 0
  - type: feed
    material: medium
    size: {kind: constant, diameter: 0.01}
    # 0.2961 of the mass (equal numbers of the three sizes)
    rate: {kind: table, interpolation: previous,
           times: [0, 1.2, 2, 2.8, 3.6, 4.4],
           values: [2.961, 0, 0.8883, 0, 0.8883, 0]}
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.09, z_min: 0.36, z_max: 0.46}
    velocity: [0.0, 0.0, -1.0]
    when: {kind: every_steps, steps: 100}
    seed: 1
  - type: feed
    material: coarse
    size: {kind: constant, diameter: 0.0125}
    # 0.5790 of the mass (equal numbers of the three sizes)
    rate: {kind: table, interpolation: previous,
           times: [0, 1.2, 2, 2.8, 3.6, 4.4],
           values: [5.79, 0, 1.737, 0, 1.737, 0]}
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.09, z_min: 0.36, z_max: 0.46}
    velocity: [0.0, 0.0, -1.0]
    when: {kind: every_steps, steps: 100}
    seed: 2
  - type: outlet
    wall: floor
    open: {kind: any, of: [{kind: between, start: 1.2, end: 2}, {kind: between, start: 2.8, end: 3.6}]}
    log: true
  - {type: mass_balance, log: true}
# the fines fraction in the silo, at its bottom and in the outflow (thesis section 6.2.3):
# group size_fraction of the output, at every frame; diameter classes around the three
# sizes: fine 7.5, medium 10, coarse 12.5 mm
analyses:
  - type: size_fraction
    classes: [0.007, 0.009, 0.011, 0.013]
    regions:
      silo: {shape: cylinder, center: [0.0, 0.0], radius: 0.1, z_min: 0.0, z_max: 0.5}
      bottom: {shape: cylinder, center: [0.0, 0.0], radius: 0.1, z_min: 0.0, z_max: 0.05}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 4.0e-5          # 15 % of the fine pellets' Rayleigh time (2.7e-4 s)
  duration: 4.4
  impact_speed: 3.0
output:
  path: silo-cycles.nc
  every: 0.02
