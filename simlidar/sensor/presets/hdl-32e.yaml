# Velodyne HDL-32E. Beam table: ros-drivers/velodyne 32db.yaml (laser_id order).
# Timing (HDL-32E manual): 32 lasers fired 1.152 us apart, 46.08 us per firing cycle ->
# 0.1 s / 46.08 us = 2170.1 -> 2170 columns at 10 Hz (694,400 points/s; datasheet ~694,272). Range 100 m, sigma ~2 cm.
name: hdl-32e
source: ros-drivers/velodyne velodyne_pointcloud/params/32db.yaml
elevation_deg: [-30.67, -9.3299999, -29.33, -8.0, -28.0, -6.6700001, -26.67, -5.3299999, -25.33, -4.0,
  -24.0, -2.6700001, -22.67, -1.33, -21.33, 0.0, -20.0, 1.33, -18.67, 2.6700001, -17.33, 4.0, -16.0, 5.3299999,
  -14.67, 6.6700001, -13.33, 8.0, -12.0, 9.3299999, -10.67, 10.67]
azimuth_offset_deg: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
firing_offset_us: [0.0, 1.152, 2.304, 3.456, 4.608, 5.76, 6.912, 8.064, 9.216, 10.368, 11.52, 12.672,
  13.824, 14.976, 16.128, 17.28, 18.432, 19.584, 20.736, 21.888, 23.04, 24.192, 25.344, 26.496, 27.648,
  28.8, 29.952, 31.104, 32.256, 33.408, 34.56, 35.712]
beam_origin_offset_m: 0.0
columns: 2170
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 1.0
max_range_m: 100.0
noise_sigma_a_m: 0.02
noise_sigma_b: 0.0
drop_prob: 0.01
weak_drop_intensity: 0.008
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: calibrated reflectivity since firmware 2.0 ("measures the true reflectivity of a target independent
# of laser power and distance": HDL-32E Software Version 2.0 Description, 2012; diffuse 0-100 for 0-100 %,
# retro-reflectors 101-255; v1.0 reported a laser-power level instead). Reported on [0, 1] (100 % diffuse = 1.0),
# clipped to 1 (simlidar's surfaces are diffuse). nuScenes (an HDL-32E) stores the 0-255 byte: intensity_scale: 100.
intensity_channel: reflectivity
intensity_scale: 1.0
# Beam and returns: divergence about 2.79 mrad (approximate, both axes; Velodyne HDL-32E figure).
# The sensor reports strongest, last or dual (last + strongest; the second strongest when the last is the strongest) (HDL-32E packet structure application note, dual-return blocks; approximate);
# two returns are told apart when about 1 m apart (the VLS-128 manual's figure; approximate for this model). Default: the beam-edge model (beam: thin for one thin ray), strongest.
beam: {model: edge, divergence_mrad: [2.79, 2.79]}
returns: {mode: strongest, range_resolution_m: 1.0}
