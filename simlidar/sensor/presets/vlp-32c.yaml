# Velodyne VLP-32C (Ultra Puck). Beam table: ros-drivers/velodyne VeloView-VLP-32C.yaml (laser_id order).
# Timing (VLP-32C manual, ros driver 32C timing): lasers fire in pairs, 16 firing groups 2.304 us apart,
# 55.296 us per sequence -> 0.1 s / 55.296 us = 1808.4 -> 1808 columns at 10 Hz. Range 200 m, sigma ~3 cm.
name: vlp-32c
source: ros-drivers/velodyne velodyne_pointcloud/params/VeloView-VLP-32C.yaml
elevation_deg: [-25.0, -1.0, -1.667, -15.639, -11.31, 0.0, -0.667, -8.843, -7.254, 0.333, -0.333, -6.148,
  -5.333, 1.333, 0.667, -4.0, -4.667, 1.667, 1.0, -3.667, -3.333, 3.333, 2.333, -2.667, -3.0, 7.0, 4.667,
  -2.333, -2.0, 15.0, 10.333, -1.333]
azimuth_offset_deg: [-1.4, 4.2, -1.4, 1.4, -1.4, 1.4, -4.2, 1.4, -1.4, 4.2, -1.4, 1.4, -4.2, 1.4, -4.2,
  1.4, -1.4, 4.2, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4, -1.4, 1.4, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4]
firing_offset_us: [0.0, 0.0, 2.304, 2.304, 4.608, 4.608, 6.912, 6.912, 9.216, 9.216, 11.52, 11.52, 13.824,
  13.824, 16.128, 16.128, 18.432, 18.432, 20.736, 20.736, 23.04, 23.04, 25.344, 25.344, 27.648, 27.648,
  29.952, 29.952, 32.256, 32.256, 34.56, 34.56]
beam_origin_offset_m: 0.0
columns: 1808
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 0.5
max_range_m: 200.0
noise_sigma_a_m: 0.03
noise_sigma_b: 0.0
drop_prob: 0.01
weak_drop_intensity: 0.002
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: Velodyne's calibrated reflectivity, range- and power-independent (VLP-32C user manual, Calibrated
# Reflectivity, the VLP-16 manual's wording): 0-100 for diffuse reflectors of 0-100 %, 101-255 retro-reflectors.
# Reported on [0, 1] (100 % diffuse = 1.0; native byte = 100 x value), clipped to 1 (simlidar's surfaces are
# diffuse); intensity_scale: 100 gives the native byte.
intensity_channel: reflectivity
intensity_scale: 1.0
# Beam and returns: divergence about 3 mrad horizontal x 1.5 mrad vertical (approximate: Velodyne's figure for the
# VLP-16 / VLS-128 family). The sensor reports strongest, last or dual (last + strongest; the second strongest when the last is the strongest) (VLP-32C manual ch. 9);
# two returns are told apart when about 1 m apart (the VLS-128 manual's figure; approximate for this model). Default: the beam-edge model (beam: thin for one thin ray), strongest.
beam: {model: edge, divergence_mrad: [3.0, 1.5]}
returns: {mode: strongest, range_resolution_m: 1.0}
