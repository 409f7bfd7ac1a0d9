# A street for KITTI/Waymo-like settings: a car-mounted sensor 1.9 m high, a 10 m road with
# sidewalks, parked cars and facades on both sides. People walk on the sidewalks and cross.
name: street
description: street canyon, car-mounted sensor 1.9 m high, parked cars, facades; people 8-40 m away
sensor:
  mount: {x: 0.0, y: 0.0, z: 1.9, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}
people:
  distance_m: [8.0, 40.0]
  azimuth_deg: [-15.0, 15.0]
objects:
  - {name: road, type: ground, size: [200.0, 60.0], z: 0.0, reflectivity: 0.10}
  - {name: sidewalk_left, type: box, center: [0.0, 6.5, 0.075], size: [200.0, 3.0, 0.15], class: ground, reflectivity: 0.25}
  - {name: sidewalk_right, type: box, center: [0.0, -6.5, 0.075], size: [200.0, 3.0, 0.15], class: ground, reflectivity: 0.25}
  - {name: facade_left, type: building, center: [0.0, 12.0, 7.5], size: [200.0, 6.0, 15.0], reflectivity: 0.35}
  - {name: facade_right, type: building, center: [0.0, -12.0, 7.5], size: [200.0, 6.0, 15.0], reflectivity: 0.35}
  - {name: car_1_body, type: box, center: [10.0, 4.0, 0.75], size: [4.4, 1.8, 1.1], class: vehicle, reflectivity: 0.60}
  - {name: car_1_cabin, type: box, center: [9.8, 4.0, 1.6], size: [2.4, 1.7, 0.6], class: vehicle, reflectivity: 0.30}
  - {name: car_2_body, type: box, center: [22.0, -4.0, 0.75], size: [4.6, 1.9, 1.1], class: vehicle, reflectivity: 0.60}
  - {name: car_2_cabin, type: box, center: [21.7, -4.0, 1.6], size: [2.5, 1.8, 0.6], class: vehicle, reflectivity: 0.30}
  - {name: car_3_body, type: box, center: [-12.0, 4.0, 0.75], size: [4.4, 1.8, 1.1], class: vehicle, reflectivity: 0.60}
  - {name: car_3_cabin, type: box, center: [-12.2, 4.0, 1.6], size: [2.4, 1.7, 0.6], class: vehicle, reflectivity: 0.30}
  - {name: pole_1, type: cylinder, center: [16.0, 5.6, 3.0], radius: 0.1, height: 6.0, class: pole, reflectivity: 0.50}
  - {name: pole_2, type: cylinder, center: [36.0, -5.6, 3.0], radius: 0.1, height: 6.0, class: pole, reflectivity: 0.50}
  - {name: tree_1, type: mesh, file: meshes/tree.obj, translate: [28.0, 6.8, 0.15], class: vegetation, reflectivity: 0.25}
