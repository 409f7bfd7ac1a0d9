# The cross-sensor study cut to fit one short GPU session (docs/STUDY.md, "On a GPU"): the
# official model (lidarcap train --recipe official, full width) on the CPU study's data (480
# windows per set, 3 seeds), batch 32 with the learning rate scaled by 4, 15 epochs. Sized, not
# measured (no GPU was lent when it was written): about 10 minutes on one H100 is the aim.
#   lidarcap study configs/study-gpu-cut.yaml --out runs/study-gpu-cut --device cuda
name: study-gpu-cut
seeds: [0, 1, 2]
train:
  vlp-32c: {sensors: [vlp-32c], repeats: 3}
  os1-64: {sensors: [os1-64], repeats: 3}
  lidarhuman26m: {sensors: [lidarhuman26m], repeats: 3}
  mix: {sensors: [vlp-32c, os1-64, lidarhuman26m], repeats: 1}
test_sensors: [vlp-32c, os1-64, lidarhuman26m, hdl-64e]
distances: [12.0, 20.0, 28.0]
data:
  scenes: [open-field]
  motions: [walking, running, side_stepping, waving, boxing, squatting, jumping_jacks, picking_up, arm_circles, bowing]
  bodies: 4
  clothing: [tshirt_jeans, tshirt_shorts, sweater_trousers, coat_trousers, dark_coat, top_skirt]
  duration_s: 3.2
  placements:
    - {type: standing, distance: [12.0, 28.0]}
    - {type: random_walk, min: 12.0, max: 28.0, span_deg: 20.0}
test:
  motions: [walking, waving, squatting, jumping_jacks]
  frames: 32
  bodies: 3
  scene: open-field
model:
  recipe: official
  batch_size: 32
  lr: 0.0004
  epochs: 15
device: cuda
workers: 16
