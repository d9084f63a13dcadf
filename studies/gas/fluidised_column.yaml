# A bed of 392 glass-like beads (4 mm, 1000 kg/m^3) fluidised by air in a 30 x 30 mm
# column: unresolved CFD-DEM (gas type unresolved, Model A, Gidaspow's Ergun / Wen-Yu drag),
# a CFD step every 4 DEM steps, air blown in through the whole floor at 2.07 m/s, twice
# Wen and Yu's minimum fluidisation velocity for these beads (1.03 m/s). The beads rain
# in and the gas lifts them: the pressure drop across the bed levels at the bed's weight
# per area, 143 Pa (tests/validation/test_fluidisation.py checks it from 0.35 to 2 U_mf).
# The gas fields (void fraction, velocity, pressure, momentum exchange) are in group gas
# of the output, along its own cell_x, cell_y, cell_z; the force of the gas on each bead
# is the per-particle variable fluid_force.
#   granflow run studies/gas/fluidised_column.yaml
name: fluidised-column
seed: 3
materials:
  beads: {density: 1000.0, youngs_modulus: 3.0e5, poissons_ratio: 0.25}  # soft: dt 1e-4 s
interaction_defaults: {restitution: 0.3, friction: 0.1}
contact: {type: hertz_mindlin}
particles:
  - type: random_fill
    material: beads
    count: 392
    size: {kind: constant, diameter: 0.004}
    region: {shape: box, lower: [0.0, 0.0, 0.0], upper: [0.03, 0.03, 0.07]}
walls:
  - {type: box, name: column, material: beads, lower: [0.0, 0.0, 0.0], upper: [0.03, 0.03, 0.2]}
drag: {type: ergun_wen_yu}
gas:
  type: unresolved
  density: 1.2          # air [kg/m^3]
  viscosity: 1.8e-5     # [Pa s]
  model: A
  coupling_interval: 4   # CFD step 0.4 ms: within Yang and Ding's bound (half a cell's transit)
  grid:
    lower: [0.0, 0.0, 0.0]
    upper: [0.03, 0.03, 0.2]
    cells: [1, 1, 40]   # 5 mm cells: 1.25 bead diameters
    mapping: divided
  boundaries:
    z_min: {kind: inlet, superficial_velocity: 2.07}
    z_max: {kind: outlet, pressure: 0.0}
run:
  dt: 1.0e-4
  duration: 1.0
output:
  path: fluidised_column.nc
  every: 0.01
