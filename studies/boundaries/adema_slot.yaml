# Slot model of an experimental blast furnace (Adema, Yang & Boom, CFD 2009; seed 001),
# REDUCED.
#
# A vertical cross section of the furnace over its full width, 6 cm thick, periodic front
# and back (y = 0 and y = 0.06 m): particles leaving through one face come back through
# the other, so the bed is "more or less infinite" front to back. Side walls: hearth,
# bosh, belly and stack, as axisymmetric walls about a vertical axis in the mid-plane
# y = 0.03 m (cut by the slot they are flat to within 0.03^2 / (2 r) = 1.5 mm at the
# hearth). The furnace starts as a coke bed; coke and pellet layers are charged at the
# top (coke over most of the width, pellets near the two side walls, so the pellet layers
# are thickest at the wall); coke is consumed in the two raceways in front of the
# tuyeres (removal zones at a mass rate); pellets shrink from 2 to 1.5 cm and then 1 cm
# at two cohesive-zone lines and go at a third (a shrink operation); the burden descends.
# Table 1 materials: shear modulus 1e7 Pa (E = 2.5e7 Pa at nu = 0.25), density 1000 /
# 4000 kg/m^3, restitution 0.2, static friction 0.5 / 0.2, rolling friction 0.05 / 0.02,
# Hertz-Mindlin with constant-torque rolling friction (Eq. 8), dt 5e-5 s as in the paper.
#
# Reduced: the furnace at half its size and only its lower 1.3 m (hearth 0.6 m wide and
# 0.4 m high, bosh to 0.8 m wide at 0.8 m, belly to 1.0 m, the bottom of the stack; full:
# 4 m, hearth 1.2 m), particles at full size, coke as single spheres of the clump's
# volume (d_v = 28.8 mm; the paper's coke is a 7-sphere clump, 3.6 cm across), a coke
# bed of 2000 spheres at the start (the paper fills the furnace),
# layers charged every 0.5 s while the top is below the stock line at 1.25 m, 2 x 1.25
# kg/s of coke taken in the raceways from 0.8 s, the cohesive zone as three horizontal
# lines at 1.0, 0.9 and 0.8 m, 4 s simulated (80,000 steps [claim: steps.adema_slot]).
# The mass balance and the layers charged are
# record streams of the output (groups mass_balance, coke_layers, pellet_left_layers,
# pellet_right_layers), with CSV copies beside it [claim: csv.adema_slot]:
# adema_slot_mass_balance.csv, adema_slot_coke_layers.csv and so on [claim: csv.adema_slot]
# (named after the output: `-o x.nc` gives x_*.csv [claim: csv.adema_slot]).
#   granflow run studies/boundaries/adema_slot.yaml
# Full-scale variant: adema_slot_full.yaml; results and simplifications: README.md.
name: adema-slot-reduced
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
  # the initial coke bed: a loose random fill of the lower furnace that settles
  - type: random_fill
    material: coke
    size: {kind: constant, diameter: 0.0288}
    region: {shape: box, lower: [-0.4, 0.0, 0.0], upper: [0.4, 0.06, 2.65]}
    count: 2000
walls:
  - {type: cylinder, name: hearth, material: wall, axis_point: [0.0, 0.03, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.3, length_min: 0.0, length_max: 0.4, bottom: true}
  - {type: cone, name: bosh, material: wall, axis_point: [0.0, 0.03, 0.0], axis: [0.0, 0.0, 1.0],
     radius_min: 0.3, radius_max: 0.4, length_min: 0.4, length_max: 0.8}
  - {type: cylinder, name: belly, material: wall, axis_point: [0.0, 0.03, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.4, length_min: 0.8, length_max: 1.0}
  # the lower stack only (to 1.3 m, at the half-scale furnace's slope: 0.4 m radius at
  # 1.0 m to 0.325 m at 2.0 m)
  - {type: cone, name: stack, material: wall, axis_point: [0.0, 0.03, 0.0], axis: [0.0, 0.0, 1.0],
     radius_min: 0.4, radius_max: 0.3775, length_min: 1.0, length_max: 1.3}
  # extended above the furnace top to hold the charging slabs and the initial fill
  - {type: cylinder, name: throat, material: wall, axis_point: [0.0, 0.03, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.3775, length_min: 1.3, length_max: 2.7}
operations:
  - type: charge_layers   # coke over the middle 0.6 m of the 0.755 m top
    footprint: {shape: box, lower: [-0.3, 0.0], upper: [0.3, 0.06]}
    base: 0.0
    layers:
      - {material: coke, thickness: 0.08, size: {kind: constant, diameter: 0.0288}}
    repeat: null
    when: {kind: every, interval: 0.5, start: 0.8}
    stock_line: 1.25
    fill_fraction: 0.15
    name: coke_layers
    log: true
  - type: charge_layers   # pellets near the left wall
    footprint: {shape: box, lower: [-0.37, 0.0], upper: [-0.17, 0.06]}
    base: 0.0
    layers:
      - {material: pellet, thickness: 0.06, size: {kind: constant, diameter: 0.02}}
    repeat: null
    when: {kind: every, interval: 0.5, start: 0.55}
    stock_line: 1.25
    fill_fraction: 0.15
    name: pellet_left_layers
    log: true
  - type: charge_layers   # pellets near the right wall
    footprint: {shape: box, lower: [0.17, 0.0], upper: [0.37, 0.06]}
    base: 0.0
    layers:
      - {material: pellet, thickness: 0.06, size: {kind: constant, diameter: 0.02}}
    repeat: null
    when: {kind: every, interval: 0.5, start: 0.55}
    stock_line: 1.25
    fill_fraction: 0.15
    name: pellet_right_layers
    log: true
  - type: remove_zone     # left raceway, in front of the tuyere
    region: {shape: box, lower: [-0.31, -0.01, 0.22], upper: [-0.18, 0.07, 0.36]}
    materials: [coke]
    mode: mass_rate
    rate: 1.25
    order: random
    when: {kind: after, time: 0.8}
  - type: remove_zone     # right raceway
    region: {shape: box, lower: [0.18, -0.01, 0.22], upper: [0.31, 0.07, 0.36]}
    materials: [coke]
    mode: mass_rate
    rate: 1.25
    order: random
    when: {kind: after, time: 0.8}
  - type: shrink          # the cohesive zone: three lines, top to bottom
    materials: [pellet]
    keep: density
    lines:
      - {height: 1.0, radius: 0.0075}
      - {height: 0.9, radius: 0.005}
      - {height: 0.8, remove: true}
  - {type: mass_balance, log: true}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 5.0e-5          # the paper's; 15 % of the Rayleigh time of the 1 cm pellets
  duration: 4.0
  skin: 0.001         # the ghost layer (2 x 14.4 mm + skin) must fit twice in the 6 cm slot
  impact_speed: 5.0
output:
  path: adema_slot.nc
  every: 0.05
