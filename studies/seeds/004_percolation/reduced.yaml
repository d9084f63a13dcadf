# Percolation of pellets into a descending coke layer (seed 004, Omorodion 2019, MSc
# thesis, section 6.1.1: Figures 11, 13 and 15), REDUCED.
#
# A coke layer of the thesis's four multi-sphere shapes (builtin templates coke_a ...
# coke_d, equal numbers; volume-equivalent diameter normal, std 5 %, capped at +-25 %)
# falls onto a bottom plate in a square shaft of frictional walls; a pellet layer (5 mm)
# is charged on it at 0.2 s and collapses onto it; from 0.5 s (ramped over 50 ms) the
# plate descends at 0.06 m/s and carries both layers down for 1 s. Materials of the
# thesis's Table 2 (shear modulus 1e7 Pa -> E = 2.5e7 Pa at nu = 0.25).
#
# The measurement (Fig. 11, virtual boxes in the coke layer): region_count of the
# pellets in boxes whose heights count from the coke layer's lowest sphere
# bottom (heights_from: [coke]), so that they descend with the layer: "overall" the
# whole cross-section, "centre" the middle third in x, "left" / "right" the wall
# thirds, each from the plate to 0.035 m up (the settled coke layer is ~0.05 m thick).
# The thesis's percolated number is the count inside; cumulative entries are the sum of
# `entered`. Also the pellets between the coke's lowest and highest sphere surface and
# their mean velocity (percolation_velocity, Fig. 14) and the layers' interface heights.
#
# Reduced: a 0.12 m square shaft (thesis 0.3 m), a 5 cm coke layer and a 1.5 cm pellet
# layer (~2000 pellets), 1 s of descent (thesis 5 s). Size ratio 1:4 here (coke 20 mm);
# the sweep below sets 1:2 ... 1:5 and 0.02 / 0.06 m/s.
#   granflow run studies/seeds/004_percolation/reduced.yaml
#   granflow sweep studies/seeds/004_percolation/reduced.yaml --workers 1
# Full-scale variant: full.yaml.
name: percolation-004-reduced
seed: 4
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
  # coke: 4 x 18 bodies of d_v 20 mm, a layer ~0.05 m deep once settled in the 0.12 m
  # square (the sweep scales the count with 1 / d^3: the same coke mass at every ratio)
  - &coke
    type: bodies
    material: coke
    template: {kind: builtin, name: coke_a}
    count: 18
    size: {kind: normal, of: diameter, mean: 0.020, std: 0.001, cap: 0.25}
    region: {shape: box, lower: [0.0, 0.0, 0.0], upper: [0.12, 0.12, 0.14]}
  - {<<: *coke, template: {kind: builtin, name: coke_b}}
  - {<<: *coke, template: {kind: builtin, name: coke_c}}
  - {<<: *coke, template: {kind: builtin, name: coke_d}}
walls:
  - {type: plane, name: x_lo, material: wall, point: [0.0, 0.0, 0.0], normal: [1.0, 0.0, 0.0]}
  - {type: plane, name: x_hi, material: wall, point: [0.12, 0.0, 0.0], normal: [-1.0, 0.0, 0.0]}
  - {type: plane, name: y_lo, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 1.0, 0.0]}
  - {type: plane, name: y_hi, material: wall, point: [0.0, 0.12, 0.0], normal: [0.0, -1.0, 0.0]}
  - {type: plane, name: bottom, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0]}
integration:
  - type: rigid_bodies
operations:
  - type: charge_layers
    footprint: {shape: box, lower: [0.0, 0.0], upper: [0.12, 0.12]}
    base: 0.0
    layers:
      - {material: pellet, thickness: 0.015, bulk_solid_fraction: 0.6,
         size: {kind: constant, diameter: 0.005}}
    when: {kind: at, time: [0.2]}
    fill_fraction: 0.25
    name: layers
  - type: move_walls
    walls: [bottom]
    velocity: [0.0, 0.0, {kind: ramp, start: 0.5, end: 0.55, from: 0.0, to: -0.06}]
  - {type: mass_balance}
