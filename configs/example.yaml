# An example generation config: every field, with its default when left out.
# simlidar generate configs/example.yaml --out data/example --workers 2
name: example                 # dataset name (recorded in the manifest)
seed: 0                       # master seed; shard s uses numpy Generator([seed, s])
duration_s: 2.0               # length of each sequence, s (frames = duration x sensor rate)

sensors:                      # preset names, sensor YAML paths, or {preset: ..., <field overrides>}
  - lidarhuman26m
  - {preset: os1-64, columns: 1024}

scenes: [patio, courtyard]    # scene names (simlidar/scene/data/*.yaml) or scene YAML paths

motions:                      # library actions (simlidar motion list), motion files, or {name: ..., speed/amplitude/variation}
  - walking
  - {name: running, speed: 1.0}
  - waving

bodies:
  model: open                 # open, or a path to an SMPL .pkl/.npz
  population: realistic       # realistic (NHANES 2015-2018 adults, clothed), paper (LiDARHuman26M's volunteers) or mean (docs/BODY.md)
  count: 2                    # bodies drawn from the population (mean: body 0 is the mean shape)
  sigma: 1.0                  # population mean: std of the drawn betas
  betas: null                 # or an explicit list of betas lists (then count and the population's shapes are ignored)
  clothing: null              # null: the population's outfits; none; or outfits/garments drawn per person, e.g. [tshirt_jeans, top_skirt] (docs/BODY.md)
  carried: null               # things carried: null (none), or {probability: 0.3, items: [backpack, shoulder_bag]} (docs/BODY.md)

people_per_scene: 1           # people per sequence; extra people draw motion, body and placement with the shard's seed

placements:                   # distances in metres from the sensor, azimuth in degrees (world frame, 0 on +x)
  - {type: line, from: 12.0, to: 28.0}                 # approach or recede in a straight line
  - {type: standing, distance: [12.0, 28.0]}           # stand at a distance drawn from the band, facing drawn
  - {type: random_walk, min: 12.0, max: 28.0}          # wander within the band
  # - {type: circle, radius: 15.0}

repeats: 1                    # seeds per combination

simulation:
  block_columns: 1            # rolling shutter: columns sharing one body pose (1 = every column its own pose; 8 = 0.39 ms at 2048x10)
  backend: default            # static-scene ray caster: default (mitsuba, the fastest), mitsuba, embree or open3d
  noise: true                 # range noise, ray drop and weak-return drop from the sensor YAML
  store: people               # only people's points (small files), or "all" (the default: every return)
  scope: all                  # all: simulate whole sweeps; people: only the columns around people (faster)
  store_vertices: false       # also store posed vertices per frame and person
  reflectivity: [0.3, 0.7]    # band of clothing reflectivity drawn per person
  people_caster: auto         # auto: the compiled angular caster (static rotating sensor), else the compiled clustered caster;
                              # or any registered people caster: angular, angular-numpy, clustered, bvh, warp (batched, GPU if seen)

export:
  lidarcap: true              # write lidarcap_train.hdf5 / lidarcap_test.hdf5
  test_fraction: 0.25         # fraction of motions and of bodies held out for test
  full_joints: official       # official (J_regressor x posed vertices, beta = 0, no translation), fk (FK skeleton) or posed
  min_points: 1               # frames with fewer person points end a LiDARCap sequence
  crop: exact                 # exact: the person's points; realistic: a tracker's box, ground removed (needs store: all)
  crop_margin_m: 0.3          # realistic crop: margin of the box around the person's joints, m
  ground_threshold_m: 0.1     # realistic crop: points this close to the fitted ground plane are dropped, m
