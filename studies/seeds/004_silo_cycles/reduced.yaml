# Silo charged and emptied in cycles through one, two or three square openings (seed 004,
# Omorodion 2019, MSc thesis, section 6.2.3 and 6.2.3.1: Figures 36-39, Table 4), REDUCED.
#
# A flat-bottomed cylindrical silo with three square openings in a row in its floor (as
# the thesis's larger silo, Figure 40); the sweep opens the centre one (1), the two outer
# ones (2: "the center hole was closed") or all three (3). Equal numbers of 15, 20 and
# 25 mm pellets (the thesis's sizes; 12.5 / 29.6 / 57.9 % of the mass; one material per
# size so outflow and contents split by size) are fed from the top: a first filling,
# then cycles of emptying and recharging: the openings are open for 0.7 s / n (n
# openings), then the feed charges 7.2 kg (about what one opening lets out in 0.7 s).
#
# The measurements (thesis Figs. 36-39): size_fraction (group fines) -- the mass
# fraction per size class in the whole silo (Fig. 36), at its bottom (the lowest 5 cm,
# Fig. 38), in two boxes beside the central opening (Fig. 39) and in the outflow per
# record window (Fig. 37; per cycle from outflow_mass_total); region_count (group
# inventory) -- the number of pellets of each size in the silo (Table 4); the outlet's
# record stream outflow_floor (mass per size and per opening) and the mass balance.
#
# Reduced: silo 0.4 m wide (thesis 1.4 m with three openings, 1 m with one), openings
# 0.1 m (thesis 0.3 m), a first fill of ~2000 pellets (thesis ~76,000 and ~200,000),
# 7 cycles of 1 s (thesis 7 of ~11.5 s).
#   granflow run studies/seeds/004_silo_cycles/reduced.yaml          # one opening
#   granflow sweep studies/seeds/004_silo_cycles/reduced.yaml --workers 1
# Full-scale variant: silo_cycles_full.yaml.
name: silo-cycles-004-reduced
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
  # one grain on the floor, off the openings, so the study has a particle at t = 0
  - {type: explicit, material: coarse, radius: 0.0125, positions: [[0.0, 0.15, 0.0125]]}
walls:
  - {type: cylinder, name: silo, material: steel, axis_point: [0.0, 0.0, 0.0], axis: [0.0, 0.0, 1.0],
     radius: 0.2, length_min: 0.0, length_max: 0.45}
  - type: outlet_plane
    name: floor
    material: steel
    point: [0.0, 0.0, 0.0]
    normal: [0.0, 0.0, 1.0]
    openings:
      - {name: left, shape: rectangle, center: [-0.13, 0.0], size: [0.1, 0.1]}
      - {name: centre, shape: rectangle, center: [0.0, 0.0], size: [0.1, 0.1]}
      - {name: right, shape: rectangle, center: [0.13, 0.0], size: [0.1, 0.1]}
operations:
  # the feeds: 12.5 / 29.6 / 57.9 % of the mass rate (equal numbers of the three sizes);
  # the first fill 0-0.55 s at 75 kg/s (41 kg), then in each cycle, once the openings
  # have closed, 0.15 s at 48 kg/s (7.2 kg)
  - &feed
    type: feed
    material: fine
    size: {kind: constant, diameter: 0.015}
    rate: &fine_rate {kind: table, interpolation: previous,
           times: [0, 0.55, 1.5, 1.65, 2.5, 2.65, 3.5, 3.65, 4.5, 4.65, 5.5, 5.65,
                   6.5, 6.65, 7.5, 7.65],
           values: [9.375, 0, 6, 0, 6, 0, 6, 0, 6, 0, 6, 0, 6, 0, 6, 0]}
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.17, z_min: 0.24, z_max: 0.32}
    velocity: [0.0, 0.0, -1.0]
    when: {kind: every_steps, steps: 100}
    seed: 0
  - <<: *feed
    material: medium
    size: {kind: constant, diameter: 0.02}
    rate: {<<: *fine_rate, values: [22.222, 0, 14.222, 0, 14.222, 0, 14.222, 0, 14.222, 0,
                         14.222, 0, 14.222, 0, 14.222, 0]}
    seed: 1
  - <<: *feed
    material: coarse
    size: {kind: constant, diameter: 0.025}
    rate: {<<: *fine_rate, values: [43.403, 0, 27.778, 0, 27.778, 0, 27.778, 0, 27.778, 0,
                         27.778, 0, 27.778, 0, 27.778, 0]}
    seed: 2
  # emptying: cycle k (k = 0, ..., 6) opens at 0.8 + k s for 0.7 s / n (n openings: the
  # same opening area x time in every case); one opening here, the sweep sets 2 and 3
  - type: outlet
    wall: floor
    openings: [centre]
    open: {kind: any, of: [{kind: between, start: 0.8, end: 1.5},
                           {kind: between, start: 1.8, end: 2.5},
                           {kind: between, start: 2.8, end: 3.5},
                           {kind: between, start: 3.8, end: 4.5},
                           {kind: between, start: 4.8, end: 5.5},
                           {kind: between, start: 5.8, end: 6.5},
                           {kind: between, start: 6.8, end: 7.5}]}
    log: true
  - {type: mass_balance, log: true}
