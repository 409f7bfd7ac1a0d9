# A KITTI-like drive-by (docs/GENERATE.md, "Moving sensors"): an HDL-64E on a car driving down the
# street scene at 10 m/s; pedestrians walk along the sidewalks ahead or stand by the road. Every
# point is in the sensor frame of its own firing instant (ego-motion distorts each sweep);
# simlidar.formats.points_in_world(sequence, frame) undoes it exactly.
name: drive-by
seed: 0
duration_s: 1.0
sensors:
  - {preset: hdl-64e, columns: 1024, platform: {type: linear, speed_mps: 10.0}}
scenes: [street]
motions: [walking, waving]
people_per_scene: 2
placements:
  - {type: line, from: 14.0, to: 22.0, azimuth_deg: 8.0}
  - {type: standing, distance: [14.0, 28.0], azimuth_deg: -6.0}
simulation:
  block_columns: 8            # rolling-shutter blocks of 8 columns: each block sees the people in one pose
  store: all
export:
  lidarcap: false
