# Top pressure on a descending coke-pellet layer pair (seed 004, Omorodion 2019, MSc
# thesis, section 6.2.1 "Effect of Pressure", Figures 26-28), REDUCED, the thesis's second
# way: material charged on a plate laid on the bed (its "high pressure" case).
#
# reduced.yaml's layer pair, shaft, materials and timeline, with the servo lid replaced by
# a free plate: two sheets 5 mm apart (plate.stl; the lower one is the plate's face on the
# pellets, the upper one carries the charge), moved together along z by free_wall: it
# crosses the gap at 0.3 m/s from 0.35 s, and once the pellets push on it (~0.59 s) it
# moves under its weight, the charge's and the pellets' push, nothing else (no control
# law). The charge: 10 mm spheres of a dense material charged on the plate in portions
# of 500 Pa (0.51 kg over the 0.01 m^2 section) at 0.62 s (the study) and 0.67 s (its
# sweep's second case): 500 or 1000 Pa (frictionless
# against the walls and the plate, so all its weight reaches the plate; Table 2's wall
# friction 1.0 would hang part of it on the walls); the plate's own 0.0255 kg adds 25 Pa.
# The thesis drove its plate down at a given speed and charged material on it (Fig. 28);
# a plate moved at a given speed carries the charge itself, so here the plate is free and
# the charge's weight presses on the bed.
# Measured: as reduced.yaml (virtual boxes descending with the coke layer), and the
# plate's record stream `plate` (the pellets' push on the lower sheet, the charge's on
# the upper one, as forces and pressures over the section).
#   granflow run studies/seeds/004_top_pressure/charged_plate.yaml
#   granflow sweep studies/seeds/004_top_pressure/charged_plate.yaml --workers 2
name: top-pressure-004-charged-plate
seed: 4
materials:
  pellet: {density: 4400.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  coke: {density: 1500.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  wall: {density: 7800.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  charge: {density: 7800.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
interactions:  # Table 2 (restitution, static friction, rolling friction)
  - {materials: [pellet, pellet], restitution: 0.55, friction: 0.04, rolling_friction: 0.05}
  - {materials: [pellet, coke], restitution: 0.5, friction: 0.5, rolling_friction: 0.05}
  - {materials: [pellet, wall], restitution: 0.5, friction: 1.0, rolling_friction: 0.01}
  - {materials: [coke, coke], restitution: 0.55, friction: 0.92, rolling_friction: 0.05}
  - {materials: [coke, wall], restitution: 0.5, friction: 1.0, rolling_friction: 0.15}
  # the charge: only its weight matters; it touches the plate's upper sheet and the side
  # walls (frictionless: the walls carry none of it) and itself; pellets and coke never
  - {materials: [charge, charge], restitution: 0.3, friction: 0.5, rolling_friction: 0.05}
  - {materials: [charge, wall], restitution: 0.3, friction: 0.0, rolling_friction: 0.0}
  - {materials: [charge, pellet], restitution: 0.3, friction: 0.5, rolling_friction: 0.05}
  - {materials: [charge, coke], restitution: 0.3, friction: 0.5, rolling_friction: 0.05}
contact: {type: hertz_mindlin}
rolling: {type: constant_torque}
particles:
  # coke: 4 x 12 bodies of d_v 20 mm, a layer ~0.05 m deep once settled in the 0.10 m
  # square (seed 004's reduced layer: 4 x 18 in 0.12 m)
  - &coke
    type: bodies
    material: coke
    template: {kind: builtin, name: coke_a}
    count: 12
    size: {kind: normal, of: diameter, mean: 0.020, std: 0.001, cap: 0.25}
    region: {shape: box, lower: [0.0, 0.0, 0.0], upper: [0.10, 0.10, 0.13]}
  - {<<: *coke, template: {kind: builtin, name: coke_b}}
  - {<<: *coke, template: {kind: builtin, name: coke_c}}
  - {<<: *coke, template: {kind: builtin, name: coke_d}}
walls:
  - {type: plane, name: x_lo, material: wall, point: [0.0, 0.0, 0.0], normal: [1.0, 0.0, 0.0]}
  - {type: plane, name: x_hi, material: wall, point: [0.10, 0.0, 0.0], normal: [-1.0, 0.0, 0.0]}
  - {type: plane, name: y_lo, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 1.0, 0.0]}
  - {type: plane, name: y_hi, material: wall, point: [0.0, 0.10, 0.0], normal: [0.0, -1.0, 0.0]}
  - {type: plane, name: bottom, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0]}
  # the plate: two sheets spanning the shaft, 5 mm apart, above the pellets' insertion
  # slab (bed top + 0.015 / 0.25 = ~0.125 m) as reduced.yaml's lid; a mesh is two-sided
  # and a square of two triangles costs nothing
  - {type: mesh, name: plate_bottom, material: wall, path: plate.stl, offset: [0.0, 0.0, 0.135]}
  - {type: mesh, name: plate_top, material: wall, path: plate.stl, offset: [0.0, 0.0, 0.140]}
integration:
  - type: rigid_bodies
operations:
  - type: charge_layers
    footprint: {shape: box, lower: [0.0, 0.0], upper: [0.10, 0.10]}
    base: 0.0
    layers:
      - {material: pellet, thickness: 0.015, bulk_solid_fraction: 0.6,
         size: {kind: constant, diameter: 0.005}}
    when: {kind: at, time: [0.2]}
    fill_fraction: 0.25
    name: layers
  - type: move_walls
    walls: [bottom]
    velocity: [0.0, 0.0, {kind: ramp, start: 0.7, end: 0.75, from: 0.0, to: -0.06}]
  - type: free_wall
    walls: [plate_bottom, plate_top]
    direction: [0.0, 0.0, -1.0]
    mass: 0.0255              # [kg] the plate: 25 Pa over the section
    area: 0.01                # [m^2] the shaft's section
    start: 0.35
    approach_speed: 0.3       # as reduced.yaml's lid: meets the pellets at 0.575-0.6 s
    name: plate
  - type: charge_layers
    footprint: {shape: box, lower: [0.0, 0.0], upper: [0.10, 0.10]}
    base: 0.0
    # above the pellets' top: the plate's 5 mm and 2 mm clear of its upper sheet
    gap: 0.007
    # in portions of 500 Pa (0.51 kg, 125 spheres), the first once the plate rests on the
    # pellets (it meets them at 0.575-0.6 s), the next 0.05 s later, each from a slab
    # 2.9 cm deep (fill 0.35): charged at once, 1000 Pa filled a 4.7 cm slab, jammed,
    # doubled it, fell up to 9.5 cm and its landing (1.7 x its weight on the pellets) drove
    # a pellet 20 % into a coke lump at 0.70 s (seed 5; seed 4 ran through)
    layers:
      - {material: charge, mass: 0.5097, size: {kind: constant, diameter: 0.010}}
    # The study charges one portion (500 Pa): two (1000 Pa) stop seed 4 by the overlap
    # guard, a pellet loaded to 20 % by the plate (0.97 s in the first measurement, 0.886 s
    # with the current code); the sweep below runs both
    repeat: 1
    when: {kind: at, time: [0.62]}
    fill_fraction: 0.35
    name: charge
  - {type: mass_balance}
analyses:
  - type: region_count
    name: virtual_boxes
    materials: [pellet]
    heights_from: [coke]
    regions:
      overall: {shape: box, lower: [0.0, 0.0, 0.0], upper: [0.10, 0.10, 0.035]}
  - {type: layer_heights, name: coke_layer, materials: [coke]}
  - {type: layer_heights, name: pellet_layer, materials: [pellet]}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 2.0e-5          # pellets' Rayleigh time 1.8e-4 s
  duration: 1.35
  impact_speed: 2.0   # the pellet layer falls ~0.06 m onto the coke
output:
  path: charged_plate_reduced.nc
  every: 0.025
# Fig. 27 by the charge: 500 / 1000 Pa (one / two portions, plus the plate's 25 Pa) x
# seeds 4, 5:
#   granflow sweep studies/seeds/004_top_pressure/charged_plate.yaml --workers 2
sweep:
  output: charged_plate_sweep
  axes:
    - name: charge
      zip:
        "operations[3].repeat": [1, 2]
        "operations[3].when.time": [[0.62], [0.62, 0.67]]
  replicates: 2
  collect:
    - {group: virtual_boxes, records: all}
    - {group: plate, records: all}
    - {group: charge, records: all}
    - {group: coke_layer, records: all}
    - {group: pellet_layer, records: all}
