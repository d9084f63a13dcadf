# Top pressure on a descending coke-pellet layer pair (seed 004, Omorodion 2019, MSc
# thesis, section 6.2.1 "Effect of Pressure", Figures 25-28), REDUCED.
#
# The layer pair of studies/seeds/004_percolation/reduced.yaml (the thesis's four coke
# shapes, d_v 20 mm; 5 mm pellets: size ratio 1:4; Table 2's materials) in a 0.10 m
# square shaft, with a lid on the pellet layer that holds a set pressure while the bottom
# plate carries the pair down at 0.06 m/s. The thesis pressed its layers with a "piston"
# moved faster (0.075 m/s) than the bottom (0.06 m/s), whose pressure decayed as EDEM
# moved it in steps (Fig. 25), and then with material charged on that plate (Fig. 26);
# here the lid is a servo_wall: it crosses the gap to the pellets at approach_speed, then
# a proportional-integral law holds the pressure as the pair descends.
# Timeline: coke falls onto the plate (0-0.2 s), the pellet layer is charged at 0.2 s and
# collapses onto it, the lid leaves 0.135 m at 0.35 s and meets the pellets at ~0.55 s,
# the bottom ramps to 0.06 m/s over 0.7-0.75 s and the pair
# descends 0.6 s (3.3 cm).
# The measurement (Fig. 27: "increasing top pressure on the burden increases the extent
# of percolation"): region_count of the pellets in boxes descending with the coke layer
# (heights_from: [coke], from its lowest sphere bottom to 0.035 m up), as in seed 004's
# percolation study; the pressure on the lid (record stream servo_lid) and on the bottom
# plate (wall_force of `bottom` in the frames, over the 0.01 m^2 section).
#   granflow run studies/seeds/004_top_pressure/reduced.yaml
#   granflow sweep studies/seeds/004_top_pressure/reduced.yaml --workers 2
# Full-scale variant: full.yaml.
name: top-pressure-004-reduced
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
  # the lid: above the pellets' insertion slab (bed top + 0.015 / 0.25 = ~0.125 m)
  - {type: plane, name: lid, material: wall, point: [0.0, 0.0, 0.135], normal: [0.0, 0.0, -1.0]}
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
  - type: servo_wall
    walls: [lid]
    direction: [0.0, 0.0, -1.0]
    # [Pa] the target rises from 0 once the lid has met the pellets (~0.55 s) to the swept
    # value (0, 250, 500, 1000 Pa below) by 0.7 s, when the descent starts: a lid pressing
    # at once towards 8 kPa drove into the top pellets at max_speed before the bed's
    # stress could answer (20 % overlaps at 0.6 s in both replicates)
    # The study asks 500 Pa: at 1000 Pa two of the three seeds (4, 6) now stop by the
    # overlap guard, a pellet loaded to 20 % by the lid (README: the rerun).
    pressure: {kind: ramp, start: 0.55, end: 0.7, from: 0.0, to: 500.0}
    area: 0.01                # [m^2] the shaft's section
    # the bed under the lid: K ~ 2e4 N/m (the servo test's bed, 1.9e3 N/m, scaled by
    # E^(2/3), area and height), so gain 0.01 m/s/N gives tau = 1 / (gain K) ~ 5 ms (some
    # 15 pellet contact times); the integral (<= gain / (4 tau)) follows the bed's descent
    # without a steady lag. No feed forward: the walls (friction 1.0) hold the bed back,
    # so its top descends slower than the bottom plate, and a lid fed the plate's speed
    # pressed into it (1.1 kPa on a 0 Pa target after 0.2 s of descent, then a 20 %
    # overlap stopped the run).
    gain: 0.01
    integral_gain: 0.5
    max_speed: 0.3
    approach_speed: 0.3       # 0.135 -> ~0.07 m in ~0.2 s; the pellets see a 0.3 m/s plate
    start: 0.35
    name: servo_lid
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
  path: top_pressure_reduced.nc
  every: 0.025
# Fig. 27: the top pressure swept; three replicates each (seeds 4, 5, 6; the beds are
# the same up to the lid's first contact):
#   granflow sweep studies/seeds/004_top_pressure/reduced.yaml --workers 2
sweep:
  output: top_pressure_sweep
  axes:
    - {name: top_pressure, path: "operations[2].pressure.to", values: [0.0, 250.0, 500.0, 1000.0]}
  replicates: 3
  collect:
    - {group: virtual_boxes, records: all}
    - {group: servo_lid, records: all}
    - {group: coke_layer, records: all}
    - {group: pellet_layer, records: all}
