# Percolation in an expanding shaft (seed 004, Omorodion 2019, MSc thesis, section
# 6.1.3: Figures 23 and 24), FULL SCALE (loads; not run here: about 45,000 spheres for
# 11.6 s, days on two cores). Coke fills at t = 0, the pellets are charged on it at
# 0.5 s and the plate descends from 1.5 s. The thesis's numbers: a throat of 30 cm
# diameter "just as in the cylindrical system", size ratio 1:4 (multi-sphere coke d_v
# 20 mm on 5 mm pellets), descent at 0.06 m/s, about 40,000 pellets (all of which
# percolate at 83 degrees, ~5,000 in the cylinder). The coke layer has the coke of
# full.yaml per area (700 lumps on 0.3 x 0.3 m: 550 on the throat's 0.0707 m^2, 4 shapes
# x 138). The text does not give the shaft's length: a 0.6 m cone, traversed in 10 s of
# descent (the reduced shaft: 0.2 m, 1 s). Shaft angles 90, 86.5 and 83 degrees set the
# cone's radius 0.6 m below the throat: 0.15, 0.15 + 0.6 tan 3.5 deg = 0.1867 and
# 0.15 + 0.6 tan 7 deg = 0.2237 m. The virtual boxes, the section and the analyses are
# those of expanding_shaft.yaml scaled to the throat (centre r < 0.081 m, wall annulus
# r > 0.104 m, 0.05 m high as in full.yaml).
#   granflow sweep studies/seeds/004_percolation/expanding_shaft_full.yaml --workers 1
name: percolation-004-expanding-shaft-full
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
  # coke: 4 x 138 bodies of d_v 20 mm, full.yaml's coke per area of the throat
  - &coke
    type: bodies
    material: coke
    template: {kind: builtin, name: coke_a}
    count: 138
    size: {kind: normal, of: diameter, mean: 0.020, std: 0.001, cap: 0.25}
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.15, z_min: 0.0, z_max: 0.4}
  - {<<: *coke, template: {kind: builtin, name: coke_b}}
  - {<<: *coke, template: {kind: builtin, name: coke_c}}
  - {<<: *coke, template: {kind: builtin, name: coke_d}}
walls:
  - {type: cylinder, name: throat, material: wall, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.15, length_min: 0.0, length_max: 0.9}
  - {type: cone, name: shaft, material: wall, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius_min: 0.2237, radius_max: 0.15, length_min: -0.6,
     length_max: 0.0}
  - {type: plane, name: bottom, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0]}
integration:
  - type: rigid_bodies
operations:
  - type: charge_layers
    footprint: {shape: cylinder, center: [0.0, 0.0], radius: 0.15}
    base: 0.0
    layers:
      - {material: pellet, count: 40000, size: {kind: constant, diameter: 0.005}}
    when: {kind: at, time: [0.5]}
    fill_fraction: 0.25
    name: layers
  - type: move_walls
    walls: [bottom]
    velocity: [0.0, 0.0, {kind: ramp, start: 1.5, end: 1.55, from: 0.0, to: -0.06}]
  - {type: mass_balance}
analyses:
  - type: region_count
    name: virtual_boxes
    materials: [pellet]
    heights_from: [coke]
    regions:
      overall: {shape: cylinder, center: [0.0, 0.0], radius: 0.25, z_min: 0.0, z_max: 0.05}
      centre: {shape: cylinder, center: [0.0, 0.0], radius: 0.081, z_min: 0.0, z_max: 0.05}
      wall: {shape: cylinder, center: [0.0, 0.0], radius: 0.25, inner_radius: 0.104,
             z_min: 0.0, z_max: 0.05}
  - {type: percolation_velocity, materials: [pellet], bed: [coke]}
  - {type: layer_heights, name: coke_layer, materials: [coke]}
  - {type: layer_heights, name: pellet_layer, materials: [pellet]}
  - type: tracer_timeline
    name: interface
    materials: [pellet, coke]
    section: {shape: slab, point: [0.0, 0.0, 0.0], normal: [0.0, 1.0, 0.0], thickness: 0.02}
    axis: [1.0, 0.0, 0.0]
    bins: [-0.225, -0.2, -0.175, -0.15, -0.125, -0.1, -0.075, -0.05, -0.025, 0.0, 0.025,
           0.05, 0.075, 0.1, 0.125, 0.15, 0.175, 0.2, 0.225]
gravity: [0.0, 0.0, -9.81]
run:
  dt: 2.0e-5          # pellets' Rayleigh time 1.8e-4 s
  duration: 11.6
  impact_speed: 2.0   # the pellet layer falls ~0.1 m onto the coke
output:
  path: expanding_shaft_full.nc
  every: 0.1
# One grid point per shaft angle, x 3 replicates (seeds 4, 5, 6): the cone's radius
# 0.2 m below the throat, 0.065 + 0.2 x tan(90 degrees - angle) m
sweep:
  output: expanding_shaft_full_sweep
  axes:
    - name: shaft_angle
      cases:
        - {label: deg90, set: {"walls[1].radius_min": 0.15}}
        - {label: deg86_5, set: {"walls[1].radius_min": 0.1867}}
        - {label: deg83, set: {"walls[1].radius_min": 0.2237}}
  replicates: 1
  collect:
    - {group: virtual_boxes, records: all}
    - {group: coke_layer, records: all}
    - {group: interface, records: all}