analyses:
  - type: region_count
    name: virtual_boxes
    materials: [pellet]
    heights_from: [coke]
    regions:
      overall: {shape: box, lower: [0.0, 0.0, 0.0], upper: [0.12, 0.12, 0.035]}
      left: {shape: box, lower: [0.0, 0.0, 0.0], upper: [0.04, 0.12, 0.035]}
      centre: {shape: box, lower: [0.04, 0.0, 0.0], upper: [0.08, 0.12, 0.035]}
      right: {shape: box, lower: [0.08, 0.0, 0.0], upper: [0.12, 0.12, 0.035]}
  - {type: percolation_velocity, materials: [pellet], bed: [coke]}
  - {type: layer_heights, name: coke_layer, materials: [coke]}
  - {type: layer_heights, name: pellet_layer, materials: [pellet]}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 2.0e-5          # pellets' Rayleigh time 1.8e-4 s
  duration: 1.5
  impact_speed: 2.0   # the pellet layer falls ~0.1 m onto the coke
output:
  path: percolation_reduced.nc
  every: 0.02
# The sweep of Figs. 13 and 15: size ratio 1:2, 1:3, 1:4, 1:5 at 0.06 m/s and 1:4 at 0.02 m/s
# (the thesis varied the descent velocity at 1:4 only), three replicates each (seeds 4, 5,
# 6), 15 members, one combined file percolation_sweep/reduced.nc:
#   granflow sweep studies/seeds/004_percolation/reduced.yaml --workers 1
# The cases are listed fewest spheres first (1:4 and 1:5: ~2200-2300; 1:3: 2800; 1:2:
# 4700), so that a sweep stopped early has whole cases of the cheaper members rather than
# a part of each; run again, it goes on with what is left. 3-6 min a member, 66 min the
# sweep, on a loaded 2-core machine (README).
sweep:
  output: percolation_sweep
  axes:
    - name: case
      cases:
        - {label: r4_v06, set: {"operations[1].velocity[2].to": -0.06}}
        - {label: r4_v02, set: {"operations[1].velocity[2].to": -0.02}}
        # 1:5: 9.2 lumps a shape for the same coke mass; 10 / 9 / 9 / 9 (37 lumps) is
        # 0.4 % over it, 9 each would be 2.3 % under
        - label: r5_v06
          set: {"particles[0].count": 10, "particles[1].count": 9,
                "particles[2].count": 9, "particles[3].count": 9,
                "particles[0].size.mean": 0.025, "particles[1].size.mean": 0.025,
                "particles[2].size.mean": 0.025, "particles[3].size.mean": 0.025,
                "particles[0].size.std": 0.00125, "particles[1].size.std": 0.00125,
                "particles[2].size.std": 0.00125, "particles[3].size.std": 0.00125}
        - label: r3_v06
          set: {"particles[0].count": 43, "particles[1].count": 43,
                "particles[2].count": 43, "particles[3].count": 43,
                "particles[0].size.mean": 0.015, "particles[1].size.mean": 0.015,
                "particles[2].size.mean": 0.015, "particles[3].size.mean": 0.015,
                "particles[0].size.std": 0.00075, "particles[1].size.std": 0.00075,
                "particles[2].size.std": 0.00075, "particles[3].size.std": 0.00075}
        - label: r2_v06
          set: {"particles[0].count": 144, "particles[1].count": 144,
                "particles[2].count": 144, "particles[3].count": 144,
                "particles[0].size.mean": 0.010, "particles[1].size.mean": 0.010,
                "particles[2].size.mean": 0.010, "particles[3].size.mean": 0.010,
                "particles[0].size.std": 0.0005, "particles[1].size.std": 0.0005,
                "particles[2].size.std": 0.0005, "particles[3].size.std": 0.0005}
  replicates: 3
  collect:
    - {group: virtual_boxes, records: all}
    - {group: percolation_velocity, records: all}
    - {group: coke_layer, records: all}
    - {group: pellet_layer, records: all}
