# A pour of Adema's 7-sphere coke (six 1.6 cm spheres around a central one, 3.6 cm
# across) into a cylinder of 0.2 m diameter, at a reduced count: 250 bodies, 1750
# sub-spheres. Materials of Adema et al. (2009), Table 1: density 1000 kg/m^3, shear
# modulus 1e7 Pa (E = 2.5e7 Pa at nu = 0.25), restitution 0.2, friction 0.5. dt = 4e-5 s,
# 16 % of the Rayleigh time of the smallest sub-spheres (Adema uses 5e-5 s for his
# nominal size). Sizes follow the thesis's coke distribution: normal, std 5 % of the mean,
# capped at +-25 %, of the volume-equivalent diameter (28.8 mm for the nominal shape).
# Rolling friction is left out: the bodies' shape resists rolling (a rolling law would
# see each sub-sphere's share of the body inertia, not the body's).
# Run:    granflow run studies/bodies/coke_pour.yaml        (about half a minute)
# Report: python studies/bodies/report.py coke_pour.nc
name: coke-pour
seed: 2009
materials:
  coke: {density: 1000.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
  steel: {density: 7800.0, youngs_modulus: 2.5e7, poissons_ratio: 0.25}
interactions:
  - {materials: [coke, coke], restitution: 0.2, friction: 0.5}
  - {materials: [coke, steel], restitution: 0.2, friction: 0.5}
contact: {type: hertz_mindlin}
particles:
  - type: bodies
    material: coke
    template: {kind: builtin, name: adema_coke7}
    count: 250
    size: {kind: normal, of: diameter, mean: 0.0288, std: 0.00144, cap: 0.25}
    region: {shape: cylinder, center: [0.0, 0.0], radius: 0.099, z_min: 0.0, z_max: 1.0}
walls:
  - {type: cylinder, name: tube, axis_point: [0, 0, 0], axis: [0, 0, 1], radius: 0.1,
     length_min: 0.0, length_max: 1.1, bottom: true, material: steel}
integration:                 # the clumps move as rigid bodies
  - type: rigid_bodies
gravity: [0.0, 0.0, -9.81]
run:
  dt: 4.0e-5
  duration: 2.0
output:
  path: coke_pour.nc
  every: 0.05