analyses:
  # diameter classes around the three sizes: fine 15, medium 20, coarse 25 mm
  - type: size_fraction
    name: fines
    classes: [0.013, 0.0175, 0.0225, 0.0275]
    regions:
      silo: {shape: cylinder, center: [0.0, 0.0], radius: 0.2, z_min: 0.0, z_max: 0.45}
      bottom: {shape: cylinder, center: [0.0, 0.0], radius: 0.2, z_min: 0.0, z_max: 0.05}
      left: {shape: box, lower: [-0.12, -0.05, 0.0], upper: [-0.05, 0.05, 0.05]}
      right: {shape: box, lower: [0.05, -0.05, 0.0], upper: [0.12, 0.05, 0.05]}
  - type: region_count
    name: inventory
    materials: [fine, medium, coarse]
    regions:
      silo: {shape: cylinder, center: [0.0, 0.0], radius: 0.2, z_min: 0.0, z_max: 0.45}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 8.0e-5          # 15 % of the fine pellets' Rayleigh time
  duration: 7.8
  impact_speed: 3.0
output:
  path: silo_cycles_reduced.nc
  every: 0.02
# The sweep: one, two (the outer ones: the centre closed) and three openings, each open
# 0.7 s / n per cycle, three replicates (seeds 43, 44 and 45: the axis run_seed):
#   granflow sweep studies/seeds/004_silo_cycles/reduced.yaml --workers 1
sweep:
  output: silo_cycles_sweep
  axes:
    # the seed axis first, so that the members run one replicate of every opening count
    # before the next (a sweep stopped early still has all three)
    - {name: run_seed, path: seed, values: [43, 44, 45]}
    - name: openings
      cases:
        - label: one
          set: {"operations[3].openings": [centre]}
        - label: two
          set: {"operations[3].openings": [left, right],
                "operations[3].open": {kind: any, of: [{kind: between, start: 0.8, end: 1.15},
                                                 {kind: between, start: 1.8, end: 2.15},
                                                 {kind: between, start: 2.8, end: 3.15},
                                                 {kind: between, start: 3.8, end: 4.15},
                                                 {kind: between, start: 4.8, end: 5.15},
                                                 {kind: between, start: 5.8, end: 6.15},
                                                 {kind: between, start: 6.8, end: 7.15}]}}
        - label: three
          set: {"operations[3].openings": [left, centre, right],
                "operations[3].open": {kind: any, of: [{kind: between, start: 0.8, end: 1.033},
                                                 {kind: between, start: 1.8, end: 2.033},
                                                 {kind: between, start: 2.8, end: 3.033},
                                                 {kind: between, start: 3.8, end: 4.033},
                                                 {kind: between, start: 4.8, end: 5.033},
                                                 {kind: between, start: 5.8, end: 6.033},
                                                 {kind: between, start: 6.8, end: 7.033}]}}
  replicates: 1
  collect:
    - {group: fines, records: all}
    - {group: inventory, records: all}
