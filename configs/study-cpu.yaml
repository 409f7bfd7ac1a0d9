# The cross-sensor study, CPU-sized: does multi-sensor synthetic training make LiDARCap robust
# across sensors and distances? (docs/STUDY.md). About an hour on 2 CPU cores:
#   lidarcap study configs/study-cpu.yaml --out runs/study-cpu
name: study-cpu
seeds: [0, 1, 2]              # each seed: its own data, training seed and test people (the spread)
train:                        # training sets: one sensor each, and their mix (the same 240 sequences each)
  vlp-32c: {sensors: [vlp-32c], repeats: 3}
  os1-64: {sensors: [os1-64], repeats: 3}
  lidarhuman26m: {sensors: [lidarhuman26m], repeats: 3}
  mix: {sensors: [vlp-32c, os1-64, lidarhuman26m], repeats: 1}
test_sensors: [vlp-32c, os1-64, lidarhuman26m, hdl-64e]   # hdl-64e: no model saw it
distances: [12.0, 20.0, 28.0]
data:                         # per set: 10 actions x 4 clothed bodies x 2 placements x 3 = 240 sequences of
  scenes: [open-field]        # 3.2 s = 480 training windows of 16 frames
  motions: [walking, running, side_stepping, waving, boxing, squatting, jumping_jacks, picking_up, arm_circles, bowing]
  bodies: 4
  clothing: [tshirt_jeans, tshirt_shorts, sweater_trousers, coat_trousers, dark_coat, top_skirt]
  duration_s: 3.2
  placements:
    - {type: standing, distance: [12.0, 28.0]}
    - {type: random_walk, min: 12.0, max: 28.0, span_deg: 20.0}
test:                         # matched test sets (lidarcap stress): 3 unseen clothed people per seed, 4 of the actions
  motions: [walking, waving, squatting, jumping_jacks]
  frames: 32
  bodies: 3
  scene: open-field
model:                        # lidarcap train --recipe cpu (docs/LIDARCAP.md), 6 epochs of the 480 windows
  recipe: cpu
  epochs: 6
device: cpu
workers: 2
