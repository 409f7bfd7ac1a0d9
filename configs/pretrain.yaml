# Pretraining data for LiDARCap across sensors, bodies, motions and distances (docs/LIDARCAP.md).
# simlidar generate configs/pretrain.yaml --out data/pretrain --workers 8 --engine ray
name: pretrain
seed: 1
duration_s: 6.4
sensors: [lidarhuman26m, os1-64, vls-128, hdl-64e, {preset: os1-128, columns: 1024}]
scenes: [patio, courtyard, open-field]
motions: [walking, running, waving, jumping, squatting, boxing, bowing, phoning, clapping, kicking,
          lunging, stretching, jumping_jacks, arm_circles, raising_hands, picking_up, side_stepping,
          turning_around, sitting_down, swimming]
bodies: {model: open, count: 8}
placements:
  - {type: line, from: 12.0, to: 28.0}
  - {type: standing, distance: [12.0, 28.0]}
  - {type: random_walk, min: 12.0, max: 28.0}
simulation: {store: people}
export: {test_fraction: 0.2}
