# A training set matched to KITTI's sensor (docs/LIDARCAP.md, "On real scans"): the HDL-64E on a
# car at KITTI's 1.73 m (the street scene, its mount lowered from 1.9 m), the default population
# (adults of NHANES heights in the outfit catalogue), people 5-35 m away walking, standing,
# turning, looking around, phoning, waving and side-stepping, with headings all around (walks on
# the spot facing any way, radial walks both ways, random routes near and far). The LiDARCap
# export crops each person as a real pipeline does (a box, ground removed) and keeps every
# sequence for training (test_fraction 0: the held-out set is the real scans and their matched
# simulation, `lidarcap eval-real`). 560 sequences of 6.4 s = 35,840 frames, 2,240 windows:
#   simlidar generate configs/kitti-hdl64e.yaml --out data/kitti-hdl64e --workers 2
#   lidarcap train --data data/kitti-hdl64e --out runs/kitti --recipe cpu --predict-trans
name: kitti-hdl64e
seed: 3
duration_s: 6.4
sensors: [hdl-64e]
scenes:
  - {scene: street, mount: {z: 1.73}, name: street-kitti}
motions: [walking, standing, turning_around, looking_around, phoning, waving, side_stepping]
bodies: {count: 16}
placements:
  - {type: standing, distance: [5.0, 35.0], azimuth_deg: 2.0}      # facing drawn all around; walks played on the spot
  - {type: line, from: 5.0, to: 35.0, azimuth_deg: 6.0}
  - {type: line, from: 35.0, to: 5.0, azimuth_deg: -5.0}
  - {type: random_walk, min: 5.0, max: 20.0, azimuth_deg: 0.0, span_deg: 20.0}
  - {type: random_walk, min: 20.0, max: 35.0, azimuth_deg: 0.0, span_deg: 10.0}   # the road between the parked cars
simulation: {store: all, scope: people}
export: {crop: realistic, test_fraction: 0.0}
