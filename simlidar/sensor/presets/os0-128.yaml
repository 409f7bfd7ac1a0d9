# Ouster OS0-128 (ultra-wide). Beam table: ouster_example tests/pcaps/OS-0-128_v3.0.1_1024x10.json (beam_intrinsics) (beam_altitude_angles; azimuth_offset_deg = -beam_azimuth_angles, because Ouster
# measures the beam azimuth clockwise and simlidar counter-clockwise; beam_origin_offset_m =
# lidar_origin_to_beam_origin_mm / 1000). Ouster fires all beams of a column at once (offset 0).
# Column 0 points backwards (start_azimuth 180 deg, the Ouster sensor frame's encoder origin).
# Mode 1024x10. Range 50 m; sigma 1.5 cm + 0.05 % of range.
name: os0-128
source: ouster-lidar/ouster_example tests/pcaps/OS-0-128_v3.0.1_1024x10.json
elevation_deg: [44.3, 43.75, 43.02, 42.13, 41.34, 40.76, 40.02, 39.2, 38.39, 37.81, 37.09, 36.26, 35.48,
  34.88, 34.16, 33.36, 32.57, 31.96, 31.24, 30.46, 29.68, 29.06, 28.35, 27.6, 26.82, 26.18, 25.48, 24.71,
  23.97, 23.34, 22.63, 21.88, 21.12, 20.48, 19.79, 19.06, 18.31, 17.66, 16.97, 16.22, 15.5, 14.85, 14.14,
  13.42, 12.7, 12.06, 11.35, 10.65, 9.92, 9.26, 8.58, 7.86, 7.15, 6.48, 5.79, 5.09, 4.37, 3.71, 3.02,
  2.33, 1.61, 0.94, 0.25, -0.45, -1.16, -1.83, -2.52, -3.24, -3.92, -4.59, -5.29, -6.0, -6.69, -7.38,
  -8.07, -8.76, -9.46, -10.18, -10.88, -11.54, -12.24, -12.96, -13.67, -14.35, -15.04, -15.78, -16.48,
  -17.12, -17.84, -18.6, -19.3, -19.96, -20.66, -21.4, -22.11, -22.78, -23.48, -24.27, -24.97, -25.65,
  -26.34, -27.12, -27.84, -28.5, -29.19, -30.0, -30.72, -31.37, -32.07, -32.9, -33.63, -34.28, -34.98,
  -35.82, -36.57, -37.19, -37.91, -38.78, -39.52, -40.16, -40.87, -41.76, -42.51, -43.14, -43.88, -44.79,
  -45.55, -46.16]
azimuth_offset_deg: [-10.85, -3.67, 3.4, 10.32, -10.43, -3.53, 3.27, 9.99, -10.08, -3.4, 3.18, 9.7, -9.77,
  -3.29, 3.1, 9.44, -9.5, -3.2, 3.04, 9.21, -9.27, -3.11, 2.98, 9.04, -9.08, -3.04, 2.93, 8.87, -8.9,
  -2.97, 2.89, 8.74, -8.76, -2.92, 2.86, 8.62, -8.63, -2.88, 2.83, 8.53, -8.52, -2.84, 2.79, 8.45, -8.44,
  -2.8, 2.77, 8.39, -8.37, -2.78, 2.78, 8.34, -8.31, -2.75, 2.76, 8.29, -8.28, -2.75, 2.77, 8.29, -8.26,
  -2.75, 2.76, 8.31, -8.25, -2.75, 2.76, 8.3, -8.27, -2.74, 2.79, 8.33, -8.29, -2.75, 2.8, 8.37, -8.33,
  -2.78, 2.8, 8.44, -8.39, -2.79, 2.83, 8.5, -8.47, -2.82, 2.86, 8.61, -8.56, -2.85, 2.88, 8.71, -8.67,
  -2.9, 2.92, 8.83, -8.81, -2.94, 2.98, 8.97, -8.97, -3.0, 3.02, 9.15, -9.15, -3.07, 3.11, 9.34, -9.37,
  -3.14, 3.18, 9.6, -9.62, -3.23, 3.25, 9.87, -9.89, -3.32, 3.35, 10.18, -10.24, -3.46, 3.46, 10.55, -10.64,
  -3.6, 3.61, 11.02]
firing_offset_us: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
beam_origin_offset_m: 0.027116
columns: 1024
rate_hz: 10.0
direction: cw
start_azimuth_deg: 180.0
min_range_m: 0.3
max_range_m: 50.0
noise_sigma_a_m: 0.015
noise_sigma_b: 0.0005
drop_prob: 0.01
# detection threshold: 20 m at 10 % reflectivity, >50 % detection probability, 100 klx (OS0 rev06 datasheet, as quoted in NVIDIA Isaac Sim's OS0_REV6 lidar config): 0.1 (10 / 20)^2
weak_drop_intensity: 0.025
weak_drop_softness: 0.25
intensity_ref_range_m: 10.0
intensity_falloff_exp: 2.0
# Intensity: Ouster's REFLECTIVITY channel, "calibrated reflectivity ... scales measured signal photons by range
# and sensor sensitivity to estimate target reflectivity" (Ouster firmware user manual, Calibrated Reflectivity):
# 8 bits, 0-100 for Lambertian targets of 0-100 %, 101-255 retro-reflectors. Reported on [0, 1] (100 %
# Lambertian = 1.0; intensity_scale: 100 gives the native byte), clipped to 1 (simlidar's surfaces are diffuse).
# The SIGNAL channel instead (photon counts, falling with range): a sensor file with base: os0-128,
# intensity_channel: signal and intensity_scale: the counts of a white Lambertian target within 10 m (not published).
intensity_channel: reflectivity
intensity_scale: 1.0
# Beam and returns: divergence approximate, the OS1-128's 0.18 deg FWHM = 3.14 mrad (no OS0 datasheet figure was
# found). Strongest return; firmware 2.2+ dual-return profile = mode dual_strongest (approximate);
# range resolution for merging returns: not published, approximate (1 m, as Velodyne). Default: the beam-edge model (beam: thin for one thin ray), strongest.
beam: {model: edge, divergence_mrad: [3.14, 3.14]}
returns: {mode: strongest, range_resolution_m: 1.0}
