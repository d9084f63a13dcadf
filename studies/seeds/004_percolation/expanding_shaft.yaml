# Percolation in an expanding shaft (seed 004, Omorodion 2019, MSc thesis, section
# 6.1.3: Figures 23 and 24), REDUCED, three seeds (4, 5, 6) per shaft angle.
#
# The layer pair of reduced.yaml (multi-sphere coke d_v 20 mm: size ratio 1:4; 5 mm
# pellets) is formed in a vertical throat, a cylinder of 0.13 m diameter above z = 0,
# on a plate at z = 0; from 0.5 s the plate descends at 0.06 m/s and carries the layers
# down into the shaft below z = 0, a cone widening downwards: shaft angle 90 degrees
# (vertical wall, no expansion), 86.5 and 83 degrees (the wall 3.5 and 7 degrees off
# vertical; the sweep below sets the cone's radius 0.2 m below the throat). The same
# virtual boxes (region_count with heights_from: [coke], now a centre cylinder and a
# wall annulus) count the pellets in the coke layer; tracer_timeline gives the mean
# height of each material per 15 mm of x in the section y = 0 +- 1 cm, the U-shaped
# interface at the wall (Fig. 24).
#   granflow sweep studies/seeds/004_percolation/expanding_shaft.yaml --workers 1
#   python studies/seeds/004_percolation/shaft_report.py \
#       --sweep expanding_shaft_sweep/expanding_shaft.nc
name: percolation-004-expanding-shaft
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
  # coke: 4 x 17 bodies of d_v 20 mm, the coke of reduced.yaml per area of the throat
  - &coke
    type: bodies
    material: coke
    template: {kind: builtin, name: coke_a}
    count: 17
    size: {kind: normal, of: diameter, mean: 0.020, std: 0.001, cap: 0.25}
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.065, z_min: 0.0, z_max: 0.14}
  - {<<: *coke, template: {kind: builtin, name: coke_b}}
  - {<<: *coke, template: {kind: builtin, name: coke_c}}
  - {<<: *coke, template: {kind: builtin, name: coke_d}}
walls:
  - {type: cylinder, name: throat, material: wall, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.065, length_min: 0.0, length_max: 0.3}
  - {type: cone, name: shaft, material: wall, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius_min: 0.0896, radius_max: 0.065, length_min: -0.2,
     length_max: 0.0}
  - {type: plane, name: bottom, material: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0]}
integration:
  - type: rigid_bodies
operations:
  - type: charge_layers
    footprint: {shape: cylinder, center: [0.0, 0.0], radius: 0.065}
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
      overall: {shape: cylinder, center: [0.0, 0.0], radius: 0.1, z_min: 0.0, z_max: 0.035}
      centre: {shape: cylinder, center: [0.0, 0.0], radius: 0.035, z_min: 0.0, z_max: 0.035}
      wall: {shape: cylinder, center: [0.0, 0.0], radius: 0.1, inner_radius: 0.045,
             z_min: 0.0, z_max: 0.035}
  - {type: percolation_velocity, materials: [pellet], bed: [coke]}
  - {type: layer_heights, name: coke_layer, materials: [coke]}
  - {type: layer_heights, name: pellet_layer, materials: [pellet]}
  - type: tracer_timeline
    name: interface
    materials: [pellet, coke]
    section: {shape: slab, point: [0.0, 0.0, 0.0], normal: [0.0, 1.0, 0.0], thickness: 0.02}
    axis: [1.0, 0.0, 0.0]
    bins: [-0.09, -0.075, -0.06, -0.045, -0.03, -0.015, 0.0, 0.015, 0.03, 0.045, 0.06,
           0.075, 0.09]
gravity: [0.0, 0.0, -9.81]
run:
  dt: 2.0e-5          # pellets' Rayleigh time 1.8e-4 s
  duration: 1.5
  impact_speed: 2.0   # the pellet layer falls ~0.1 m onto the coke
output:
  path: expanding_shaft.nc
  every: 0.02
# One grid point per shaft angle, x 3 replicates (seeds 4, 5, 6): the cone's radius
# 0.2 m below the throat, 0.065 + 0.2 x tan(90 degrees - angle) m
sweep:
  output: expanding_shaft_sweep
  axes:
    - name: shaft_angle
      cases:
        - {label: deg90, set: {"walls[1].radius_min": 0.065}}
        - {label: deg86_5, set: {"walls[1].radius_min": 0.0772}}
        - {label: deg83, set: {"walls[1].radius_min": 0.0896}}
  replicates: 3
  collect:
    - {group: virtual_boxes, records: all}
    - {group: coke_layer, records: all}
    - {group: interface, records: all}
