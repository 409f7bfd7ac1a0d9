# The LiDARCap paper's scene 2: an open space between two buildings. The sensor is 7 m high on
# the first building's edge (on a 0.4 m mast), tilted down; people stand 14-24 m away in the space between.
name: courtyard
description: open space between two buildings, sensor 7 m high tilted 16 deg down, people 14-24 m away
sensor:
  mount: {x: 0.0, y: 0.0, z: 7.0, roll_deg: 0.0, pitch_deg: 16.0, yaw_deg: 0.0}
people:
  distance_m: [14.0, 24.0]
  azimuth_deg: [-20.0, 20.0]
objects:
  - {name: ground, type: ground, size: [120.0, 120.0], z: 0.0, reflectivity: 0.22}
  - {name: building_near, type: building, center: [-6.0, 0.0, 3.3], size: [12.0, 40.0, 6.6], reflectivity: 0.40}
  - {name: building_left, type: building, center: [20.0, 22.0, 9.0], size: [40.0, 10.0, 18.0], reflectivity: 0.40}
  - {name: building_right, type: building, center: [20.0, -22.0, 9.0], size: [40.0, 10.0, 18.0], reflectivity: 0.40}
  - {name: building_far, type: building, center: [48.0, 0.0, 8.0], size: [8.0, 54.0, 16.0], reflectivity: 0.40}
  - {name: kiosk, type: box, center: [28.0, 10.0, 1.4], size: [3.0, 2.0, 2.8], class: prop, reflectivity: 0.35}
  - {name: pole_1, type: cylinder, center: [12.0, -8.0, 2.5], radius: 0.1, height: 5.0, class: pole, reflectivity: 0.50}
  - {name: bench_1, type: mesh, file: meshes/bench.ply, translate: [26.0, -12.0, 0.0], yaw_deg: 90.0, class: prop, reflectivity: 0.35}
  - {name: tree_1, type: mesh, file: meshes/tree.obj, translate: [32.0, -10.0, 0.0], class: vegetation, reflectivity: 0.25}
