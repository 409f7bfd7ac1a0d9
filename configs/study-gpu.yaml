# The cross-sensor study at the official sizes, for a GPU (docs/STUDY.md):
#   lidarcap study configs/study-gpu.yaml --out runs/study-gpu --device cuda
name: study-gpu
seeds: [0, 1, 2]
train:
  vlp-32c: {sensors: [vlp-32c], repeats: 12}
  os1-64: {sensors: [os1-64], repeats: 12}
  lidarhuman26m: {sensors: [lidarhuman26m], repeats: 12}
  mix: {sensors: [vlp-32c, os1-64, lidarhuman26m], repeats: 4}
test_sensors: [vlp-32c, os1-64, lidarhuman26m, hdl-64e, os0-128]
distances: [12.0, 16.0, 20.0, 24.0, 28.0]
data:
  scenes: [open-field]
  motions: [walking, running, waving, boxing, squatting, jumping_jacks, picking_up, lunging, kicking, clapping]
  bodies: 6
  duration_s: 6.4
  placements:
    - {type: standing, distance: [12.0, 28.0]}
    - {type: line, from: 12.0, to: 28.0}
test:
  motions: [walking, waving, boxing, squatting, jumping_jacks, picking_up]
  frames: 64
  bodies: 3
  scene: open-field
model:                        # lidarcap train --recipe official, with the official augmentation
  recipe: official
  augment: true
device: cuda
workers: 8
