# Slot model of an experimental blast furnace (Adema, Yang & Boom, CFD 2009; seed 001),
# FULL SCALE (DEM only: the paper's "solid particles only" case, Figure 4(b)).
#
# The lower 4 m of an experimental blast furnace, cut over its full width as a slot 6 cm
# thick with periodic front and back planes (y = 0 and 0.06 m). Hearth 1.2 m wide and
# 0.8 m high, bosh widening to 1.6 m at 1.6 m, belly 1.6 m wide to 2.0 m, stack narrowing
# to 1.3 m at the top (4.0 m); the paper gives the height, the hearth width and the
# thickness (Figure 2 is not in the text): the other dimensions are our choice, sized so
# the furnace holds the paper's burden (~10,500 coke and ~13,500 pellets). The side walls
# are axisymmetric walls about a vertical axis in the mid-plane y = 0.03 m: cut by the
# slot they are flat to within 0.03^2 / (2 r) = 0.75 mm.
#
# As in the paper: the furnace is first filled with coke (a loose random fill that
# settles, then 13 coke layers from 1.0 to 5.8 s up to about the stock
# line at 3.85 m), then the first pellet layer is charged (6.0 s) and coke and pellets
# follow in turn whenever the top is below the stock line, coke over most of the width
# and pellets near the two side walls (thicker pellet layers at the wall). Coke goes in
# the two raceways in front of the tuyeres (0.25 m deep, 0.45-0.72 m high) at 1.6 kg/s
# each from 6.0 s: the paper removed ~12,400 coke clumps of 12.5 g in 48.9 s. Pellets
# shrink from 2 cm to 1.5 cm at 2.0 m and to 1 cm at 1.8 m (keeping their density; the
# mass lost is "consumed" in the mass balance) and are removed at 1.6 m. Table 1
# materials and the paper's dt of 5e-5 s. 56 s simulated (50 s of removal), 1.12e6
# steps [claim: steps.adema_slot_full] with the paper's burden of ~24,000 particles. The
# reduced variant is adema_slot.yaml.
#
# Simplified against the paper: coke is a single sphere of the clump's volume (d_v =
# 28.8 mm) instead of the 7-sphere clump (charging inserts spheres only), the cohesive
# zone lines are horizontal, no gas (the DEM-CFD coupled case of the paper needs a CFD
# coupling granflow does not have yet).
name: adema-slot-full
seed: 2009
materials:
  coke: {density: 1000.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  pellet: {density: 4000.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  wall: {density: 7800.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
interactions:  # Table 1; coke-pellet and the walls are not in the paper (see README)
  - {materials: [coke, coke], restitution: 0.2, friction: 0.5, rolling_friction: 0.05}
  - {materials: [pellet, pellet], restitution: 0.2, friction: 0.2, rolling_friction: 0.02}
  - {materials: [coke, pellet], restitution: 0.2, friction: 0.35, rolling_friction: 0.035}
  - {materials: [coke, wall], restitution: 0.2, friction: 0.5, rolling_friction: 0.05}
  - {materials: [pellet, wall], restitution: 0.2, friction: 0.2, rolling_friction: 0.02}
contact: {type: hertz_mindlin}
rolling: {type: constant_torque}
periodic: {y: [0.0, 0.06]}
particles:
  # the coke bed, first part: a loose random fill of the furnace that settles
  - type: random_fill
    material: coke
    size: {kind: constant, diameter: 0.0288}
    region: {shape: box, lower: [-0.8, 0.0, 0.0], upper: [0.8, 0.06, 4.0]}
    count: 6500
walls:
  - {type: cylinder, name: hearth, material: wall, axis_point: [0.0, 0.03, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.6, length_min: 0.0, length_max: 0.8, bottom: true}
  - {type: cone, name: bosh, material: wall, axis_point: [0.0, 0.03, 0.0], axis: [0.0, 0.0, 1.0],
     radius_min: 0.6, radius_max: 0.8, length_min: 0.8, length_max: 1.6}
  - {type: cylinder, name: belly, material: wall, axis_point: [0.0, 0.03, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.8, length_min: 1.6, length_max: 2.0}
  - {type: cone, name: stack, material: wall, axis_point: [0.0, 0.03, 0.0], axis: [0.0, 0.0, 1.0],
     radius_min: 0.8, radius_max: 0.65, length_min: 2.0, length_max: 4.0}
  # extended above the furnace top (4 m) to hold the charging slabs
  - {type: cylinder, name: throat, material: wall, axis_point: [0.0, 0.03, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.65, length_min: 4.0, length_max: 5.2}
operations:
  - type: charge_layers   # the coke bed, second part: coke layers up to the stock line
    footprint: {shape: box, lower: [-0.58, 0.0], upper: [0.58, 0.06]}
    base: 0.0
    layers:
      - {material: coke, thickness: 0.2, size: {kind: constant, diameter: 0.0288}}
    repeat: 13
    when: {kind: every, interval: 0.4, start: 1.0}
    stock_line: 3.85
    fill_fraction: 0.15
    name: coke_bed_layers
    log: true
  - type: charge_layers   # burden coke over the middle 1.1 m of the 1.3 m top
    footprint: {shape: box, lower: [-0.55, 0.0], upper: [0.55, 0.06]}
    base: 0.0
    layers:
      - {material: coke, thickness: 0.15, size: {kind: constant, diameter: 0.0288}}
    repeat: null
    when: {kind: every, interval: 1.0, start: 6.5}
    stock_line: 3.85
    fill_fraction: 0.15
    name: coke_layers
    log: true
  - type: charge_layers   # pellets near the left wall
    footprint: {shape: box, lower: [-0.64, 0.0], upper: [-0.3, 0.06]}
    base: 0.0
    layers:
      - {material: pellet, thickness: 0.1, size: {kind: constant, diameter: 0.02}}
    repeat: null
    when: {kind: every, interval: 1.0, start: 6.0}
    stock_line: 3.85
    fill_fraction: 0.15
    name: pellet_left_layers
    log: true
  - type: charge_layers   # pellets near the right wall
    footprint: {shape: box, lower: [0.3, 0.0], upper: [0.64, 0.06]}
    base: 0.0
    layers:
      - {material: pellet, thickness: 0.1, size: {kind: constant, diameter: 0.02}}
    repeat: null
    when: {kind: every, interval: 1.0, start: 6.0}
    stock_line: 3.85
    fill_fraction: 0.15
    name: pellet_right_layers
    log: true
  - type: remove_zone     # left raceway, in front of the tuyere
    region: {shape: box, lower: [-0.61, -0.01, 0.45], upper: [-0.36, 0.07, 0.72]}
    materials: [coke]
    mode: mass_rate
    rate: 1.6
    order: random
    when: {kind: after, time: 6.0}
  - type: remove_zone     # right raceway
    region: {shape: box, lower: [0.36, -0.01, 0.45], upper: [0.61, 0.07, 0.72]}
    materials: [coke]
    mode: mass_rate
    rate: 1.6
    order: random
    when: {kind: after, time: 6.0}
  - type: shrink          # the cohesive zone: three lines, top to bottom
    materials: [pellet]
    keep: density
    lines:
      - {height: 2.0, radius: 0.0075}
      - {height: 1.8, radius: 0.005}
      - {height: 1.6, remove: true}
  - {type: mass_balance, log: true}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 5.0e-5          # the paper's; 15 % of the Rayleigh time of the 1 cm pellets
  duration: 56.0
  skin: 0.001         # the ghost layer (2 x 14.4 mm + skin) must fit twice in the 6 cm slot
  impact_speed: 7.0
output:
  path: adema_slot_full.nc
  every: 0.5
