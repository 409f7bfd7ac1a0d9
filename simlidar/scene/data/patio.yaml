# The LiDARCap paper's scene 1: an open patio. The sensor stands 5 m high on a terrace, tilted
# down so that people 12-28 m away are seen head to foot (a level OS1-128 at 5 m cannot see the
# feet of a person 12 m away: its lowest beam is about -21 deg, the feet are at -22.6 deg).
name: patio
description: open patio, sensor 5 m high tilted 12 deg down, people 12-28 m away
sensor:
  mount: {x: 0.0, y: 0.0, z: 5.0, roll_deg: 0.0, pitch_deg: 12.0, yaw_deg: 0.0}
people:
  distance_m: [12.0, 28.0]
  azimuth_deg: [-25.0, 25.0]
objects:
  - {name: ground, type: ground, size: [120.0, 120.0], z: 0.0, reflectivity: 0.20}
  - {name: terrace, type: building, center: [-3.0, 0.0, 2.25], size: [6.0, 14.0, 4.5], reflectivity: 0.35}
  - {name: facade_back, type: building, center: [42.0, 0.0, 6.0], size: [4.0, 60.0, 12.0], reflectivity: 0.40}
  - {name: low_wall_left, type: wall, from: [8.0, 16.0], to: [34.0, 16.0], height: 1.0, thickness: 0.3, reflectivity: 0.45}
  - {name: low_wall_right, type: wall, from: [8.0, -16.0], to: [34.0, -16.0], height: 1.0, thickness: 0.3, reflectivity: 0.45}
  - {name: planter_1, type: box, center: [10.0, 9.0, 0.4], size: [1.2, 1.2, 0.8], class: prop, reflectivity: 0.30}
  - {name: planter_2, type: box, center: [30.0, -9.0, 0.4], size: [1.2, 1.2, 0.8], class: prop, reflectivity: 0.30}
  - {name: lamp_1, type: cylinder, center: [20.0, 15.5, 2.0], radius: 0.08, height: 4.0, class: pole, reflectivity: 0.50}
  - {name: lamp_2, type: cylinder, center: [20.0, -15.5, 2.0], radius: 0.08, height: 4.0, class: pole, reflectivity: 0.50}
  - {name: tree_1, type: mesh, file: meshes/tree.obj, translate: [36.0, 12.0, 0.0], class: vegetation, reflectivity: 0.25}
  - {name: tree_2, type: mesh, file: meshes/tree.obj, translate: [36.0, -12.0, 0.0], yaw_deg: 40.0, class: vegetation, reflectivity: 0.25}
  - {name: bench_1, type: mesh, file: meshes/bench.ply, translate: [15.0, 14.5, 0.0], class: prop, reflectivity: 0.35}
