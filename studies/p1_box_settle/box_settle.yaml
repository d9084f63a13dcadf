# Peer benchmark P1 "box-settle": 19,360 spheres (d = 4 mm) on a jittered lattice
# collapse into a dense bed in a 0.1 x 0.1 m box with five walls. The same case as
# box_settle.liggghts of the peer benchmarks: Hertz-Mindlin with tangential history,
# no rolling friction, dt = 2e-5 s, 15,000 settle steps + 5,000 dense steps, skin 0.8 mm.
name: p1-box-settle
seed: 12345
materials:
  beads: {density: 2500.0, youngs_modulus: 5.0e6, poissons_ratio: 0.25}
interactions:
  - materials: [beads, beads]
    restitution: 0.5
    friction: 0.5
contact:
  type: hertz_mindlin
particles:
  - {type: csv, path: box_settle.csv, material: beads}
walls:
  - {type: box, name: box, lower: [0.0, 0.0, 0.0], upper: [0.1, 0.1, 0.2], open_top: true,
     material: beads}
gravity: [0.0, 0.0, -9.81]
run:
  dt: 2.0e-5
  steps: 20000
  skin: 0.0008
output:
  path: p1_box_settle.nc
  every_steps: 1000
