# Vibrated bed (seed 004, Omorodion 2019, MSc thesis, sections 5.3 and 6.2.2: Figure 31),
# REDUCED: fewer small particles, the thesis's rig and bead bed.
#
# A pipe of 14.4 cm inner diameter on a bottom sieve of 1.17 cm square openings, a
# funnel below it to a 3 cm opening, the whole rig 50 cm high (pipe 40 cm, funnel 10 cm:
# the split is not given). On the sieve a bed of 65 glass beads of 2.5 cm and 195 of
# 1.6 cm (number ratio 3:1); on top of it a layer of small 6 mm particles (0.3 g each).
# The beads fall into the pipe at t = 0, the small layer is charged on them at 0.3 s;
# from 0.5 s the rig (pipe, sieve and funnel) vibrates vertically,
# A sin(2 pi f (t - 0.5)). The small
# particles that percolate through the bed pass the sieve, the funnel and fall into a
# sampling box below it (a fixed cup).
#
# The measurement (Fig. 31, cumulative number percolated against time): plane_crossing
# at the funnel's exit plane, crossed_total and crossed_mass_total (distinct small
# particles that have passed it: cumulative number and mass), and region_count of the
# sampling box, the pipe above the sieve and the funnel.
#
# Reduced: 600 small particles (thesis ~2470), 1 s of vibration, 20 Hz at 0.6 cm here;
# the sweep below sets 10, 20, 40 and 50 Hz at 0.6 cm and 0, 0.2, 0.4 and 1.0 cm at 20 Hz.
#   granflow run studies/seeds/004_vibrated_bed/reduced.yaml
#   granflow sweep studies/seeds/004_vibrated_bed/reduced.yaml --workers 1
# Full-scale variant: vibrated_bed_full.yaml. Sieve and funnel meshes: make_meshes.py.
name: vibrated-bed-004-reduced
seed: 4
materials:
  # densities: the text gives 2.4-2.6 g/cm^3 for all; 0.3 g at 6 mm is 2650 kg/m^3.
  # Stiffness: the thesis's reduced shear modulus 1e7 Pa (Table 2) -> E = 2.5e7 Pa.
  glass: {density: 2500.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  small: {density: 2650.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  rig: {density: 1190.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
# The text gives no contact parameters for this rig: Table 2's pellet-wall values
# (restitution 0.5, rolling friction 0.01) and a glass-like friction of 0.5 everywhere.
interaction_defaults: {restitution: 0.5, friction: 0.5, rolling_friction: 0.01}
contact: {type: hertz_mindlin}
rolling: {type: constant_torque}
particles:
  - type: random_fill
    material: glass
    count: 65
    size: {kind: constant, diameter: 0.025}
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.071, z_min: 0.0, z_max: 0.28}
  - type: random_fill
    material: glass
    count: 195
    size: {kind: constant, diameter: 0.016}
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.071, z_min: 0.0, z_max: 0.28}
walls:
  # the pipe, closed at its top: at 40 Hz the vibration throws small particles above 0.4 m
  - {type: cylinder, name: pipe, material: rig, axis_point: [0.0, 0.0, 0.0],
     axis: [0.0, 0.0, 1.0], radius: 0.072, length_min: 0.0, length_max: 0.40, top: true}
  - {type: mesh, name: sieve, material: rig, path: sieve.stl}
  # the funnel: a two-sided cone mesh from r = 0.072 m at z = 0 to 0.015 m at -0.10 m
  - {type: mesh, name: funnel, material: rig, path: funnel.stl}
  # the sampling box: a fixed cup below the funnel's exit (which moves +-A with the rig)
  - {type: cylinder, name: sampling_box, material: rig, axis_point: [0.0, 0.0, -0.30],
     axis: [0.0, 0.0, 1.0], radius: 0.07, length_min: 0.0, length_max: 0.17, bottom: true}
operations:
  # the small layer charged on the bed once it has come to rest (Fig. 30, left)
  - type: charge_layers
    footprint: {shape: cylinder, center: [0.0, 0.0], radius: 0.066}
    base: 0.0
    layers:
      - {material: small, count: 600, size: {kind: constant, diameter: 0.006}}
    when: {kind: at, time: [0.3]}
    settled_speed: 0.2
    gap: 0.003
    fill_fraction: 0.2
    name: small_layer
  - type: vibrate_walls
    walls: [pipe, sieve, funnel]
    amplitude: 0.006
    frequency: 20.0
    direction: [0.0, 0.0, 1.0]
    start: 0.5
analyses:
  - type: plane_crossing
    name: passed
    materials: [small]
    point: [0.0, 0.0, -0.115]
    normal: [0.0, 0.0, -1.0]
    when: {kind: every, interval: 0.01}
  - type: region_count
    name: places
    materials: [small]
    regions:
      sampling_box: {shape: cylinder, center: [0.0, 0.0], radius: 0.07, z_min: -0.30,
                     z_max: -0.13}
      bed: {shape: cylinder, center: [0.0, 0.0], radius: 0.072, z_min: 0.0, z_max: 0.40}
      funnel: {shape: cylinder, center: [0.0, 0.0], radius: 0.072, z_min: -0.13,
               z_max: 0.0}
    when: {kind: every, interval: 0.01}
  - {type: layer_heights, name: bead_bed, materials: [glass]}
gravity: [0.0, 0.0, -9.81]
# At 20 Hz and 0.6 cm (peak acceleration 9.7 g) a 6 mm particle caught between a 2.5 cm
# bead and the sieve is pressed more than 20 % of its radius deep at the thesis's
# reduced stiffness (see the README); the guard is widened for that, not the dt.
guard: {max_overlap_fraction: 0.4}
run:
  dt: 3.0e-5          # 18 % of the small particles' Rayleigh time, 1.67e-4 s
  duration: 1.5
  impact_speed: 3.0   # a fall of 0.4 m onto the sieve, and the rig's speed
output:
  path: vibrated_bed_reduced.nc
  every: 0.02
# The sweep of Figure 31 (10, 20, 40, 50 Hz at 0.6 cm) and of the amplitude at 20 Hz
# (0: the rig at rest, the control; 0.2, 0.4, 0.6, 1.0 cm), three replicates each (seeds 4-6):
#   granflow sweep studies/seeds/004_vibrated_bed/reduced.yaml --workers 1
sweep:
  output: vibrated_bed_sweep
  axes:
    - name: case
      cases:
        - {label: f10_a6, set: {"operations[1].frequency": 10.0}}
        - {label: f20_a6, set: {"operations[1].frequency": 20.0}}
        - {label: f40_a6, set: {"operations[1].frequency": 40.0}}
        - {label: f20_a2, set: {"operations[1].amplitude": 0.002}}
        - {label: f50_a6, set: {"operations[1].frequency": 50.0}}
        - {label: f20_a0, set: {"operations[1].amplitude": 0.0}}
        - {label: f20_a4, set: {"operations[1].amplitude": 0.004}}
        - {label: f20_a10, set: {"operations[1].amplitude": 0.010}}
  replicates: 3
  collect:
    - {group: passed, records: all}
    - {group: places, records: all}
    - {group: bead_bed, records: all}
