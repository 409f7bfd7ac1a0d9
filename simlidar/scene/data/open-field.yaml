# A flat open field with a few trees far away: the simplest scene, no occluders near people.
name: open-field
description: flat open field, tripod sensor 2 m high, people 5-40 m away
sensor:
  mount: {x: 0.0, y: 0.0, z: 2.0, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}
people:
  distance_m: [5.0, 40.0]
  azimuth_deg: [-60.0, 60.0]
objects:
  - {name: ground, type: ground, size: [200.0, 200.0], z: 0.0, reflectivity: 0.15, class: ground}
  - {name: tree_1, type: mesh, file: meshes/tree.obj, translate: [55.0, 20.0, 0.0], class: vegetation, reflectivity: 0.25}
  - {name: tree_2, type: mesh, file: meshes/tree.obj, translate: [60.0, -25.0, 0.0], yaw_deg: 70.0, class: vegetation, reflectivity: 0.25}
  - {name: tree_3, type: mesh, file: meshes/tree.obj, translate: [-40.0, 35.0, 0.0], class: vegetation, reflectivity: 0.25}
