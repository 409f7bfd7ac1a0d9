# Velodyne VLP-16 (Puck). Beam table: ros-drivers/velodyne VLP16db.yaml (laser_id = firing order).
# Timing (VLP-16 manual): one firing sequence = 16 lasers fired 2.304 us apart, then recharge; 55.296 us per
# sequence (a data block holds two sequences). Columns = sequences per revolution at 10 Hz:
# 0.1 s / 55.296 us = 1808.4 -> 1808 (289,280 points/s; datasheet ~300k single return).
# Range 100 m, sigma ~3 cm (datasheet).
name: vlp-16
source: ros-drivers/velodyne velodyne_pointcloud/params/VLP16db.yaml
elevation_deg: [-15.0, 1.0, -13.0, 3.0, -11.0, 5.0, -9.0, 7.0, -7.0, 9.0, -5.0, 11.0, -3.0, 13.0, -1.0,
  15.0]
azimuth_offset_deg: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
firing_offset_us: [0.0, 2.304, 4.608, 6.912, 9.216, 11.52, 13.824, 16.128, 18.432, 20.736, 23.04, 25.344,
  27.648, 29.952, 32.256, 34.56]
beam_origin_offset_m: 0.0
columns: 1808
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 0.5
max_range_m: 100.0
noise_sigma_a_m: 0.03
noise_sigma_b: 0.0
drop_prob: 0.01
weak_drop_intensity: 0.008
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: Velodyne's calibrated reflectivity, which the sensor measures "independent of laser power and
# distances involved" (VLP-16 user manual 63-9243, 6.1 Calibrated Reflectivity): a byte, 0-100 for diffuse
# reflectors of 0-100 %, 101-255 retro-reflectors. Reported here on [0, 1] (100 % diffuse = 1.0; native byte =
# 100 x value), clipped to 1 (simlidar's surfaces are diffuse); intensity_scale: 100 gives the native byte.
intensity_channel: reflectivity
intensity_scale: 1.0
# Beam and returns: divergence 3.0 mrad horizontal x 1.5 mrad vertical (approximate: the VLS-128 user
# manual 63-9483's table F-1 figure, taken as FWHM; no VLP-16 figure was found). The sensor reports strongest, last or dual (last + strongest; the second strongest when the last is the strongest) (manual ch. 9);
# two returns are told apart when about 1 m apart (the VLS-128 manual's figure; approximate for this model). Default: the beam-edge model (beam: thin for one thin ray), strongest.
beam: {model: edge, divergence_mrad: [3.0, 1.5]}
returns: {mode: strongest, range_resolution_m: 1.0}
