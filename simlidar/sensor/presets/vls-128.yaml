# Velodyne VLS-128 (Alpha Prime). Beam table: ros-drivers/velodyne VLS128.yaml (laser_id order).
# Timing (ros driver VLS128 timing): 53.3 us per firing sequence, lasers fire 8 at a time in firing groups
# 2.665 us apart (group = laser_id // 8), with one maintenance slot after group 7 (lasers 64+ shift by one slot).
# Columns: 0.1 s / 53.3 us = 1876.2 -> 1876 at 10 Hz (2,401,280 points/s; datasheet ~2,401,498).
# Range 245 m, sigma ~3 cm.
name: vls-128
source: ros-drivers/velodyne velodyne_pointcloud/params/VLS128.yaml
elevation_deg: [-11.742, -1.99, 3.4, -5.29, -0.78, 4.61, -4.08, 1.31, -6.5, -1.11, 4.28, -4.41, 0.1, 6.48,
  -3.2, 2.19, -3.86, 1.53, -9.244, -1.77, 2.74, -5.95, -0.56, 4.83, -2.98, 2.41, -6.28, -0.89, 3.62, -5.07,
  0.32, 7.58, -0.34, 5.18, -3.64, 1.75, -25.0, -2.43, 2.96, -5.73, 0.54, 9.7, -2.76, 2.63, -7.65, -1.55,
  3.84, -4.85, 3.18, -5.51, -0.12, 5.73, -4.3, 1.09, -16.042, -2.21, 4.06, -4.63, 0.76, 15.0, -3.42, 1.97,
  -6.85, -1.33, -5.62, -0.23, 5.43, -3.53, 0.98, -19.582, -2.32, 3.07, -4.74, 0.65, 11.75, -2.65, 1.86,
  -7.15, -1.44, 3.95, -2.1, 3.29, -5.4, -0.01, 4.5, -4.19, 1.2, -13.565, -1.22, 4.17, -4.52, 0.87, 6.08,
  -3.31, 2.08, -6.65, 1.42, -10.346, -1.88, 3.51, -6.06, -0.67, 4.72, -3.97, 2.3, -6.39, -1.0, 4.39, -5.18,
  0.21, 6.98, -3.09, 4.98, -3.75, 1.64, -8.352, -2.54, 2.85, -5.84, -0.45, 8.43, -2.87, 2.52, -6.17, -1.66,
  3.73, -4.96, 0.43]
azimuth_offset_deg: [-6.354, -4.548, -2.732, -0.911, 0.911, 2.732, 4.548, 6.354, -6.354, -4.548, -2.732,
  -0.911, 0.911, 2.732, 4.548, 6.354, -6.354, -4.548, -2.732, -0.911, 0.911, 2.732, 4.548, 6.354, -6.354,
  -4.548, -2.732, -0.911, 0.911, 2.732, 4.548, 6.354, -6.354, -4.548, -2.732, -0.911, 0.911, 2.732, 4.548,
  6.354, -6.354, -4.548, -2.732, -0.911, 0.911, 2.732, 4.548, 6.354, -6.354, -4.548, -2.732, -0.911, 0.911,
  2.732, 4.548, 6.354, -6.354, -4.548, -2.732, -0.911, 0.911, 2.732, 4.548, 6.354, -6.354, -4.548, -2.732,
  -0.911, 0.911, 2.732, 4.548, 6.354, -6.354, -4.548, -2.732, -0.911, 0.911, 2.732, 4.548, 6.354, -6.354,
  -4.548, -2.732, -0.911, 0.911, 2.732, 4.548, 6.354, -6.354, -4.548, -2.732, -0.911, 0.911, 2.732, 4.548,
  6.354, -6.354, -4.548, -2.732, -0.911, 0.911, 2.732, 4.548, 6.354, -6.354, -4.548, -2.732, -0.911, 0.911,
  2.732, 4.548, 6.354, -6.354, -4.548, -2.732, -0.911, 0.911, 2.732, 4.548, 6.354, -6.354, -4.548, -2.732,
  -0.911, 0.911, 2.732, 4.548, 6.354]
firing_offset_us: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.665, 2.665, 2.665, 2.665, 2.665, 2.665, 2.665,
  2.665, 5.33, 5.33, 5.33, 5.33, 5.33, 5.33, 5.33, 5.33, 7.995, 7.995, 7.995, 7.995, 7.995, 7.995, 7.995,
  7.995, 10.66, 10.66, 10.66, 10.66, 10.66, 10.66, 10.66, 10.66, 13.325, 13.325, 13.325, 13.325, 13.325,
  13.325, 13.325, 13.325, 15.99, 15.99, 15.99, 15.99, 15.99, 15.99, 15.99, 15.99, 18.655, 18.655, 18.655,
  18.655, 18.655, 18.655, 18.655, 18.655, 23.985, 23.985, 23.985, 23.985, 23.985, 23.985, 23.985, 23.985,
  26.65, 26.65, 26.65, 26.65, 26.65, 26.65, 26.65, 26.65, 29.315, 29.315, 29.315, 29.315, 29.315, 29.315,
  29.315, 29.315, 31.98, 31.98, 31.98, 31.98, 31.98, 31.98, 31.98, 31.98, 34.645, 34.645, 34.645, 34.645,
  34.645, 34.645, 34.645, 34.645, 37.31, 37.31, 37.31, 37.31, 37.31, 37.31, 37.31, 37.31, 39.975, 39.975,
  39.975, 39.975, 39.975, 39.975, 39.975, 39.975, 42.64, 42.64, 42.64, 42.64, 42.64, 42.64, 42.64, 42.64]
beam_origin_offset_m: 0.0
columns: 1876
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 1.0
max_range_m: 245.0
noise_sigma_a_m: 0.03
noise_sigma_b: 0.0
drop_prob: 0.01
# detection threshold: 245 m at 10 % reflectivity (VLS-128 datasheet 63-9679 rev B, "up to 245 m (10% reflectivity)", as quoted in a driver; detection probability not stated, taken as 50 %): 0.1 (10 / 245)^2
weak_drop_intensity: 0.000167
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: Velodyne's calibrated reflectivity, "independent of laser power and distances involved" (VLS-128
# user manual 63-9483, 6.1 Calibrated Reflectivity): 0-110 for diffuse reflectors of 0-100 %, 111-255
# retro-reflectors. Reported on [0, 1] (100 % diffuse = 1.0; native byte = 110 x value), clipped to 1 (simlidar's
# surfaces are diffuse); intensity_scale: 110 gives the native byte.
intensity_channel: reflectivity
intensity_scale: 1.0
# Beam and returns: divergence 3.0 mrad horizontal x 1.5 mrad vertical (VLS-128 user manual 63-9483, table F-1;
# taken as FWHM). The sensor reports strongest, last or dual (last + strongest; the second strongest when the last is the strongest); the manual records both returns only when the two
# objects are 1 m or more apart (range_resolution_m: 1.0). Default: the beam-edge model (beam: thin for one thin ray), strongest.
beam: {model: edge, divergence_mrad: [3.0, 1.5]}
returns: {mode: strongest, range_resolution_m: 1.0}
